"""``pets-usd synth``: build the procedural training corpus of cats in furnished rooms."""

from __future__ import annotations


def add_parser(sub, name, help_text):
    from pets_usd.cli.arguments import add_force, key_value

    p = sub.add_parser(
        name,
        help=help_text,
        description="Build a corpus folder: cat.usda (the template asset), cats/cat_XXXX.usda (each room's cat, "
        "body length drawn per room), scenes/room_XXXX.usda (furnished rooms, some L-shaped, furniture at any yaw, "
        "real assets such as ../shared/data/rooms/SheenChair.glb where present), "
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
    p.add_argument("--max-seconds", type=float, default=10.0, help="longest clip, seconds (default 10; a clip that ends in a jump runs on to its landing)")
    p.add_argument("--asset", action="append", default=None, metavar="PATH",
                   help="a real furniture mesh (.glb/.gltf/.obj/.ply) to place in some rooms; repeatable "
                   "(default: ../shared/data/rooms/SheenChair.glb where present)")
    p.add_argument("--no-assets", action="store_true", help="procedural furniture only")
    p.add_argument("--behaviour-weight", action="append", default=[], type=key_value, metavar="NAME=W",
                   help="how often the planner picks a behaviour, relative to the others; repeatable "
                   f"(defaults: {WEIGHT_DEFAULTS})")
    p.add_argument("--no-end-creep", action="store_true",
                   help="walks set off and stop at constant acceleration; by default each creeps its first and last "
                        "0.1 m for 2.1 s, as the shipped checkpoint's corpus does")
    add_force(p, "overwrite an existing corpus in the folder")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    return p


#: PlannerConfig's behaviour weights as the help gives them, written out: the planner imports torch,
#: which ``--help`` must not (tests/synth/test_corpus.py checks this against PlannerConfig).
WEIGHT_DEFAULTS = ("walk 5, trot 2.5, gallop 1.2, stalk 1, edge 2, jump_up 6, jump_down 4, turn 0.3, idle 0.4, sit 0.5, "
                   "lie 0.25, groom 0.3")


def _planner(pairs, end_creep: bool = True):
    """The PlannerConfig of ``--behaviour-weight NAME=W`` pairs (a bad one: a CLIError naming the flag)
    and ``end_creep``."""
    from pets_usd.cli.arguments import cli_error, flags_for
    from pets_usd.synth.planner import BEHAVIOUR_WEIGHTS, PlannerConfig

    weights = {}
    for name, value in pairs:
        if name not in BEHAVIOUR_WEIGHTS:
            raise cli_error("--behaviour-weight", f"{name}={value}", "a behaviour of " + ", ".join(BEHAVIOUR_WEIGHTS))
        try:
            weights[f"w_{name}"] = float(value)
        except ValueError:
            raise cli_error("--behaviour-weight", f"{name}={value}", "a number after '='") from None
    with flags_for({f"w_{name}": f"--behaviour-weight {name}" for name in BEHAVIOUR_WEIGHTS}):
        return PlannerConfig(**weights, end_creep=end_creep)


#: CorpusConfig / ClipConfig fields given by flags of other names.
FLAGS = {"seconds": "--min-seconds/--max-seconds"}


def run(args) -> int:
    from pets_usd.cli.arguments import cli_error, flags_for
    from pets_usd.synth.clip import ClipConfig
    from pets_usd.synth.assets import default_asset_paths, load_asset
    from pets_usd.synth.corpus import CorpusConfig, build_corpus
    from pets_usd.synth.rooms import RoomConfig

    if args.workers < 1:
        raise cli_error("--workers", args.workers, "at least 1")
    if args.no_assets and args.asset:
        raise cli_error("--no-assets", True, "not with --asset")
    assets = () if args.no_assets else tuple(args.asset) if args.asset else default_asset_paths()
    for path in assets:
        load_asset(path)  # a bad asset is refused (naming the file) before any room is built
    planner = _planner(args.behaviour_weight, end_creep=not args.no_end_creep)
    with flags_for(FLAGS):
        config = CorpusConfig(args.scenes, args.clips_per_scene, args.seed, room=RoomConfig(assets=assets),
                              clip=ClipConfig(fps=args.fps, seconds=(args.min_seconds, args.max_seconds),
                                              planner=planner))
    manifest = build_corpus(args.output, config, workers=args.workers, force=args.force, progress=args.progress and not args.no_progress)
    n = sum(len(s["clips"]) for s in manifest["scenes"])
    print(f"wrote {args.output}: {len(manifest['scenes'])} rooms, {n} clips")
    return 0
