"""``pets-usd import lab4d|bvh|mesh``: bring outside data in as USD layers."""

from __future__ import annotations


def add_parser(sub, name, help_text):
    from pets_usd.cli.arguments import add_config_flag, add_force, add_skinning, add_units, add_up
    from pets_usd.core.config import StageUpAxis, choices
    from pets_usd.ingest.bvh import BvhUnits
    from pets_usd.ingest.lab4d import Lab4DAxes, Lab4DImportConfig

    p = sub.add_parser(name, help=help_text, description="Import Lab4D exports, BVH motion capture or mesh files "
                       "as USD layers (canonical or the file's own axes and units; every layer validated).")
    kinds = p.add_subparsers(dest="kind", metavar="KIND", required=True)

    lab = kinds.add_parser("lab4d", help="a Lab4D export folder (main or ppr/lab4dgs layout)",
                           description="Import a Lab4D export: cat.usda (rest mesh, quad skeleton recovered from "
                           "t_articulation + joint_so3, Gaussian-bone skin weights), anim.usda, scene.usda (background), "
                           "camera.usda and shot.usda composing them.")
    lab.add_argument("export_dir", help="the export folder (export_%%04d/ of main, or the ppr/lab4dgs folder)")
    lab.add_argument("-o", "--output", required=True, help="output folder for cat/anim/scene/camera/shot.usda")
    add_config_flag(lab, "--fps", Lab4DImportConfig, "fps", "frames per second of the video")
    add_config_flag(lab, "--body-length", Lab4DImportConfig, "body_length",
                    "nose-to-tail-base metres that set the scale when no world scale is known")
    lab.add_argument("--world-scale", type=float, default=None,
                     help="metres per export unit; overrides camera.json's bg_scale and --body-length")
    lab.add_argument("--object-axes", choices=choices(Lab4DAxes), default="cv",
                     help="axes of the object space: cv = y down, head -z (Lab4D's; default), gl = +y up, head +z")
    lab.add_argument("--world-axes", choices=choices(Lab4DAxes), default="cv",
                     help="axes of the scene/field2world frame: cv = y down (default), gl = y up")
    add_skinning(lab)
    add_force(lab, "overwrite existing output layers")

    bvh = kinds.add_parser("bvh", help="a BVH motion capture file",
                           description="Import a BVH file: its own skeleton and animation, or retargeted onto a cat asset's "
                           "quad skeleton (rest-pose-aligned rotation transfer).")
    bvh.add_argument("file", help="the .bvh file")
    bvh.add_argument("-o", "--output", required=True, help="output layer (.usda/.usdc)")
    add_up(bvh, "the file's up axis (default y)", literal=StageUpAxis)
    add_units(bvh, "the file's units; auto = cm when the skeleton spans over 5 units, else m (default)",
              default="auto", literal=BvhUnits)
    bvh.add_argument("--retarget-to", metavar="CAT_USD", default=None,
                     help="a cat asset (e.g. from `pets-usd template` or `rig`) whose quad skeleton the motion drives")
    bvh.add_argument("--map", metavar="MAP_JSON", default=None,
                     help='joint correspondence {"quad_joint": "bvh_joint", "root": "Hips", ...}; default: common '
                     "quadruped names (Hips, Spine, Neck, Head, Left/RightShoulder/Arm/ForeArm/Hand, UpLeg/Leg/Foot, Tail)")
    add_force(bvh)

    mesh = kinds.add_parser("mesh", help="a mesh file (OBJ, PLY, GLB/glTF, STL) as a static scene",
                            description="Import a mesh file as a static scene layer with its materials or vertex colours.")
    mesh.add_argument("file", help="the .obj/.ply/.glb/.gltf/.stl file")
    mesh.add_argument("-o", "--output", required=True, help="output layer (.usda/.usdc); textures go to <stem>_textures/")
    add_up(mesh, "the file's up axis, authored as upAxis (default y)", literal=StageUpAxis)
    add_units(mesh, "the file's units, authored as metersPerUnit (default m)")
    add_force(mesh)
    return p


def run(args) -> int:
    from pets_usd.cli.arguments import flags_for

    if args.kind == "lab4d":
        from pets_usd.ingest.lab4d import Lab4DImportConfig, import_lab4d

        with flags_for():
            config = Lab4DImportConfig(fps=args.fps, body_length=args.body_length, world_scale=args.world_scale,
                                       object_axes=args.object_axes, world_axes=args.world_axes, skinning=args.skinning)
            paths = import_lab4d(args.export_dir, args.output, config, force=args.force, progress=args.progress)
        for name, path in paths.items():
            print(f"wrote {path} ({name})")
        return 0
    if args.kind == "bvh":
        from pets_usd.core.errors import InputError
        from pets_usd.ingest.bvh import import_bvh

        if args.map is not None and args.retarget_to is None:
            raise InputError(args.map, "a joint map needs --retarget-to")
        with flags_for():
            path, jmap = import_bvh(args.file, args.output, up=args.up, units=args.units, retarget_to=args.retarget_to,
                                    joint_map=args.map, force=args.force)
        extra = f", {len(jmap)} joints mapped" if jmap else ""
        print(f"wrote {path}{extra}")
        return 0
    from pets_usd.ingest.meshes import import_mesh

    with flags_for():
        path = import_mesh(args.file, args.output, up=args.up, units=args.units, force=args.force)
    print(f"wrote {path}")
    return 0
