"""``pets-usd demo``: one command to a rendered cat in a room, on embedded defaults."""

from __future__ import annotations


def add_parser(sub, name, help_text):
    from pets_usd.cli.arguments import resolution

    p = sub.add_parser(name, help=help_text, description=(
        "Build the sample room and the default cat, generate motions with the shipped checkpoint from a start on "
        "the floor near the sofa, write the shot with its variants, render an MP4, a GIF and a contact sheet, and "
        "print the files written with each sample's floating error and length."))
    p.add_argument("-o", "--output", default="out/demo", metavar="DIR", help="output folder (default out/demo)")
    p.add_argument("--samples", type=int, default=3, help="generated motions (default 3)")
    p.add_argument("--seconds", type=float, default=6.0, help="length of each motion (default 6 s)")
    p.add_argument("--seed", type=int, default=0, help="generation seed (default 0)")
    p.add_argument("--res", type=resolution, default=(320, 240), metavar="WxH", help="preview size (default 320x240)")
    p.add_argument("--spp", type=int, default=8, help="samples per pixel (default 8)")
    p.add_argument("--no-render", action="store_true", help="write the USD layers only")
    p.add_argument("--checkpoint", metavar="CKPT", help="checkpoint (default: the shipped one)")
    p.add_argument("--force", action="store_true", help="overwrite files of an earlier demo run")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    return p


def run(args) -> int:
    from pets_usd.cli.demo import DemoConfig, run_demo

    w, h = args.res
    cfg = DemoConfig(samples=args.samples, seconds=args.seconds, seed=args.seed, width=w, height=h, spp=args.spp,
                     render=not args.no_render, checkpoint=args.checkpoint)
    summary = run_demo(args.output, cfg, force=args.force, progress=not args.quiet)
    print("files written:")
    for path in summary.files:
        print(f"  {path}")
    print("samples:")
    for name, s in summary.samples.items():
        print(f"  {name}: {s['seconds']:.1f} s, {s['frames']} frames, path {s['path_m']:.2f} m, "
              f"floating error {100 * s['floating_m']:.1f} cm")
    print(f"done in {summary.seconds:.0f} s")
    return 0
