"""What is cached with a scene (its geometry in this process, the outward-normal flags, tile binning,
face areas and grid on disk, the ray structures on the scene object) goes stale when the stage changes,
and gives the same answers as building it all again."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, Usd, UsdGeom, Vt

from pets_usd.generate.scene_query import SceneQuery, outward_normals
from pets_usd.usd import scene_cache
from pets_usd.usd.scene import SceneMesh, read_scene_geometry
from pets_usd.usd.scene_cache import cache_dir, cached_scene_geometry, derived_arrays, scene_cache_key, scene_memo


def _room(path, table_height: float):
    """A floor and an inward-wound mesh table (as the synth rooms write boxes), saved to ``path``."""
    stage = Usd.Stage.CreateNew(str(path)) if not path.exists() else Usd.Stage.Open(str(path))
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdGeom.SetStageUpAxis(stage, "Y")
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/R").GetPrim())
    floor = UsdGeom.Cube.Define(stage, "/R/Floor")
    floor.CreateSizeAttr(1.0)
    xf = UsdGeom.Xformable(floor)
    xf.ClearXformOpOrder()
    xf.AddTranslateOp().Set(Gf.Vec3d(0, -0.05, 0))
    xf.AddScaleOp().Set(Gf.Vec3f(4, 0.1, 4))
    lo, hi = np.array([0.5, 0.0, -0.4]), np.array([1.3, table_height, 0.4])
    v = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    quads = [[2, 3, 1, 0], [5, 7, 6, 4], [1, 5, 4, 0], [6, 7, 3, 2], [4, 6, 2, 0], [3, 7, 5, 1]]  # inwards
    mesh = UsdGeom.Mesh.Define(stage, "/R/Table")
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(v.astype(np.float32)))
    mesh.CreateFaceVertexCountsAttr([4] * 6)
    mesh.CreateFaceVertexIndicesAttr([i for q in quads for i in q])
    stage.GetRootLayer().Save()
    return path


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PETS_USD_CACHE_DIR", str(tmp_path / "cache"))
    scene_cache.clear_memory()
    yield tmp_path / "cache"
    scene_cache.clear_memory()


def _top(query: SceneQuery) -> float:
    return float(query.support_height(np.array([[0.9, 0.0]]), np.array([5.0]))[0])


def test_an_unchanged_stage_gives_the_same_scene_and_ray_structures(tmp_path, cache):
    path = _room(tmp_path / "room.usda", 0.5)
    a, hit_a = cached_scene_geometry(Usd.Stage.Open(str(path)))
    b, hit_b = cached_scene_geometry(Usd.Stage.Open(str(path)))
    assert not hit_a and hit_b and a is b
    qa, qb = SceneQuery(a), SceneQuery(b, body_length=0.6)
    assert qa.mesh is qb.mesh and qa.normals is qb.normals
    assert not a.points.flags.writeable and not qa.normals.flags.writeable


def test_cached_structures_go_stale_when_the_stage_is_edited(tmp_path, cache):
    path = _room(tmp_path / "room.usda", 0.5)
    first, _ = cached_scene_geometry(Usd.Stage.Open(str(path)))
    assert _top(SceneQuery(first)) == pytest.approx(0.5, abs=1e-6)
    key = scene_cache_key(first)
    assert (cache_dir() / f"{key}.inward-1.npz").exists()
    _room(path, 0.8)  # the table grows: same prims, same file size, new values
    edited, hit = cached_scene_geometry(Usd.Stage.Open(str(path)))
    assert not hit and edited is not first and scene_cache_key(edited) != key
    assert _top(SceneQuery(edited)) == pytest.approx(0.8, abs=1e-6), "a query answered with the stage before the edit"


def test_unsaved_edits_of_an_open_layer_give_a_new_key(tmp_path, cache):
    path = _room(tmp_path / "room.usda", 0.5)
    stage = Usd.Stage.Open(str(path))
    first, _ = cached_scene_geometry(stage)
    UsdGeom.Xformable(stage.GetPrimAtPath("/R/Floor")).GetOrderedXformOps()[0].Set(Gf.Vec3d(0, -1.05, 0))
    assert stage.GetRootLayer().dirty
    moved, hit = cached_scene_geometry(stage)
    assert not hit and moved.points[:, 1].min() == pytest.approx(-1.1, abs=1e-6)


def test_an_emptied_cache_folder_rebuilds_in_this_process_too(tmp_path, cache):
    import shutil

    path = _room(tmp_path / "room.usda", 0.5)
    first, _ = cached_scene_geometry(Usd.Stage.Open(str(path)))
    shutil.rmtree(cache)
    again, hit = cached_scene_geometry(Usd.Stage.Open(str(path)))
    assert not hit and again is not first


def test_derived_arrays_from_disk_match_a_fresh_build(tmp_path, cache):
    path = _room(tmp_path / "room.usda", 0.5)
    first, _ = cached_scene_geometry(Usd.Stage.Open(str(path)))
    built = SceneQuery(first).normals.copy()
    scene_cache.clear_memory()  # as a new process: geometry and flags come from the disk
    again, hit = cached_scene_geometry(Usd.Stage.Open(str(path)))
    assert hit and again is not first and scene_memo(again).get(("scene_query", False, 50_000)) is None
    calls = []
    flags = derived_arrays(again, "inward-1", lambda s: calls.append(1) or {})
    assert not calls and flags["inward"].any(), "the table's inward flags were not read back from the disk"
    np.testing.assert_array_equal(SceneQuery(again).normals, built)
    plain = read_scene_geometry(Usd.Stage.Open(str(path)))
    np.testing.assert_array_equal(outward_normals(plain.points, plain.faces), built)
    assert built[plain.points[plain.faces][:, :, 1].min(1) > 0.49][:, 1].max() == pytest.approx(1.0)  # top faces up


def test_a_damaged_derived_entry_is_rebuilt(tmp_path, cache):
    path = _room(tmp_path / "room.usda", 0.5)
    first, _ = cached_scene_geometry(Usd.Stage.Open(str(path)))
    SceneQuery(first)
    entry = cache_dir() / f"{scene_cache_key(first)}.inward-1.npz"
    entry.write_bytes(b"not an npz")
    scene_cache.clear_memory()
    again, _ = cached_scene_geometry(Usd.Stage.Open(str(path)))
    assert _top(SceneQuery(again)) == pytest.approx(0.5, abs=1e-6)


def test_scenes_not_read_through_the_cache_write_nothing(tmp_path, cache):
    scene = SceneMesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, 1]]), np.array([[0, 2, 1]]))
    SceneQuery(scene)
    assert scene_cache_key(scene) is None and not cache.exists()


def test_a_scene_with_ray_structures_still_pickles_and_its_memo_goes_with_it(tmp_path, cache):
    import gc
    import pickle

    path = _room(tmp_path / "room.usda", 0.5)
    scene, _ = cached_scene_geometry(Usd.Stage.Open(str(path)))
    _top(SceneQuery(scene))  # builds the ray structure (not picklable)
    copy = pickle.loads(pickle.dumps(scene))
    np.testing.assert_array_equal(copy.points, scene.points)
    assert scene_cache_key(copy) is None
    n = len(scene_cache._MEMOS)
    del copy
    gc.collect()
    assert len(scene_cache._MEMOS) == n - 1
