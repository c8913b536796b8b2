"""``pets-usd fit``: fit template motion to per-frame meshes or point clouds."""

from __future__ import annotations


def add_parser(sub, name, help_text):
    from pets_usd.cli.arguments import add_config_flag, add_force, add_units, add_up
    from pets_usd.ingest.fit import FitConfig

    p = sub.add_parser(name, help=help_text, description="Fit root poses and joint rotations (optionally bone lengths) "
                       "of a cat asset to per-frame meshes or point clouds, with dual-quaternion skinning in torch: "
                       "Chamfer data term, temporal smoothness, joint-limit and symmetry priors, coarse to fine over frames.")
    p.add_argument("frames", help="a folder of per-frame files (.obj .ply .stl .glb .xyz .npy, sorted by name) or a glob "
                   "pattern such as 'capture/frame_*.ply' (quote it)")
    p.add_argument("-o", "--output", required=True, help="output animation layer (.usda/.usdc)")
    p.add_argument("--asset", default=None, help="the cat asset to fit (default: the default cat template)")
    add_up(p, "up axis of the frames (default y; write --up=-y for Lab4D's OpenCV camera space)")
    add_units(p, "units of the frames (default m)")
    p.add_argument("--scale", type=float, default=None,
                   help="metres per unit of the frames (e.g. a Lab4D export's world scale); overrides --units")
    add_config_flag(p, "--fps", FitConfig, "fps", "frames per second")
    add_config_flag(p, "--bone-lengths", FitConfig, "fit_bone_lengths", "also fit bone-length scales (left/right shared)")
    add_config_flag(p, "--model-points", FitConfig, "model_points", "template vertices used by the fit")
    add_config_flag(p, "--data-points", FitConfig, "data_points", "points per frame used by the fit")
    add_config_flag(p, "--keyframe-step", FitConfig, "keyframe_step", "keyframe spacing of the coarse stage")
    add_config_flag(p, "--steps", FitConfig, "steps_fine", "Adam steps of the coarse and of the fine stage")
    add_config_flag(p, "--seed", FitConfig, "seed", "subsampling seed")
    add_force(p)
    return p


#: FitConfig fields given by a flag of another name.
FLAGS = {"fit_bone_lengths": "--bone-lengths", "steps_coarse": "--steps", "steps_fine": "--steps"}


def run(args) -> int:
    from pets_usd.cli.arguments import flags_for
    from pets_usd.ingest.fit import FitConfig, fit_frames

    with flags_for(FLAGS):
        config = FitConfig(fps=args.fps, model_points=args.model_points, data_points=args.data_points,
                           keyframe_step=args.keyframe_step, steps_coarse=args.steps, steps_fine=args.steps,
                           fit_bone_lengths=args.bone_lengths, seed=args.seed)
        path, result = fit_frames(args.frames, args.output, args.asset, config, up=args.up, units=args.units,
                                  force=args.force, progress=args.progress, scale=args.scale)
    print(f"wrote {path} ({result.motion.num_frames} frames, mean Chamfer {result.chamfer.mean() * 1000:.1f} mm)")
    return 0
