"""``pets-usd generate``: motions of a pet on any USD stage, as animation layers and a shot."""

from __future__ import annotations


def add_parser(sub, name, help_text):
    p = sub.add_parser(name, help=help_text, description=(
        "Read the scene geometry of any USD stage, generate motions of the pet from a start pose with the "
        "motion model, and write one animation layer per sample (anim_<shot>_sample_<i>.usda beside the shot) "
        "and a shot layer holding them as variants of the 'motion' variantSet. Exit 2 on bad input, nothing written."))
    p.add_argument("--scene", required=True, metavar="STAGE", help="scene stage (.usda/.usdc/.usdz)")
    p.add_argument("--pet", required=True, metavar="ASSET", help="pet asset with the quad skeleton (pets-usd template)")
    start = p.add_mutually_exclusive_group(required=True)
    start.add_argument("--start", metavar="X,Y,Z[,YAW]", help="start position in stage units, heading in degrees about the up axis")
    start.add_argument("--auto-start", action="store_true", help="pick a supported start spot (seeded)")
    p.add_argument("--samples", type=int, default=3, help="number of motions (variants), default 3")
    p.add_argument("--seconds", type=float, default=6.0, help="length of each motion in seconds, default 6")
    p.add_argument("--seed", type=int, default=0, help="random seed (same seed -> same bytes), default 0")
    p.add_argument("--checkpoint", metavar="CKPT", help="checkpoint folder or .safetensors (default: the shipped one)")
    p.add_argument("--time", type=float, default=None, help="time code at which to read the scene (default: earliest)")
    p.add_argument("--no-cache", action="store_true", help="do not reuse cached scene geometry")
    p.add_argument("--no-contact-cleanup", action="store_true",
                   help="write the raw model output (no root-height correction keeping planted paws on surfaces)")
    p.add_argument("-o", "--output", required=True, metavar="SHOT", help="shot layer to write (.usda)")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def run(args) -> int:
    from pets_usd.generate.sampling import GenerateConfig, generate

    cfg = GenerateConfig(samples=args.samples, seconds=args.seconds, seed=args.seed, checkpoint=args.checkpoint,
                         time=args.time, use_cache=not args.no_cache,
                         contact_cleanup=not args.no_contact_cleanup)
    result = generate(args.scene, args.pet, args.output, cfg, start=args.start, auto_start=args.auto_start,
                      force=args.force, progress=not args.quiet)
    for name, path in result.animations.items():
        m = result.motions[name]
        print(f"{name}: {path} ({m.num_frames} frames, {m.duration:.1f} s)")
    print(f"shot: {result.shot}")
    print("timings: " + ", ".join(f"{k} {v:.2f}s" for k, v in result.timings.items()))
    return 0
