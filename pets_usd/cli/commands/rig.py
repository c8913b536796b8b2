"""``pets-usd rig``: fit the quad skeleton into a cat mesh and write a skinned cat asset."""

from __future__ import annotations


def add_parser(sub, name, help_text):
    from pets_usd.cli.arguments import add_config_flag, add_force, add_skinning, add_units, add_up
    from pets_usd.core.config import Direction, choices
    from pets_usd.ingest.rig import RigConfig

    p = sub.add_parser(name, help=help_text, description="Fit the 25-joint quad skeleton into a cat mesh that has none "
                       "(orientation, scale, joints on the medial structure of the volume, legs into the legs, tail "
                       "into the tail, symmetric), skin it with Gaussian-bone weights and write a cat asset.")
    p.add_argument("mesh", help="the cat mesh (.obj/.ply/.glb/.gltf/.stl), closed (watertight)")
    p.add_argument("-o", "--output", required=True, help="output cat asset (.usda/.usdc)")
    add_up(p, "the mesh's up axis (default y; write --up=-y for Lab4D's y-down object space)")
    p.add_argument("--forward", choices=choices(Direction), default=None,
                   help="the direction the cat faces in the mesh's axes (default: found from the mesh)")
    add_units(p, "the mesh's units, to keep its real size (default: scale to --body-length)", default=None)
    add_config_flag(p, "--body-length", RigConfig, "body_length",
                    "nose to tail base in metres when --units is not given, 0.05 to 5")
    add_config_flag(p, "--resolution", RigConfig, "resolution", "voxels along the body for the fit, 24 to 400")
    add_skinning(p)
    add_force(p)
    return p


def run(args) -> int:
    from pets_usd.cli.arguments import flags_for
    from pets_usd.ingest.rig import RigConfig, rig_mesh

    with flags_for():
        config = RigConfig(up=args.up, forward=args.forward, units=args.units, body_length=args.body_length,
                           resolution=args.resolution, skinning=args.skinning)
        path, result = rig_mesh(args.mesh, args.output, config, force=args.force, progress=args.progress)
    for note in result.notes:
        print(f"note: {note}")
    tpl = result.template
    print(f"wrote {path} ({tpl.num_vertices} vertices, {tpl.skeleton.num_joints} joints, "
          f"body length {tpl.skeleton.body_length:.3f} m)")
    return 0
