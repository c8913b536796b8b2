"""The shared command-line arguments, and what ``pets-usd --help`` imports."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

from pets_usd.cli.arguments import resolution
from pets_usd.core.config import Skinning, StageUpAxis, Units, UpAxis, choices

#: Modules ``pets-usd --help`` must not load: the model's, the renderer's and colour science (seconds each).
HEAVY = ("torch", "mitsuba", "colour")


def test_help_imports_no_torch_mitsuba_or_colour():
    r = subprocess.run([sys.executable, "-X", "importtime", "-m", "pets_usd.cli", "--help"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "usage: pets-usd" in r.stdout
    # -X importtime writes "import time: self | cumulative | module" lines, one per module imported
    modules = {line.rsplit("|", 1)[-1].strip() for line in r.stderr.splitlines() if line.startswith("import time:")}
    assert len(modules) > 50  # the timing lines were read
    loaded = sorted({m.split(".")[0] for m in modules} & set(HEAVY))
    assert loaded == [], f"pets-usd --help imported {loaded}"


def _choices(argv: list[str], dest: str):
    from pets_usd.cli.main import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    p = sub.choices[argv[0]]
    for name in argv[1:]:
        p = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction)).choices[name]
    return next(a for a in p._actions if a.dest == dest).choices


@pytest.mark.parametrize("argv,dest,literal", [
    (["template"], "skinning", Skinning), (["rig"], "skinning", Skinning), (["import", "lab4d"], "skinning", Skinning),
    (["rig"], "units", Units), (["fit"], "units", Units), (["import", "mesh"], "units", Units),
    (["rig"], "up", UpAxis), (["fit"], "up", UpAxis), (["import", "mesh"], "up", StageUpAxis),
    (["import", "bvh"], "up", StageUpAxis),
])
def test_flag_choices_are_the_library_literals(argv, dest, literal):
    assert tuple(_choices(argv, dest)) == choices(literal)


def test_bvh_units_add_auto():
    assert tuple(_choices(["import", "bvh"], "units")) == ("auto", *choices(Units))


@pytest.mark.parametrize("text,expected", [("320x240", (320, 240)), ("64X48", (64, 48)), ("1x1", (1, 1))])
def test_resolution_parses(text, expected):
    assert resolution(text) == expected


@pytest.mark.parametrize("text", ["big", "320", "0x240", "320x-1", "3.5x2", "20000x20000"])
def test_resolution_refuses(text):
    with pytest.raises(argparse.ArgumentTypeError):
        resolution(text)


def test_demo_and_render_share_the_resolution_parser():
    from pets_usd.cli.main import build_parser

    for cmd in (["demo", "--res", "64x48"], ["render", "s.usda", "-o", "o", "--res", "64x48"]):
        assert build_parser().parse_args(cmd).res == (64, 48)
    with pytest.raises(SystemExit):
        build_parser().parse_args(["demo", "--res", "big"])


@pytest.mark.parametrize("command", [["generate", "--scene", "s.usda", "--pet", "c.usda", "--auto-start", "-o", "o.usda"],
                                     ["eval-scene", "s.usda", "--json", "o.json"]])
def test_wandering_flags_build_the_library_config(command):
    from pets_usd.cli.arguments import wandering
    from pets_usd.cli.main import build_parser
    from pets_usd.core.errors import CLIError
    from pets_usd.generate.goals import WanderConfig

    parse = build_parser().parse_args
    assert wandering(parse(command)) == WanderConfig()
    got = wandering(parse(command + ["--wander-rest", "0", "--wander-distance", "2,3", "--wander-set-off"]))
    assert got == WanderConfig(distance=(2.0, 3.0), rest=(0.0, 0.0), rest_first=False)
    with pytest.raises(CLIError, match="--wander-rest 5,2: expected seconds"):
        wandering(parse(command + ["--wander-rest", "5,2"]))
    with pytest.raises(SystemExit):
        parse(command + ["--wander-rest", "soon"])


def test_wandering_help_quotes_the_library_defaults():
    """The CLI cannot import the planner to read its defaults (``--help`` stays light), so it quotes them."""
    from pets_usd.cli.main import build_parser
    from pets_usd.generate.goals import WanderConfig

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {a.dest: a.help for a in sub.choices["generate"]._actions}
    d = WanderConfig()
    assert f"default {d.distance[0]:g},{d.distance[1]:g})" in helps["wander_distance"]
    assert f"{d.rest[0]:g},{d.rest[1]:g};" in helps["wander_rest"]
    assert d.rest_first and "sets off at once" in helps["wander_set_off"]
