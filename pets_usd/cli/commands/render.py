"""``pets-usd render``: render a USD stage with Mitsuba 3 (thin layer over pets_usd.render)."""

from __future__ import annotations

import argparse

DESCRIPTION = (
    "Render any USD stage on the CPU with Mitsuba 3: meshes (skinned ones posed by UsdSkel at every frame), "
    "UsdPreviewSurface materials, UsdLux lights (a default rig when there are none) and UsdGeom cameras. "
    "Writes linear half-float EXR with metadata, sRGB PNG, animated GIF, H.264 MP4 and a contact sheet. "
    "Without --camera or --auto-camera the stage's first camera is used, or automatic framing when it has none."
)


def add_parser(sub, name, help_text):
    from pets_usd.cli.arguments import add_force, key_value, resolution

    p = sub.add_parser(name, help=help_text, description=DESCRIPTION)
    p.add_argument("stage", metavar="STAGE", help="USD layer to render (.usda, .usdc, .usdz)")
    p.add_argument("-o", "--output", required=True, metavar="OUT_DIR", help="output folder (png/, exr/, movie, contact sheet)")
    p.add_argument("--frames", metavar="A:B[:STEP]", help="time codes to render, inclusive (default: the stage's start..end)")
    cam = p.add_mutually_exclusive_group()
    cam.add_argument("--camera", metavar="PRIM", help="UsdGeom.Camera prim path to render through")
    cam.add_argument("--auto-camera", action="store_true",
                     help="frame every SkelRoot's whole path over the frames from a three-quarter view "
                          "(the whole stage when it has no SkelRoot), keeping the scene around it")
    p.add_argument("--res", type=resolution, default=(320, 240), metavar="WxH", help="image size (default 320x240)")
    p.add_argument("--spp", type=int, default=16, metavar="N", help="samples per pixel (default 16)")
    p.add_argument("--max-depth", type=int, default=4, metavar="N", help="path-tracer path length (default 4)")
    p.add_argument("--variant", choices=["auto", "llvm_ad_rgb", "scalar_rgb"], default="auto",
                   help="Mitsuba variant; auto = llvm_ad_rgb when libLLVM 19 is installed, else scalar_rgb (default auto)")
    p.add_argument("--format", default="png,mp4", metavar="LIST",
                   help="comma-separated outputs among exr,png,gif,mp4 (default png,mp4)")
    p.add_argument("--contact-sheet", action="store_true", help="also write a PNG grid of evenly spaced frames")
    p.add_argument("--contact-sheet-frames", type=int, default=12, metavar="N", help="frames on the contact sheet (default 12)")
    p.add_argument("--variant-set", type=key_value, action="append", default=[], metavar="NAME=VALUE",
                   help="select VALUE in variant set NAME on every prim that has it (repeatable; the stage file is not edited)")
    p.add_argument("--texture", type=key_value, action="append", default=[], metavar="PRIM=PRESET",
                   help="bind a procedural texture preset to a Material or Mesh prim for this render (repeatable); presets: "
                        "orange_tabby, black, white, calico, grey_tabby, wood, fabric, carpet, tile")
    p.add_argument("--working-space", choices=["srgb", "acescg"], default="srgb",
                   help="read the render's RGB as linear sRGB (default) or ACEScg for the display encoding")
    p.add_argument("--exposure", type=float, default=0.0, metavar="STOPS", help="display exposure for PNG/GIF/MP4 (EXR stays linear)")
    p.add_argument("--fps", type=float, metavar="FPS", help="movie frame rate (default: the stage's timeCodesPerSecond / STEP)")
    p.add_argument("--seed", type=int, default=0, help="sampler seed (same seed, identical images; default 0)")
    p.add_argument("--denoise", action=argparse.BooleanOptionalAction, default=True,
                   help="denoise PNG/GIF/MP4 frames with Open Image Denoise, guided by albedo and normal AOVs "
                        "(EXR keeps the raw beauty with the AOVs as further parts; default on)")
    add_force(p, "overwrite existing output files")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def run(args) -> int:
    from pets_usd.core.errors import CLIError
    from pets_usd.render import RenderSettings, render_stage
    from pets_usd.render.frames import parse_frame_range

    try:
        frames, step = None, 1.0
        if args.frames:
            a, b, step = parse_frame_range(args.frames)
            frames = (a, b)
        settings = RenderSettings(
            width=args.res[0], height=args.res[1], spp=args.spp, max_depth=args.max_depth, variant=args.variant,
            frames=frames, step=step, camera=args.camera, auto_camera=args.auto_camera,
            formats=tuple(args.format.split(",")), contact_sheet=args.contact_sheet,
            contact_sheet_frames=args.contact_sheet_frames, variant_selections=dict(args.variant_set),
            textures=dict(args.texture), working_space=args.working_space, exposure=args.exposure, fps=args.fps,
            seed=args.seed, force=args.force, progress=not args.quiet, denoise=args.denoise,
        )
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    import time

    t0 = time.perf_counter()
    result = render_stage(args.stage, args.output, settings)
    total = time.perf_counter() - t0
    written = len(result.png) + len(result.exr) + sum(x is not None for x in (result.gif, result.mp4, result.contact_sheet))
    if getattr(args, "json", False):
        from pets_usd.cli.main import emit_json

        single = {k: (str(v) if v is not None else None) for k, v in
                  (("gif", result.gif), ("mp4", result.mp4), ("contact_sheet", result.contact_sheet))}
        files = [str(p) for p in (*result.png, *result.exr)] + [v for v in single.values() if v]
        emit_json({"command": "render", "ok": True, "exit_code": 0, "stage": str(args.stage), "output": str(args.output),
                   "frames": len(result.times), "times": [float(t) for t in result.times], "variant": result.variant,
                   "camera": str(result.camera), "width": int(settings.width), "height": int(settings.height),
                   "spp": int(settings.spp), "files": files, "png": [str(p) for p in result.png],
                   "exr": [str(p) for p in result.exr], **single,
                   "timings": {"seconds_per_frame": float(result.seconds_per_frame),
                               "frame_seconds": [float(t) for t in result.frame_seconds], "total": total}})
        return 0
    print(f"rendered {len(result.times)} frames with {result.variant} through {result.camera} "
          f"({result.seconds_per_frame:.2f} s/frame); wrote {written} files to {args.output}")
    for label, path in (("mp4", result.mp4), ("gif", result.gif), ("contact sheet", result.contact_sheet)):
        if path is not None:
            print(f"  {label}: {path}")
    return 0
