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
    start.add_argument("--auto-start", action="store_true", help="pick a supported start spot (seeded): of 8, the one from which the pet can walk over the most ground")
    p.add_argument("--samples", type=int, default=3, help="number of motions (variants), default 3")
    p.add_argument("--seconds", type=float, default=6.0, help="length of each motion in seconds, default 6")
    p.add_argument("--seed", type=int, default=0, help="random seed (same seed -> same bytes), default 0")
    p.add_argument("--checkpoint", metavar="CKPT", help="checkpoint folder or .safetensors (default: the shipped one)")
    p.add_argument("--time", type=float, default=None, help="time code at which to read the scene (default: earliest)")
    p.add_argument("--no-cache", action="store_true", help="do not reuse cached scene geometry")
    p.add_argument("--no-contact-cleanup", action="store_true",
                   help="write the raw model output (no root-height correction keeping planted paws on surfaces)")
    p.add_argument("-o", "--output", required=True, metavar="SHOT", help="shot layer to write (.usda)")
    p.add_argument("--asset-paths", choices=("auto", "relative", "absolute"), default="auto",
                   help="how the shot references its layers: auto = relative under the shot's folder, absolute "
                        "elsewhere (the folder can move); relative or absolute always (default auto)")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_goal_arguments(p)
    return p


def _add_goal_arguments(p) -> None:
    """Directing the pet: goals, goal prims, a behaviour, a direction file, goals read back from a shot."""
    from pets_usd.cli.arguments import add_wandering
    from pets_usd.core.motion import BEHAVIOURS

    g = p.add_argument_group("direction", "Where the pet goes (default: it wanders, picking seeded reachable goals). "
                             "Goals are authored under /Shot/Goals; move them in a viewer and regenerate with --shot-goals.")
    g.add_argument("--goal", dest="waypoints", action="append", type=lambda t: ("goal", t), metavar="X,Y,Z",
                   help="a goal in stage units (repeatable, with --goal-prim: waypoints in the order given)")
    g.add_argument("--goal-prim", dest="waypoints", action="append", type=lambda t: ("goal_prim", t), metavar="PATH",
                   help="a scene prim whose top surface is the goal, e.g. /World/sofa; PATH[INDEX] for a PointInstancer instance")
    g.add_argument("--behavior", "--behaviour", dest="behavior", choices=BEHAVIOURS, metavar="|".join(BEHAVIOURS),
                   help="what the pet does at the last goal (walk/trot: the gait there; jump_up/jump_down: reach it by a jump)")
    g.add_argument("--direction", metavar="FILE", help="a JSON or YAML list of beats: goal / goal_prim / behavior / wait")
    g.add_argument("--shot-goals", metavar="SHOT", help="regenerate toward the /Shot/Goals of an earlier shot (e.g. after moving them); "
                   "to replace that shot, give it as -o too with --force")
    g.add_argument("--no-wander", action="store_true", help="without goals, leave the motion to the model (no wandering)")
    from pets_usd.core.config import ApproachSource, JumpSource, LieSource, SitSource, TurnSource, choices

    g.add_argument("--no-rest-expert", action="store_true",
                   help="the model itself plays the grooms, and the sits and lies of --sits/--lies model, it is directed "
                        "to (default: the checkpoint's rest expert, where it has one)")
    # the defaults are GenerateConfig's, written out (tests/cli checks them: importing the config here would
    # slow every --help)
    for name, source, default, text in (
        ("jumps", JumpSource, "ballistic",
         "who plays the route's jumps: ballistic = a ballistic jump from the take-off to the landing (the model does "
         "not land jumps), model = the motion model's own clips"),
        ("lies", LieSource, "loaf",
         "who plays the lies: loaf = the body lowered onto the surface, legs folded, and up again when the pet moves "
         "on (the model does not lie down), model = the motion model's own clips"),
        ("sits", SitSource, "synth",
         "who plays the sits: synth = the rear lowered and the body pitched up where the paws stand, and up again "
         "when the pet moves on, model = the motion model's own clips (the rest expert's)"),
        ("turns", TurnSource, "synth",
         "who turns a standing pet towards a goal behind it: synth = a turn in place, stepping round, then the model "
         "walks on (the model turns slowly and then stands), model = the motion model's own clips"),
        ("approaches", ApproachSource, "synth",
         "who walks a standing pet the last short way to its spot (up to 1 m x the square root of the body scale): "
         "synth = a short walk at the goal planner's pace, model = the motion model's own clips (it does not walk "
         "shorter than the 1 m its corpus walks)"),
    ):
        g.add_argument(f"--{name}", choices=choices(source), default=default, help=f"{text} (default {default})")
    add_wandering(g)


def _direction(args):
    """The Direction asked for by the flags (None: none), or CLIError for conflicting flags."""
    from pets_usd.core.errors import CLIError
    from pets_usd.generate.direction import Direction, direction_from_shot_goals

    given = [n for n, v in (("--goal/--goal-prim", args.waypoints), ("--direction", args.direction),
                            ("--shot-goals", args.shot_goals)) if v]
    if len(given) > 1:
        raise CLIError(f"give one of {', '.join(given)}, not several")
    if args.direction:
        if args.behavior:
            raise CLIError("--behavior goes with --goal/--goal-prim; a direction file names behaviours per beat")
        return Direction.from_file(args.direction)
    if args.shot_goals:
        from pets_usd.usd.shot import read_shot_goals

        return direction_from_shot_goals(read_shot_goals(args.shot_goals), args.shot_goals)
    if args.waypoints or args.behavior:
        return Direction.from_goals(args.waypoints or [], args.behavior)
    return None


def run(args) -> int:
    import time

    from pets_usd.generate.limits import check_request, checkpoint_fps

    t0 = time.perf_counter()
    fps = checkpoint_fps(args.checkpoint)
    if fps:  # refused before the model and scene imports (generate() checks again with the scene's rate)
        check_request(args.samples, args.seconds, fps)
    from pets_usd.cli.arguments import wandering
    from pets_usd.generate.sampling import GenerateConfig, generate

    cfg = GenerateConfig(samples=args.samples, seconds=args.seconds, seed=args.seed, checkpoint=args.checkpoint,
                         time=args.time, use_cache=not args.no_cache,
                         contact_cleanup=not args.no_contact_cleanup, asset_paths=args.asset_paths, wandering=wandering(args),
                         jumps=args.jumps, rest_expert=not args.no_rest_expert, lies=args.lies,
                         sits=args.sits, turns=args.turns, approaches=args.approaches)
    result = generate(args.scene, args.pet, args.output, cfg, start=args.start, auto_start=args.auto_start,
                      force=args.force, progress=not args.quiet, direction=_direction(args), wander=not args.no_wander)
    timings = {**result.timings, "total": time.perf_counter() - t0}
    if getattr(args, "json", False):
        from pets_usd.cli.main import emit_json

        samples = [{"name": name, "path": str(path), "frames": int(result.motions[name].num_frames),
                    "seconds": float(result.motions[name].duration), "fps": float(result.motions[name].fps)}
                   for name, path in result.animations.items()]
        emit_json({"command": "generate", "ok": True, "exit_code": 0, "shot": str(result.shot), "samples": samples,
                   "files": [s["path"] for s in samples] + [str(result.shot)], "seed": int(args.seed),
                   "scene_from_cache": bool(result.scene_from_cache),
                   "timings": {k: float(v) for k, v in timings.items()}})
        return 0
    for name, path in result.animations.items():
        m = result.motions[name]
        print(f"{name}: {path} ({m.num_frames} frames, {m.duration:.1f} s)")
    print(f"shot: {result.shot}")
    print("timings: " + ", ".join(f"{k} {v:.2f}s" for k, v in timings.items()))
    return 0
