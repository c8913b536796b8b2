import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel

from pets_usd.core.errors import InputError
from pets_usd.usd.scene import read_scene_geometry
from pets_usd.usd.scene_cache import cached_scene_geometry


def _cube(stage, path, centre, size):
    c = UsdGeom.Cube.Define(stage, path)
    c.CreateSizeAttr(1.0)
    c.AddTranslateOp().Set(Gf.Vec3d(*centre))
    c.AddScaleOp().Set(Gf.Vec3f(*size))
    return c


def test_gprims_transforms_units_and_axes(tmp_path):
    path = tmp_path / "z_cm.usda"
    s = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(s, "Z")
    UsdGeom.SetStageMetersPerUnit(s, 0.01)
    s.SetDefaultPrim(UsdGeom.Xform.Define(s, "/World").GetPrim())
    _cube(s, "/World/Box", (100, 0, 50), (20, 20, 100))  # 1 m tall in Z, centred 50 cm up
    for t in ("Sphere", "Cylinder", "Capsule", "Cone", "Plane"):
        getattr(UsdGeom, t).Define(s, f"/World/{t}").AddTranslateOp().Set(Gf.Vec3d(-300, 0, 0))
    guide = _cube(s, "/World/Guide", (0, 0, 500), (1, 1, 1))
    guide.CreatePurposeAttr(UsdGeom.Tokens.guide)
    hidden = _cube(s, "/World/Hidden", (0, 0, 900), (1, 1, 1))
    hidden.MakeInvisible()
    s.Save()
    mesh = read_scene_geometry(path)
    lo, hi = mesh.bounds()
    assert hi[1] == pytest.approx(1.0)  # Z-up centimetres -> Y-up metres, guide and hidden skipped
    box = mesh.points[mesh.points[:, 0] > 0.5]
    np.testing.assert_allclose(box.min(0), [0.9, 0.0, -0.1], atol=1e-9)
    np.testing.assert_allclose(box.max(0), [1.1, 1.0, 0.1], atol=1e-9)
    assert lo[0] == pytest.approx(-3.0 - 0.01, abs=0.02)


def test_instancing_payload_and_point_instancer(tmp_path):
    proto = tmp_path / "chair.usda"
    ps = Usd.Stage.CreateNew(str(proto))
    ps.SetDefaultPrim(UsdGeom.Xform.Define(ps, "/Chair").GetPrim())
    _cube(ps, "/Chair/Seat", (0, 0.45, 0), (0.4, 0.05, 0.4))
    ps.Save()
    path = tmp_path / "room.usda"
    s = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageMetersPerUnit(s, 1.0)
    s.SetDefaultPrim(UsdGeom.Xform.Define(s, "/Room").GetPrim())
    for i in range(3):
        p = UsdGeom.Xform.Define(s, f"/Room/Chair{i}")
        p.AddTranslateOp().Set(Gf.Vec3d(i * 1.0, 0, 0))
        p.GetPrim().GetReferences().AddReference(str(proto))
        p.GetPrim().SetInstanceable(True)
    pay = UsdGeom.Xform.Define(s, "/Room/Payloaded")
    pay.AddTranslateOp().Set(Gf.Vec3d(0, 0, 5))
    pay.GetPrim().GetPayloads().AddPayload(str(proto))
    inst = UsdGeom.PointInstancer.Define(s, "/Room/Stools")
    _cube(s, "/Room/Stools/Proto/Top", (0, 0.3, 0), (0.2, 0.02, 0.2))
    inst.CreatePrototypesRel().SetTargets([Sdf.Path("/Room/Stools/Proto")])
    inst.CreateProtoIndicesAttr([0, 0])
    inst.CreatePositionsAttr([Gf.Vec3f(0, 0, -3), Gf.Vec3f(2, 0, -3)])
    s.Save()
    mesh = read_scene_geometry(path)
    assert mesh.num_triangles == 12 * (3 + 1 + 2)
    tops = mesh.points[np.isclose(mesh.points[:, 1], 0.31)]
    assert sorted(set(np.round(tops[:, 0] + 0.1, 3))) == [0.0, 0.2, 2.0, 2.2]  # instanced stools at x=0 and x=2
    assert np.isclose(mesh.points[:, 2], 5.2).any()  # the payload is loaded


def test_empty_stage_and_garbage_are_clear_errors(tmp_path):
    empty = tmp_path / "empty.usda"
    s = Usd.Stage.CreateNew(str(empty))
    s.SetDefaultPrim(UsdGeom.Xform.Define(s, "/World").GetPrim())
    s.Save()
    with pytest.raises(InputError, match="no scene geometry"):
        read_scene_geometry(empty)
    garbage = tmp_path / "garbage.usda"
    garbage.write_text("#usda 1.0\n(((( not usd")
    with pytest.raises(InputError, match="garbage.usda"):
        read_scene_geometry(garbage)


def test_scene_cache_hits_on_unchanged_stage(tmp_path, monkeypatch):
    monkeypatch.setenv("PETS_USD_CACHE_DIR", str(tmp_path / "cache"))
    path = tmp_path / "room.usda"
    s = Usd.Stage.CreateNew(str(path))
    s.SetDefaultPrim(UsdGeom.Xform.Define(s, "/R").GetPrim())
    _cube(s, "/R/Floor", (0, -0.05, 0), (4, 0.1, 4))
    s.Save()
    stage = Usd.Stage.Open(str(path))
    a, hit_a = cached_scene_geometry(stage)
    b, hit_b = cached_scene_geometry(stage)
    assert not hit_a and hit_b
    np.testing.assert_array_equal(a.points, b.points)


def _baked_by_usdskel(path):
    """(triangle count, world points [N, 3], rest points [N, 3]) of every mesh, skinned by UsdSkel's own
    ``BakeSkinning`` at the first time code: an independent path to what read_scene_geometry returns."""
    src = Usd.Stage.Open(str(path))
    assert UsdGeom.GetStageUpAxis(src) == "Y" and UsdGeom.GetStageMetersPerUnit(src) == 1.0  # canonical already
    rest = [np.array(UsdGeom.Mesh(p).GetPointsAttr().Get(), dtype=float) for p in src.Traverse() if p.IsA(UsdGeom.Mesh)]
    stage = Usd.Stage.Open(src.Flatten())
    assert UsdSkel.BakeSkinning(stage.Traverse())
    t = Usd.TimeCode.EarliestTime()
    xc = UsdGeom.XformCache(t)
    triangles, world = 0, []
    for p in stage.Traverse():
        if p.IsA(UsdGeom.Mesh):
            m = UsdGeom.Mesh(p)
            triangles += int((np.array(m.GetFaceVertexCountsAttr().Get()) - 2).sum())  # a fan per polygon
            w = np.array(xc.GetLocalToWorldTransform(p))
            world.append(np.array(m.GetPointsAttr().Get(t), dtype=float) @ w[:3, :3] + w[3, :3])
    return triangles, np.concatenate(world), np.concatenate(rest)


def test_real_usd_wg_assets_read_as_scenes(shared_data):
    for name in ("RiggedSimple.usdz", "RiggedFigure.usdz"):
        mesh = read_scene_geometry(shared_data / "usd-wg" / name)
        triangles, world, rest = _baked_by_usdskel(shared_data / "usd-wg" / name)
        assert mesh.num_triangles == triangles  # 188 and 256: every polygon, once
        # the same points as UsdSkel's bake (float32 data: 1e-6 m), compared per axis as sorted sets
        assert mesh.points.shape == world.shape
        np.testing.assert_allclose(np.sort(mesh.points, 0), np.sort(world, 0), atol=1e-6)
        assert np.abs(np.sort(rest, 0) - np.sort(world, 0)).max() > 0.01  # posed, not the rest mesh
