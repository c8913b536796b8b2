"""The scene cache goes stale when the stage changes, and tests never write it into the home folder."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from pxr import Gf, Usd, UsdGeom

from pets_usd.usd.scene_cache import cache_dir, cached_scene_geometry


def _room(path: Path, height: float) -> Path:
    stage = Usd.Stage.CreateNew(str(path)) if not path.exists() else Usd.Stage.Open(str(path))
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdGeom.SetStageUpAxis(stage, "Y")
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/R").GetPrim())
    cube = UsdGeom.Cube.Define(stage, "/R/Table")
    cube.CreateSizeAttr(1.0)
    xf = UsdGeom.Xformable(cube)
    xf.ClearXformOpOrder()
    xf.AddTranslateOp().Set(Gf.Vec3d(0, height / 2, 0))
    xf.AddScaleOp().Set(Gf.Vec3f(1, height, 1))
    stage.GetRootLayer().Save()
    return path


def test_scene_cache_goes_stale_after_an_edit(tmp_path, monkeypatch):
    monkeypatch.setenv("PETS_USD_CACHE_DIR", str(tmp_path / "cache"))
    path = _room(tmp_path / "room.usda", 0.5)
    first, hit = cached_scene_geometry(Usd.Stage.Open(str(path)))
    assert not hit and first.points[:, 1].max() == pytest.approx(0.5, abs=1e-6)
    again, hit = cached_scene_geometry(Usd.Stage.Open(str(path)))
    assert hit
    _room(path, 0.8)  # the table grows: same prims, new values
    edited, hit = cached_scene_geometry(Usd.Stage.Open(str(path)))
    assert not hit, "the cache served the geometry of the stage before the edit"
    assert edited.points[:, 1].max() == pytest.approx(0.8, abs=1e-6)  # float32 points


def test_the_test_session_cache_is_a_temporary_folder():
    assert Path(os.environ["PETS_USD_CACHE_DIR"]).resolve() != (Path.home() / ".cache" / "pets-usd").resolve()
    assert not str(cache_dir().resolve()).startswith(str((Path.home() / ".cache").resolve()))
