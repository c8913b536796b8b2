"""The committed sample stages open, validate and compose (the README shows them)."""

from __future__ import annotations

from pathlib import Path

import pytest
from pxr import Usd, UsdSkel

from pets_usd.usd.animation import read_animation
from pets_usd.usd.validate import validate_layer

SAMPLES = Path(__file__).resolve().parent.parent / "samples"


@pytest.mark.parametrize("name", ["room", "cat", "shot", "anim_shot_sample_0", "anim_shot_sample_1", "anim_shot_sample_2"])
def test_sample_layer_validates(name):
    assert validate_layer(SAMPLES / f"{name}.usda") == []


def test_sample_shot_composes_with_its_variants():
    stage = Usd.Stage.Open(str(SAMPLES / "shot.usda"))
    cat = stage.GetPrimAtPath("/Shot/Cat")
    assert cat.IsA(UsdSkel.Root)
    vset = cat.GetVariantSets().GetVariantSet("motion")
    assert vset.GetVariantNames() == ["sample_0", "sample_1", "sample_2"]
    for name in vset.GetVariantNames():
        vset.SetVariantSelection(name)
        motion = read_animation(stage)
        assert motion.num_frames == 181 and motion.fps == 30
    assert (SAMPLES / "contact_sheet.png").stat().st_size > 10_000
