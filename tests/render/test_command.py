"""The ``pets-usd render`` command: options, errors and a real run."""

from __future__ import annotations

import argparse

import pytest

from pets_usd.cli.main import build_parser, main
from tests.render import stages


def _render_parser():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices["render"]


def test_help_describes_every_option():
    p = _render_parser()
    assert p.description and "Mitsuba" in p.description
    for action in p._actions:
        assert action.help, action.dest
    text = p.format_help()
    for flag in ("--frames", "--camera", "--auto-camera", "--res", "--spp", "--variant", "--format",
                 "--contact-sheet", "--variant-set", "--texture", "--force"):
        assert flag in text


def test_missing_and_broken_inputs_exit_3_with_one_line(tmp_path, capsys):
    assert main(["render", str(tmp_path / "nope.usda"), "-o", str(tmp_path / "o")]) == 3  # bad input: exit 3 (EXIT_INPUT)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope.usda: file not found" in err[0]
    bad = tmp_path / "bad.usda"
    bad.write_text("this is not usd")
    assert main(["render", str(bad), "-o", str(tmp_path / "o")]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.usda: not a readable USD stage" in err[0] and "Traceback" not in err[0]


def test_bad_option_values_exit_2(tmp_path, capsys):
    path = stages.cube_on_plane_stage(tmp_path / "cube.usda")
    assert main(["render", str(path), "-o", str(tmp_path / "o"), "--format", "png,avi"]) == 2
    assert "unknown output format avi" in capsys.readouterr().err
    assert main(["render", str(path), "-o", str(tmp_path / "o"), "--frames", "5:1"]) == 2
    assert "first <= last" in capsys.readouterr().err
    assert main(["render", str(path), "-o", str(tmp_path / "o"), "--camera", "/World/Nope", "--quiet"]) == 3  # a stage without that camera: bad input
    assert "no UsdGeom.Camera at /World/Nope" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["render", str(path), "-o", str(tmp_path / "o"), "--res", "big"])


def test_cli_render_writes_outputs_and_refuses_overwrite(tmp_path, capsys):
    path = stages.cube_on_plane_stage(tmp_path / "cube.usda")
    out = tmp_path / "o"
    args = ["render", str(path), "-o", str(out), "--frames", "1:3", "--res", "32x24", "--spp", "4",
            "--format", "png,gif", "--contact-sheet", "--texture", "/World/Floor=wood", "--quiet"]
    assert main(args) == 0
    assert "rendered 3 frames" in capsys.readouterr().out
    assert sorted(p.name for p in (out / "png").iterdir()) == ["cube.0001.png", "cube.0002.png", "cube.0003.png"]
    assert (out / "cube.gif").is_file() and (out / "cube_contact.png").is_file()
    assert (out / "textures" / "wood.png").is_file()
    assert "wood" not in path.read_text()  # the texture went to the session layer only
    assert main(args) == 3
    assert "already exists" in capsys.readouterr().err
    assert main(args + ["--force"]) == 0
