"""``pets-usd import lab4d|bvh|mesh``: bring outside data in as USD layers."""

from __future__ import annotations


def add_parser(sub, name, help_text):
    p = sub.add_parser(name, help=help_text, description="Import Lab4D exports, BVH motion capture or mesh files "
                       "as USD layers (canonical or the file's own axes and units; every layer validated).")
    kinds = p.add_subparsers(dest="kind", metavar="KIND", required=True)

    lab = kinds.add_parser("lab4d", help="a Lab4D export folder (main or ppr/lab4dgs layout)",
                           description="Import a Lab4D export: cat.usda (rest mesh, quad skeleton recovered from "
                           "t_articulation + joint_so3, Gaussian-bone skin weights), anim.usda, scene.usda (background), "
                           "camera.usda and shot.usda composing them.")
    lab.add_argument("export_dir", help="the export folder (export_%%04d/ of main, or the ppr/lab4dgs folder)")
    lab.add_argument("-o", "--output", required=True, help="output folder for cat/anim/scene/camera/shot.usda")
    lab.add_argument("--fps", type=float, default=30.0, help="frames per second of the video (default 30)")
    lab.add_argument("--body-length", type=float, default=0.45,
                     help="nose-to-tail-base metres that set the scale when no world scale is known (default 0.45)")
    lab.add_argument("--world-scale", type=float, default=None,
                     help="metres per export unit; overrides camera.json's bg_scale and --body-length")
    lab.add_argument("--object-axes", choices=["cv", "gl"], default="cv",
                     help="axes of the object space: cv = y down, head -z (Lab4D's; default), gl = +y up, head +z")
    lab.add_argument("--world-axes", choices=["cv", "gl"], default="cv",
                     help="axes of the scene/field2world frame: cv = y down (default), gl = y up")
    lab.add_argument("--skinning", choices=["dqs", "lbs"], default="dqs", help="asset skinning method (default dqs)")
    lab.add_argument("--force", action="store_true", help="overwrite existing output layers")

    bvh = kinds.add_parser("bvh", help="a BVH motion capture file",
                           description="Import a BVH file: its own skeleton and animation, or retargeted onto a cat asset's "
                           "quad skeleton (rest-pose-aligned rotation transfer).")
    bvh.add_argument("file", help="the .bvh file")
    bvh.add_argument("-o", "--output", required=True, help="output layer (.usda/.usdc)")
    bvh.add_argument("--up", choices=["y", "z"], default="y", help="the file's up axis (default y)")
    bvh.add_argument("--units", choices=["auto", "m", "cm", "mm", "in", "ft"], default="auto",
                     help="the file's units; auto = cm when the skeleton spans over 5 units, else m (default)")
    bvh.add_argument("--retarget-to", metavar="CAT_USD", default=None,
                     help="a cat asset (e.g. from `pets-usd template` or `rig`) whose quad skeleton the motion drives")
    bvh.add_argument("--map", metavar="MAP_JSON", default=None,
                     help='joint correspondence {"quad_joint": "bvh_joint", "root": "Hips", ...}; default: common '
                     "quadruped names (Hips, Spine, Neck, Head, Left/RightShoulder/Arm/ForeArm/Hand, UpLeg/Leg/Foot, Tail)")
    bvh.add_argument("--force", action="store_true", help="overwrite the output if it exists")

    mesh = kinds.add_parser("mesh", help="a mesh file (OBJ, PLY, GLB/glTF, STL) as a static scene",
                            description="Import a mesh file as a static scene layer with its materials or vertex colours.")
    mesh.add_argument("file", help="the .obj/.ply/.glb/.gltf/.stl file")
    mesh.add_argument("-o", "--output", required=True, help="output layer (.usda/.usdc); textures go to <stem>_textures/")
    mesh.add_argument("--up", choices=["y", "z"], default="y", help="the file's up axis, authored as upAxis (default y)")
    mesh.add_argument("--units", choices=["m", "cm", "mm", "in", "ft"], default="m",
                      help="the file's units, authored as metersPerUnit (default m)")
    mesh.add_argument("--force", action="store_true", help="overwrite the output if it exists")
    return p


def run(args) -> int:
    if args.kind == "lab4d":
        from pets_usd.ingest.lab4d import Lab4DImportConfig, import_lab4d

        config = Lab4DImportConfig(fps=args.fps, body_length=args.body_length, world_scale=args.world_scale,
                                   object_axes=args.object_axes, world_axes=args.world_axes, skinning=args.skinning)
        _check_positive("--fps", args.fps)
        _check_positive("--body-length", args.body_length)
        if args.world_scale is not None:
            _check_positive("--world-scale", args.world_scale)
        paths = import_lab4d(args.export_dir, args.output, config, force=args.force, progress=True)
        for name, path in paths.items():
            print(f"wrote {path} ({name})")
        return 0
    if args.kind == "bvh":
        from pets_usd.ingest.bvh import import_bvh

        path, jmap = import_bvh(args.file, args.output, up=args.up, units=args.units, retarget_to=args.retarget_to,
                                joint_map=args.map, force=args.force)
        extra = f", {len(jmap)} joints mapped" if jmap else ""
        print(f"wrote {path}{extra}")
        return 0
    from pets_usd.ingest.meshes import import_mesh

    path = import_mesh(args.file, args.output, up=args.up, units=args.units, force=args.force)
    print(f"wrote {path}")
    return 0


def _check_positive(flag: str, value: float) -> None:
    import math

    if not (value > 0 and math.isfinite(value)):
        from pets_usd.cli.main import CLIError

        raise CLIError(f"{flag} {value}: expected a positive number")
