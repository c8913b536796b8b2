"""Golden layers: the cat asset, an animation and a shot, compared value by value with tests/golden/.

A change to what the writers author shows here as the prim, property and time code that moved;
``pytest tests/usd/test_golden_layers.py --pets-usd-update-golden`` rewrites the goldens after an
intended change (review the diff). Tolerance 1e-6: the layers hold float32 values written from
the same float64 maths, so a rewrite on another machine differs by float rounding (~1e-7 relative)
at most.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from pxr import Usd, UsdGeom

from pets_usd.core.species.quad import quad_skeleton
from pets_usd.core.species.template import template_from_mesh
from pets_usd.core.species.template_mesh import CatShapeConfig, build_cat_mesh
from pets_usd.usd.animation import write_animation
from pets_usd.usd.asset import write_cat_asset
from pets_usd.usd.shot import write_shot
from pets_usd.usd.stage import StageFrame
from tests.foundation_helpers import random_motion

GOLDEN = Path(__file__).resolve().parents[1] / "golden"
FRAME = StageFrame("Z", 0.01)  # a Z-up centimetre stage: the unit and axis ops are in the goldens too


@pytest.fixture(scope="module")
def layers(tmp_path_factory):
    out = tmp_path_factory.mktemp("golden")
    skeleton = quad_skeleton()
    coarse = template_from_mesh(skeleton, build_cat_mesh(skeleton, CatShapeConfig(voxel=0.025)))  # ~1k vertices
    cat = write_cat_asset(coarse, out / "cat.usda")
    anim = write_animation(random_motion(24, seed=3), out / "anim_shot_sample_0.usda", skeleton, frame=FRAME)
    room = out / "room.usda"
    stage = Usd.Stage.CreateNew(str(room))
    floor = UsdGeom.Cube.Define(stage, "/Room/Floor")
    floor.AddScaleOp().Set((300.0, 1.0, 300.0))
    stage.SetDefaultPrim(stage.GetPrimAtPath("/Room"))
    UsdGeom.SetStageUpAxis(stage, "Z")
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    stage.Save()
    shot = write_shot(out / "shot.usda", room, cat, {"sample_0": anim}, FRAME, 30.0, 0, 23)
    return {"cat": cat, "animation": anim, "shot": shot}


@pytest.mark.parametrize("name", ["cat", "animation", "shot"])
def test_layer_matches_its_golden(layers, name, usd_golden, usd_assert_valid):
    usd_assert_valid(layers[name])
    usd_golden(layers[name], name, folder=GOLDEN)
