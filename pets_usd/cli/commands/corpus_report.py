"""``pets-usd corpus-report``: behaviour, jump-height and path-length statistics of a corpus."""

from __future__ import annotations


def add_parser(sub, name, help_text):
    p = sub.add_parser(
        name,
        help=help_text,
        description="Read every clip of a corpus folder (or any folder of USD shots) and print behaviour "
        "frequencies (frames and clips per label), jump heights (up and down) and path lengths; optionally "
        "write the same as a PNG plot.",
    )
    p.add_argument("corpus", help="corpus folder written by `pets-usd synth`, or any folder of USD shots")
    p.add_argument("--plot", metavar="PNG", help="also write a PNG with the three distributions")
    p.add_argument("--force", action="store_true", help="overwrite the PNG if it exists")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    return p


def run(args) -> int:
    from pets_usd.core.io import check_writable
    from pets_usd.synth.report import corpus_stats

    if args.plot:
        check_writable(args.plot, args.force)
    stats = corpus_stats(args.corpus, progress=args.progress and not args.no_progress)
    print(stats.text())
    if args.plot:
        print(f"wrote {stats.plot(args.plot, force=args.force)}")
    return 0
