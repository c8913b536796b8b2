"""``pets-usd fit``: fit template motion to per-frame meshes or point clouds."""

from __future__ import annotations


def add_parser(sub, name, help_text):
    p = sub.add_parser(name, help=help_text, description="Fit root poses and joint rotations (optionally bone lengths) "
                       "of a cat asset to per-frame meshes or point clouds, with dual-quaternion skinning in torch: "
                       "Chamfer data term, temporal smoothness, joint-limit and symmetry priors, coarse to fine over frames.")
    p.add_argument("frames", help="a folder of per-frame files (.obj .ply .stl .glb .xyz .npy, sorted by name) or a glob "
                   "pattern such as 'capture/frame_*.ply' (quote it)")
    p.add_argument("-o", "--output", required=True, help="output animation layer (.usda/.usdc)")
    p.add_argument("--asset", default=None, help="the cat asset to fit (default: the default cat template)")
    p.add_argument("--up", choices=["y", "z", "-y", "-z"], default="y",
                   help="up axis of the frames (default y; write --up=-y for Lab4D's OpenCV camera space)")
    p.add_argument("--units", choices=["m", "cm", "mm", "in", "ft"], default="m", help="units of the frames (default m)")
    p.add_argument("--scale", type=float, default=None,
                   help="metres per unit of the frames (e.g. a Lab4D export's world scale); overrides --units")
    p.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30)")
    p.add_argument("--bone-lengths", action="store_true", help="also fit bone-length scales (left/right shared)")
    p.add_argument("--model-points", type=int, default=600, help="template vertices used by the fit (default 600)")
    p.add_argument("--data-points", type=int, default=1200, help="points per frame used by the fit (default 1200)")
    p.add_argument("--keyframe-step", type=int, default=4, help="keyframe spacing of the coarse stage (default 4)")
    p.add_argument("--steps", type=int, default=150, help="Adam steps of the coarse and of the fine stage (default 150)")
    p.add_argument("--seed", type=int, default=0, help="subsampling seed (default 0)")
    p.add_argument("--force", action="store_true", help="overwrite the output if it exists")
    return p


def run(args) -> int:
    from pets_usd.cli.main import CLIError
    from pets_usd.ingest.fit import FitConfig, fit_frames

    for flag, value in (("--model-points", args.model_points), ("--data-points", args.data_points),
                        ("--keyframe-step", args.keyframe_step), ("--steps", args.steps)):
        if value < 1:
            raise CLIError(f"{flag} {value}: expected a positive number")
    if args.scale is not None and not args.scale > 0:
        raise CLIError(f"--scale {args.scale}: expected a positive number")
    if not args.fps > 0:
        raise CLIError(f"--fps {args.fps}: expected a positive number")
    config = FitConfig(fps=args.fps, model_points=args.model_points, data_points=args.data_points,
                       keyframe_step=args.keyframe_step, steps_coarse=args.steps, steps_fine=args.steps,
                       fit_bone_lengths=args.bone_lengths, seed=args.seed)
    path, result = fit_frames(args.frames, args.output, args.asset, config, up=args.up, units=args.units,
                              force=args.force, progress=True, scale=args.scale)
    print(f"wrote {path} ({result.motion.num_frames} frames, mean Chamfer {result.chamfer.mean() * 1000:.1f} mm)")
    return 0
