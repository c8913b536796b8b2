"""The ``pets-usd`` command line: a thin layer over the library.

Each subcommand lives in ``pets_usd/cli/commands/<name>.py`` and defines
``add_parser(subparsers)`` (registers its arguments and sets ``func``) and a
``run(args) -> int``. Modules are imported lazily so that ``pets-usd --help``
stays fast and a command never pays for another's heavy imports.
"""

from __future__ import annotations

import argparse
import importlib
import sys

# (module under pets_usd.cli.commands, one-line help). Order is the order shown in --help.
COMMANDS: list[tuple[str, str]] = [
    ("template", "write the default cat asset (skeleton, skinned mesh, material)"),
    ("validate", "run every pxr.UsdValidation validator on layers; exit 1 on any error"),
    ("import_", "import Lab4D exports, BVH mocap or mesh files as USD layers"),
    ("rig", "fit the quad skeleton into a cat mesh and write a skinned cat asset"),
    ("fit", "fit template motion to per-frame meshes or point clouds"),
    ("synth", "build the procedural training corpus of cats in furnished rooms"),
    ("corpus_report", "print behaviour, jump-height and path-length statistics of a corpus"),
    ("train", "train the motion model (Trajectory VAE + Articulation VAE)"),
    ("eval", "evaluate a checkpoint with the paper's metrics and physical ones"),
    ("generate", "generate animation layers for a pet on any USD stage"),
    ("render", "render a USD stage with Mitsuba 3 (EXR/PNG/GIF/MP4, contact sheet)"),
    ("demo", "one command to a rendered cat in a room on embedded defaults"),
]


from pets_usd.core.errors import CLIError  # noqa: E402,F401  (commands raise it; re-exported here)


def _command_name(module: str) -> str:
    return module.rstrip("_").replace("_", "-")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pets-usd",
        description="Generate animatable animals moving in USD scenes (Virtual Pets, CVPR 2024).",
    )
    from pets_usd import __version__

    parser.add_argument("--version", action="version", version=f"pets-usd {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module, help_text in COMMANDS:
        try:
            mod = importlib.import_module(f"pets_usd.cli.commands.{module}")
        except ModuleNotFoundError as exc:
            if exc.name == f"pets_usd.cli.commands.{module}":
                continue
            raise
        p = mod.add_parser(sub, _command_name(module), help_text)
        p.set_defaults(func=mod.run)
    return parser


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> str:
    return f"pets-usd: warning: {message}\n"


def main(argv: list[str] | None = None) -> int:
    import warnings

    warnings.formatwarning = _one_line_warning
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    from pets_usd.core.errors import PetsError

    try:
        return int(args.func(args) or 0)
    except PetsError as exc:
        print(f"pets-usd {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"pets-usd {args.command}: interrupted", file=sys.stderr)
        return 130


def run() -> None:
    """Console-script entry point: :func:`main`, then exit with its status.

    When OpenImageIO was loaded (rendering) together with torch, its nanobind module is torn down
    after nanobind's leak check and prints a page of spurious "leaked instances" lines at
    interpreter exit. Every output is complete (written and renamed) by the time ``main`` returns,
    so the process then flushes and ends without that teardown.
    """
    rc = main()
    if "OpenImageIO" in sys.modules:
        import logging
        import os

        logging.shutdown()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(rc)
    sys.exit(rc)


if __name__ == "__main__":
    run()
