"""The ``pets-usd`` command line: a thin layer over the library.

Each subcommand lives in ``pets_usd/cli/commands/<name>.py`` and defines
``add_parser(subparsers)`` (registers its arguments and sets ``func``) and a
``run(args) -> int``. Modules are imported lazily so that ``pets-usd --help``
stays fast and a command never pays for another's heavy imports.

Farm conventions, shared by every command:

* exit codes: :data:`EXIT_OK` 0, :data:`EXIT_VALIDATION` 1 (a layer failed validation),
  :data:`EXIT_USAGE` 2 (bad arguments, or a request beyond a documented limit),
  :data:`EXIT_INPUT` 3 (bad input file, an output that exists without ``--force``, an OS
  error), :data:`EXIT_INTERNAL` 4 (a bug: one line, the traceback with ``-v``), 130 (interrupted);
* ``-v`` (INFO, ``-vv`` DEBUG) and ``-q`` (errors only) configure :mod:`logging`;
* progress bars are drawn only when stderr is a terminal;
* ``--json`` (generate, validate, render, eval) prints one JSON object on stdout instead of text.
"""

from __future__ import annotations

import argparse
import importlib
import json
import logging
import sys

# (module under pets_usd.cli.commands, one-line help). Order is the order shown in --help.
COMMANDS: list[tuple[str, str]] = [
    ("info", "print the version, the USD plug-in path and the optional parts available"),
    ("template", "write the default cat asset (skeleton, skinned mesh, material)"),
    ("validate", "run every pxr.UsdValidation validator on layers; exit 1 on any error"),
    ("package", "bundle a shot and its dependencies into one .usdz (UsdUtils)"),
    ("import_", "import Lab4D exports, BVH mocap or mesh files as USD layers"),
    ("rig", "fit the quad skeleton into a cat mesh and write a skinned cat asset"),
    ("fit", "fit template motion to per-frame meshes or point clouds"),
    ("synth", "build the procedural training corpus of cats in furnished rooms"),
    ("corpus_report", "print behaviour, jump-height and path-length statistics of a corpus"),
    ("train", "train the motion model (Trajectory VAE + Articulation VAE)"),
    ("eval", "evaluate a checkpoint with the paper's metrics and physical ones"),
    ("eval_scene", "run the generator on stages and measure locomotion, contact, seams and diversity"),
    ("generate", "generate animation layers for a pet on any USD stage"),
    ("render", "render a USD stage with Mitsuba 3 (EXR/PNG/GIF/MP4, contact sheet)"),
    ("demo", "one command to a rendered cat in a room on embedded defaults"),
]

EXIT_OK = 0
EXIT_VALIDATION = 1
EXIT_USAGE = 2
EXIT_INPUT = 3
EXIT_INTERNAL = 4
EXIT_INTERRUPTED = 130

#: Commands with ``--json``.
JSON_COMMANDS = ("generate", "validate", "render", "eval")

#: Commands whose own ``-q/--quiet`` means "print only errors" rather than "no progress bar".
_QUIET_IS_OUTPUT = {"validate", "info"}

BUG_HINT = "this is a bug in pets-usd: please file it with the command line and the output of -v"

from pets_usd.core.errors import CLIError  # noqa: E402,F401  (commands raise it; re-exported here)

log = logging.getLogger("pets_usd")


def _command_name(module: str) -> str:
    return module.rstrip("_").replace("_", "-")


def _add_common_options(p: argparse.ArgumentParser, top: bool) -> None:
    """``-v``/``-q`` on the top-level parser and on every subcommand (either place works)."""
    have = p._option_string_actions  # noqa: SLF001 - argparse has no public lookup
    dest_v, dest_q = ("top_verbose", "top_quiet") if top else ("verbose", "quiet")
    if "-v" not in have and "--verbose" not in have:
        p.add_argument("-v", "--verbose", dest=dest_v, action="count", default=0 if top else argparse.SUPPRESS,
                       help="more log output (-v INFO, -vv DEBUG); a bug report shows its traceback")
    if "--quiet" not in have:
        p.add_argument("-q", "--quiet", dest=dest_q, action="store_true", default=False if top else argparse.SUPPRESS,
                       help="only errors: no progress bars, no warnings")
    elif "-q" not in have:
        p.add_argument("-q", dest=dest_q, action="store_true", help=argparse.SUPPRESS)


def build_parser() -> argparse.ArgumentParser:
    """The ``pets-usd`` parser with every available subcommand."""
    parser = argparse.ArgumentParser(
        prog="pets-usd",
        description="Generate animatable animals moving in USD scenes (Virtual Pets, CVPR 2024).",
        epilog="exit codes: 0 ok, 1 validation failed, 2 usage error or request beyond a limit, "
               "3 bad input, 4 internal error (a bug), 130 interrupted",
    )
    from pets_usd import __version__

    parser.add_argument("--version", action="version", version=f"pets-usd {__version__}")
    _add_common_options(parser, top=True)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module, help_text in COMMANDS:
        try:
            mod = importlib.import_module(f"pets_usd.cli.commands.{module}")
        except ModuleNotFoundError as exc:
            if exc.name == f"pets_usd.cli.commands.{module}":
                continue
            raise
        p = mod.add_parser(sub, _command_name(module), help_text)
        _add_common_options(p, top=False)
        if module in JSON_COMMANDS and "--json" not in p._option_string_actions:  # noqa: SLF001
            add_json_option(p)
        p.set_defaults(func=mod.run)
    return parser


def add_json_option(p: argparse.ArgumentParser) -> None:
    """``--json``: one JSON object on stdout (paths written, figures, timings) instead of text."""
    p.add_argument("--json", action="store_true",
                   help="print one JSON object on stdout (paths, figures, timings) instead of text")


def emit_json(payload: dict) -> None:
    """Print ``payload`` as one line of JSON on stdout (paths as strings)."""
    print(json.dumps(payload, sort_keys=True, default=str))


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> str:
    return f"pets-usd: warning: {message}\n"


class _Handler(logging.StreamHandler):
    """The stderr handler ``main`` installs on the ``pets_usd`` logger (one at a time)."""


def configure_logging(verbose: int, quiet: bool) -> int:
    """Log ``pets_usd.*`` records to stderr: WARNING by default, INFO with -v, DEBUG with -vv, ERROR with -q."""
    level = logging.ERROR if quiet else (logging.DEBUG if verbose >= 2 else logging.INFO if verbose else logging.WARNING)
    for h in [h for h in log.handlers if isinstance(h, _Handler)]:
        log.removeHandler(h)
    handler = _Handler(sys.stderr)
    handler.setFormatter(logging.Formatter("pets-usd: %(levelname)s: %(message)s" if verbose < 2
                                           else "pets-usd: %(levelname)s: %(name)s: %(message)s"))
    log.addHandler(handler)
    log.setLevel(level)
    return level


def _normalise(args: argparse.Namespace) -> None:
    """Merge top-level and subcommand ``-v``/``-q``; decide whether progress bars are drawn."""
    args.verbose = int(getattr(args, "top_verbose", 0)) + int(getattr(args, "verbose", 0) or 0)
    quiet = bool(getattr(args, "top_quiet", False) or getattr(args, "quiet", False))
    args.progress = not quiet and _stderr_is_tty()
    # Commands whose --quiet only hides the progress bar get it set whenever no bar is drawn.
    args.quiet = quiet if args.command in _QUIET_IS_OUTPUT else not args.progress
    args.log_quiet = quiet


def _stderr_is_tty() -> bool:
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


def _fail(args, code: int, message: str) -> int:
    print(f"pets-usd {args.command}: {message}", file=sys.stderr)
    if getattr(args, "json", False):
        emit_json({"command": args.command, "ok": False, "exit_code": code, "error": message})
    return code


def main(argv: list[str] | None = None) -> int:
    """Run one ``pets-usd`` command; return its exit status (see the module docstring)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_OK
    _normalise(args)
    configure_logging(args.verbose, args.log_quiet)
    import time

    t0 = time.perf_counter()
    log.debug("pets-usd %s: %s", args.command, {k: v for k, v in vars(args).items() if k != "func"})
    code = _run_command(args)
    log.info("pets-usd %s: exit %d after %.2f s", args.command, code, time.perf_counter() - t0)
    return code


def _run_command(args) -> int:
    """Run the parsed command; map every failure to its exit code and one line on stderr."""
    import warnings

    from pets_usd.core.errors import ConfigError, LimitError, PetsError

    with warnings.catch_warnings():
        if args.log_quiet:
            warnings.simplefilter("ignore")
        saved_format = warnings.formatwarning
        warnings.formatwarning = _one_line_warning
        try:
            return int(args.func(args) or 0)
        except (CLIError, ConfigError, LimitError) as exc:
            return _fail(args, EXIT_USAGE, f"error: {exc}")
        except PetsError as exc:
            return _fail(args, EXIT_INPUT, f"error: {exc}")
        except OSError as exc:
            where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
            return _fail(args, EXIT_INPUT, f"error: {where}{exc.strerror or exc}")
        except KeyboardInterrupt:
            return _fail(args, EXIT_INTERRUPTED, "interrupted")
        except Exception as exc:  # noqa: BLE001 - the catch-all of a command-line tool
            if args.verbose:
                import traceback

                traceback.print_exc()
            first = (str(exc).strip().splitlines() or [""])[0][:200]
            hint = "" if args.verbose else "; run with -v for the traceback"
            return _fail(args, EXIT_INTERNAL, f"internal error: {type(exc).__name__}: {first} ({BUG_HINT}{hint})")
        finally:
            warnings.formatwarning = saved_format


def run() -> None:
    """Console-script entry point: :func:`main`, then exit with its status."""
    sys.exit(main())


if __name__ == "__main__":
    run()
