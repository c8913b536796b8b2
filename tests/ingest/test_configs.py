"""The importers' configs check themselves, and the commands report the same checks by flag."""

from __future__ import annotations

import dataclasses

import pytest

from pets_usd.cli.main import EXIT_USAGE, main
from pets_usd.core.errors import ConfigError
from pets_usd.ingest.bvh import RetargetConfig
from pets_usd.ingest.fit import FitConfig
from pets_usd.ingest.lab4d import Lab4DImportConfig
from pets_usd.ingest.rig import RigConfig


@pytest.mark.parametrize("config", [RigConfig, FitConfig, Lab4DImportConfig, RetargetConfig])
def test_defaults_are_valid_and_every_field_is_documented(config):
    config()
    doc = config.__doc__
    for f in dataclasses.fields(config):
        assert f"{f.name}:" in doc, f"{config.__name__}.{f.name} has no docstring line"


@pytest.mark.parametrize("config,field,value", [
    (RigConfig, "up", "x"), (RigConfig, "forward", "up"), (RigConfig, "units", "furlong"),
    (RigConfig, "body_length", 0.01), (RigConfig, "body_length", 6.0), (RigConfig, "resolution", 23),
    (RigConfig, "resolution", 401), (RigConfig, "top_k", 0), (RigConfig, "skinning", "lbx"),
    (FitConfig, "fps", 0.0), (FitConfig, "model_points", 0), (FitConfig, "data_points", 0),
    (FitConfig, "keyframe_step", 0), (FitConfig, "steps_root", 0), (FitConfig, "steps_coarse", 0),
    (FitConfig, "steps_fine", 0), (FitConfig, "lr", -1.0), (FitConfig, "w_smooth", -0.1), (FitConfig, "w_limit", -1.0),
    (FitConfig, "w_rest", -1e-3), (FitConfig, "joint_limit", 0.0),
    (Lab4DImportConfig, "fps", float("nan")), (Lab4DImportConfig, "body_length", 0.0),
    (Lab4DImportConfig, "world_scale", -2.0), (Lab4DImportConfig, "object_axes", "up"),
    (Lab4DImportConfig, "world_axes", "yup"), (Lab4DImportConfig, "skinning", "linear"), (Lab4DImportConfig, "top_k", 9),
    (RetargetConfig, "up", "-y"), (RetargetConfig, "units", "yards"), (RetargetConfig, "scale", 0.0),
])
def test_bad_field_raises_a_config_error_naming_it(config, field, value):
    with pytest.raises(ConfigError) as info:
        config(**{field: value})
    assert info.value.field == field and str(info.value).startswith(f"{field} ")


def test_rig_forward_may_not_be_the_up_axis():
    RigConfig(up="z", forward="+y")
    RigConfig(up="-y", forward="-z")
    assert RigConfig(forward="x").forward == "+x"  # a bare axis means its positive direction
    for up, forward in (("y", "+y"), ("-y", "+y"), ("z", "-z")):
        with pytest.raises(ConfigError, match="^forward .*other than the up axis"):
            RigConfig(up=up, forward=forward)


def test_fit_flags_take_fitconfig_defaults():
    """commands/fit.py retypes no default: an unflagged run builds FitConfig()'s values."""
    from pets_usd.cli.main import build_parser

    args = build_parser().parse_args(["fit", "frames", "-o", "a.usda"])
    d = FitConfig()
    assert (args.fps, args.model_points, args.data_points, args.keyframe_step, args.steps, args.seed,
            args.bone_lengths) == (d.fps, d.model_points, d.data_points, d.keyframe_step, d.steps_fine, d.seed,
                                   d.fit_bone_lengths)
    assert d.steps_coarse == d.steps_fine  # one --steps sets both stages


@pytest.mark.parametrize("argv,flag", [
    (["rig", "{mesh}", "-o", "{out}", "--resolution", "10"], "--resolution 10: expected 24 to 400"),
    (["rig", "{mesh}", "-o", "{out}", "--body-length", "9"], "--body-length 9.0: expected 0.05 to 5 metres"),
    (["rig", "{mesh}", "-o", "{out}", "--up", "z", "--forward=-z"], "--forward '-z': expected a direction other"),
    (["fit", "{mesh}", "-o", "{out}", "--steps", "0"], "--steps 0: expected at least 1"),
    (["fit", "{mesh}", "-o", "{out}", "--scale", "-1"], "--scale -1.0: expected a positive number"),
    (["fit", "{mesh}", "-o", "{out}", "--model-points", "0"], "--model-points 0: expected at least 1"),
    (["import", "lab4d", "{mesh}", "-o", "{out}", "--world-scale", "0"], "--world-scale 0.0: expected a positive"),
    (["import", "lab4d", "{mesh}", "-o", "{out}", "--fps", "0"], "--fps 0.0: expected a positive number"),
    (["template", "-o", "{out}", "--body-length", "0.01"], "--body-length 0.01: expected 0.05 to 5 metres"),
])
def test_commands_report_config_checks_by_flag(tmp_path, capsys, argv, flag):
    mesh = tmp_path / "cat.obj"
    mesh.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    out = tmp_path / "out.usda"
    argv = [a.format(mesh=mesh, out=out) for a in argv]
    assert main(argv) == EXIT_USAGE
    err = capsys.readouterr().err.strip()
    assert flag in err and len(err.splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()
