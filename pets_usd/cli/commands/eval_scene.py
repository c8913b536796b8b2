"""``pets-usd eval-scene``: run the generator on stages and measure its motions (issue 13's metrics)."""

from __future__ import annotations

DESCRIPTION = """Generate --samples motions of --seconds on each STAGE (seeded automatic start, as `pets-usd generate
--auto-start`), once raw and once with the default contact clean-up (only raw with --no-contact-cleanup), and
measure them: moving fraction (Froude >= 0.02), path length and net displacement per 10 s, planted paws while
moving, relative stride against Alexander & Jayes' law in locomotion runs of >= 1 s, duty factor, glide share,
stance paws within 3 cm of a surface, frames with a paw inside furniture, floating / penetration, APD and the
root velocity change at chained-clip seams; each with a 95 % bootstrap interval over clips. --reference CORPUS
measures the ground-truth clips of a corpus split the same way and gives the Wasserstein distances of path
length and net displacement to it. Writes one JSON document."""


def add_parser(sub, name, help_text):
    from pets_usd.cli.arguments import add_wandering

    p = sub.add_parser(name, help=help_text, description=DESCRIPTION)
    p.add_argument("stages", nargs="+", metavar="STAGE", help="USD stages (rooms) to generate in")
    p.add_argument("--pet", metavar="CAT", help="pet asset with the quad skeleton (default: the template cat)")
    p.add_argument("--samples", type=int, default=10, metavar="N", help="motions per stage (default 10)")
    p.add_argument("--seconds", type=float, default=10.0, metavar="S", help="length of each motion (default 10)")
    p.add_argument("--seed", type=int, default=0, metavar="K", help="seed of the start spot and the samples (default 0)")
    p.add_argument("--starts", type=int, default=1, metavar="M", help="automatic starts per stage, seeds K .. K+M-1, "
                   "N samples each (default 1)")
    p.add_argument("--checkpoint", metavar="CKPT", help="checkpoint folder or .safetensors (default: the shipped one)")
    p.add_argument("--no-contact-cleanup", action="store_true", help="measure the raw model output only")
    p.add_argument("--no-seam-easing", action="store_true",
                   help="each chained clip's own root steps from the seam on, not eased from the clip before")
    add_wandering(p)
    p.add_argument("--reference", metavar="CORPUS", help="corpus folder whose ground-truth clips are measured for comparison")
    p.add_argument("--reference-split", default="val", choices=("val", "train", "all"),
                   help="which clips of the reference corpus: 'val' = its held-out rooms (default), 'train' or 'all'")
    p.add_argument("--bootstrap", type=int, default=2000, metavar="N", help="bootstrap resamples of the intervals (default 2000)")
    p.add_argument("--json", dest="json_out", required=True, metavar="OUT", help="JSON document to write")
    p.add_argument("--force", action="store_true", help="overwrite an existing OUT")
    return p


def _line(name: str, stat: dict) -> str:
    v, (lo, hi) = stat["value"], stat["ci"]
    if v is None or v != v:
        return f"  {name:22s} -"
    ci = f" [{lo:.3g}, {hi:.3g}]" if lo == lo and hi == hi else ""
    return f"  {name:22s} {v:.3g}{ci}"


def run(args) -> int:
    import sys
    from pathlib import Path

    from pets_usd.cli.arguments import cli_error, wandering
    from pets_usd.core.io import check_writable
    from pets_usd.generate.evaluate_scene import evaluate_scene, write_json

    if args.samples < 1:
        raise cli_error("--samples", args.samples, "at least 1")
    if not args.seconds > 0:
        raise cli_error("--seconds", args.seconds, "a positive length")
    if args.starts < 1:
        raise cli_error("--starts", args.starts, "at least 1")
    if args.bootstrap < 1:
        raise cli_error("--bootstrap", args.bootstrap, "at least 1")
    check_writable(Path(args.json_out), args.force)
    say = None if getattr(args, "quiet", False) else (lambda msg: print(msg, file=sys.stderr, flush=True))
    doc = evaluate_scene(args.stages, args.pet, args.samples, args.seconds, args.seed, not args.no_contact_cleanup,
                         args.checkpoint, args.reference, args.reference_split, args.bootstrap, args.starts,
                         progress=say, wandering=wandering(args), seam_easing=not args.no_seam_easing)
    write_json(doc, args.json_out, force=args.force)
    for key in ("raw", "cleaned", "reference"):
        if key in doc:
            print(f"{key}:")
            for name, stat in doc[key]["summary"].items():
                print(_line(name, stat))
    print(f"-> {args.json_out}")
    return 0
