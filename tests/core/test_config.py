"""The shared config checks, the one axis implementation and the one rollback helper."""

from __future__ import annotations

import numpy as np
import pytest

from pets_usd.core.axes import UNIT_SCALES, rigid_scale_translation, unit_scale, up_axis_matrix
from pets_usd.core.config import Skinning, Units, UpAxis, check_at_least, check_choice, check_positive, check_range, choices
from pets_usd.core.errors import ConfigError, PetsError
from pets_usd.core.io import atomic_write_text, rollback_on_error


def test_config_error_is_a_value_error_naming_the_field():
    with pytest.raises(ConfigError) as info:
        check_range("resolution", 10, 24, 400)
    err = info.value
    assert isinstance(err, ValueError) and isinstance(err, PetsError)
    assert (err.field, err.value, err.expected) == ("resolution", 10, "24 to 400")
    assert str(err) == "resolution 10: expected 24 to 400"


@pytest.mark.parametrize("check,args", [
    (check_positive, ("fps", 0)), (check_positive, ("fps", float("nan"))), (check_positive, ("fps", float("inf"))),
    (check_positive, ("fps", "fast")), (check_at_least, ("steps", 0, 1)), (check_at_least, ("steps", float("nan"), 1)),
    (check_range, ("body_length", 5.01, 0.05, 5.0)), (check_choice, ("units", "furlong", Units)),
    (check_choice, ("skinning", None, Skinning)),
])
def test_checks_refuse(check, args):
    with pytest.raises(ConfigError, match=f"^{args[0]} "):
        check(*args)


def test_checks_accept_bounds_and_optional_none():
    check_positive("scale", None, optional=True)
    check_choice("units", None, Units, optional=True)
    check_range("body_length", 0.05, 0.05, 5.0)  # bounds are inclusive
    check_range("body_length", 5.0, 0.05, 5.0)
    check_at_least("steps", 1, 1)


def test_unit_names_are_the_literal_choices():
    assert tuple(UNIT_SCALES) == choices(Units)
    with pytest.raises(ConfigError, match="units 'furlong'"):
        unit_scale("furlong")
    with pytest.raises(ConfigError, match="up 'x'"):
        up_axis_matrix("x")


@pytest.mark.parametrize("up", choices(UpAxis))
def test_up_axis_matrices_are_rotations(up):
    m = up_axis_matrix(up)
    assert np.allclose(m @ m.T, np.eye(4)) and np.isclose(np.linalg.det(m), 1.0)
    src_up = np.zeros(4)
    src_up["xyz".index(up[-1])] = -1.0 if up.startswith("-") else 1.0
    assert np.allclose(m @ src_up, [0, 1, 0, 0])  # the source's up becomes canonical +Y


@pytest.mark.parametrize("up,mpu", [("Y", 1.0), ("Z", 0.01), ("Z", 0.0254), ("Y", 0.3048)])
def test_stage_frame_is_the_inverse_of_the_source_conversion(up, mpu):
    """StageFrame uses core.axes: a stage's points go to canonical exactly as a source with that up and unit does."""
    from pets_usd.usd.stage import StageFrame

    frame = StageFrame(up, mpu)
    source = up_axis_matrix(up.lower()) @ np.diag([mpu, mpu, mpu, 1.0])
    assert np.allclose(frame.stage_to_canonical(), source, atol=1e-12)
    rng = np.random.default_rng(0)
    pose = np.eye(4)
    pose[:3, :3] = np.linalg.qr(rng.normal(size=(3, 3)))[0] * np.array([1, 1, 1])
    pose[:3, :3] *= np.sign(np.linalg.det(pose[:3, :3]))
    pose[:3, 3] = rng.normal(size=3)
    staged = frame.rigid_to_stage(pose)
    assert np.allclose(staged[:3, :3] @ staged[:3, :3].T, np.eye(3))  # still rigid in stage units
    assert np.allclose(frame.rigid_to_canonical(staged), pose, atol=1e-12)
    # the stage-unit translation is the canonical one, scaled like the points
    assert np.allclose(staged[:3, 3], (frame.canonical_to_stage() @ np.append(pose[:3, 3], 1.0))[:3])
    assert np.allclose(rigid_scale_translation(pose, 2.0)[:3, 3], 2.0 * pose[:3, 3])


def test_rollback_removes_every_listed_output_and_the_folders_left_empty(tmp_path):
    keep = tmp_path / "user" / "mine.txt"
    keep.parent.mkdir()
    keep.write_text("a user's file")
    tex = tmp_path / "textures"
    with pytest.raises(KeyboardInterrupt):
        with rollback_on_error([tex, keep.parent]) as written:
            tex.mkdir()
            written.append(atomic_write_text(tex / "a.png", "png"))
            written.append(atomic_write_text(tmp_path / "user" / "b.usda", "#usda 1.0"))
            raise KeyboardInterrupt  # a Ctrl-C half way through
    assert sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*")) == ["user", "user/mine.txt"]


def test_rollback_touches_nothing_on_success(tmp_path):
    with rollback_on_error([tmp_path / "t"]) as written:
        written.append(atomic_write_text(tmp_path / "a.usda", "#usda 1.0"))
    assert (tmp_path / "a.usda").read_text() == "#usda 1.0"


@pytest.mark.parametrize("field", ["voxel", "blend", "limb_blend"])
def test_cat_shape_config_checks_itself(field):
    from pets_usd.core.species.template_mesh import CatShapeConfig

    CatShapeConfig()
    with pytest.raises(ConfigError, match=f"^{field} 0"):
        CatShapeConfig(**{field: 0})


def test_default_cat_refuses_a_body_length_out_of_range():
    from pets_usd.core.species.template import default_cat

    with pytest.raises(ConfigError, match="^body_length 0.01: expected 0.05 to 5 metres"):
        default_cat(0.01)
