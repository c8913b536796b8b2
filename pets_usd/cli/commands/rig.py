"""``pets-usd rig``: fit the quad skeleton into a cat mesh and write a skinned cat asset."""

from __future__ import annotations


def add_parser(sub, name, help_text):
    p = sub.add_parser(name, help=help_text, description="Fit the 25-joint quad skeleton into a cat mesh that has none "
                       "(orientation, scale, joints on the medial structure of the volume, legs into the legs, tail "
                       "into the tail, symmetric), skin it with Gaussian-bone weights and write a cat asset.")
    p.add_argument("mesh", help="the cat mesh (.obj/.ply/.glb/.gltf/.stl), closed (watertight)")
    p.add_argument("-o", "--output", required=True, help="output cat asset (.usda/.usdc)")
    p.add_argument("--up", choices=["y", "z", "-y", "-z"], default="y",
                   help="the mesh's up axis (default y; write --up=-y for Lab4D's y-down object space)")
    p.add_argument("--forward", choices=["+x", "-x", "+y", "-y", "+z", "-z"], default=None,
                   help="the direction the cat faces in the mesh's axes (default: found from the mesh)")
    p.add_argument("--units", choices=["m", "cm", "mm", "in", "ft"], default=None,
                   help="the mesh's units, to keep its real size (default: scale to --body-length)")
    p.add_argument("--body-length", type=float, default=0.45,
                   help="nose to tail base in metres when --units is not given (default 0.45)")
    p.add_argument("--resolution", type=int, default=80, help="voxels along the body for the fit (default 80)")
    p.add_argument("--skinning", choices=["dqs", "lbs"], default="dqs", help="asset skinning method (default dqs)")
    p.add_argument("--force", action="store_true", help="overwrite the output if it exists")
    return p


def run(args) -> int:
    from pets_usd.cli.main import CLIError
    from pets_usd.ingest.rig import RigConfig, rig_mesh

    if not 0.05 <= args.body_length <= 5:
        raise CLIError(f"--body-length {args.body_length}: expected 0.05 to 5 metres")
    if not 24 <= args.resolution <= 400:
        raise CLIError(f"--resolution {args.resolution}: expected 24 to 400")
    config = RigConfig(up=args.up, forward=args.forward, units=args.units, body_length=args.body_length,
                       resolution=args.resolution, skinning=args.skinning)
    path, result = rig_mesh(args.mesh, args.output, config, force=args.force, progress=True)
    for note in result.notes:
        print(f"note: {note}")
    tpl = result.template
    print(f"wrote {path} ({tpl.num_vertices} vertices, {tpl.skeleton.num_joints} joints, "
          f"body length {tpl.skeleton.body_length:.3f} m)")
    return 0
