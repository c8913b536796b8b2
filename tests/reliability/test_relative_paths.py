"""A shot folder written by the tool can be moved as a whole and still composes."""

from __future__ import annotations

import shutil
from pathlib import Path

from pxr import Sdf, Usd

from pets_usd.usd.animation import read_animation

SAMPLES = Path(__file__).resolve().parents[2] / "samples"


def test_moved_shot_folder_still_opens(tmp_path):
    moved = tmp_path / "somewhere" / "else"
    shutil.copytree(SAMPLES, moved)
    layer = Sdf.Layer.FindOrOpen(str(moved / "shot.usda"))
    text = layer.ExportToString()
    assert "@./cat.usda@" in text and "@./room.usda@" in text and str(SAMPLES) not in text
    stage = Usd.Stage.Open(str(moved / "shot.usda"))
    assert not stage.GetCompositionErrors()
    vset = stage.GetPrimAtPath("/Shot/Cat").GetVariantSets().GetVariantSet("motion")
    for name in vset.GetVariantNames():
        vset.SetVariantSelection(name)
        assert read_animation(stage).num_frames > 1
    assert stage.GetPrimAtPath("/Shot/Scene/Floor") or any(p.GetName() == "Floor" for p in stage.Traverse())
