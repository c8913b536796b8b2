"""``pets-usd synth``: build the procedural training corpus of cats in furnished rooms."""

from __future__ import annotations


def add_parser(sub, name, help_text):
    p = sub.add_parser(
        name,
        help=help_text,
        description="Build a corpus folder: cat.usda (the template asset), scenes/room_XXXX.usda (furnished rooms), "
        "anims/room_XXXX_clip_YY.usda (animation layers with per-frame behaviour labels) and "
        "shots/room_XXXX_clip_YY.usda (each clip composed with its room), plus corpus.json. "
        "A fixed seed gives byte-identical files whatever --workers.",
    )
    p.add_argument("-o", "--output", required=True, help="corpus folder to create")
    p.add_argument("--scenes", type=int, default=40, help="number of rooms (default 40)")
    p.add_argument("--clips-per-scene", type=int, default=8, help="clips per room (default 8)")
    p.add_argument("--seed", type=int, default=0, help="master random seed (default 0)")
    p.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--fps", type=float, default=30.0, help="frames per second of the clips (default 30)")
    p.add_argument("--min-seconds", type=float, default=6.0, help="shortest clip, seconds (default 6)")
    p.add_argument("--max-seconds", type=float, default=10.0, help="longest clip, seconds (default 10)")
    p.add_argument("--force", action="store_true", help="overwrite an existing corpus in the folder")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    return p


def run(args) -> int:
    from pets_usd.core.errors import PetsError as CLIError
    from pets_usd.synth.clip import ClipConfig
    from pets_usd.synth.corpus import CorpusConfig, build_corpus

    if args.scenes < 1 or args.clips_per_scene < 1:
        raise CLIError("--scenes and --clips-per-scene must be at least 1")
    if args.workers < 1:
        raise CLIError("--workers must be at least 1")
    if not (0 < args.min_seconds <= args.max_seconds <= 120):
        raise CLIError("clip length: expected 0 < --min-seconds <= --max-seconds <= 120")
    if not 1 <= args.fps <= 240:
        raise CLIError("--fps: expected 1 to 240")
    config = CorpusConfig(args.scenes, args.clips_per_scene, args.seed,
                          clip=ClipConfig(fps=args.fps, seconds=(args.min_seconds, args.max_seconds)))
    manifest = build_corpus(args.output, config, workers=args.workers, force=args.force, progress=not args.no_progress)
    n = sum(len(s["clips"]) for s in manifest["scenes"])
    print(f"wrote {args.output}: {len(manifest['scenes'])} rooms, {n} clips")
    return 0
