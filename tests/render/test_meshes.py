"""USD mesh conversion: triangulation, winding, welding of faceVarying primvars, normals, gprims."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, Vt

from pets_usd.render.meshes import collect_meshes, triangulate, vertex_normals


def test_triangulate_fans_polygons_and_drops_holes():
    corners, face = triangulate(np.array([3, 4, 5, 2]), np.arange(14), holes=np.array([2]))
    assert corners.tolist() == [[0, 1, 2], [3, 4, 5], [3, 5, 6]]
    assert face.tolist() == [0, 1, 1]
    left, _ = triangulate(np.array([3]), np.arange(3), left_handed=True)
    assert left.tolist() == [[0, 2, 1]]


def _stage_with_quad(orientation="rightHanded", st_interp="faceVarying", normals=False, scheme="none"):
    stage = Usd.Stage.CreateInMemory()
    mesh = UsdGeom.Mesh.Define(stage, "/M")
    mesh.CreatePointsAttr([Gf.Vec3f(0, 0, 0), Gf.Vec3f(1, 0, 0), Gf.Vec3f(1, 1, 0), Gf.Vec3f(0, 1, 0)])
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    mesh.CreateOrientationAttr(orientation)
    mesh.CreateSubdivisionSchemeAttr(scheme)
    st = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, st_interp)
    if st_interp == "faceVarying":  # indexed: two corners share one value
        st.Set([Gf.Vec2f(0, 0), Gf.Vec2f(1, 0), Gf.Vec2f(1, 1)])
        st.SetIndices(Vt.IntArray([0, 1, 2, 2]))
    else:
        st.Set([Gf.Vec2f(0, 0), Gf.Vec2f(1, 0), Gf.Vec2f(1, 1), Gf.Vec2f(0, 1)])
    if normals:
        mesh.CreateNormalsAttr([Gf.Vec3f(0, 0, 1)] * 4)
        mesh.SetNormalsInterpolation("faceVarying")
    return stage


def _geometric_normal(m, pos):
    t = m.triangles[0]
    return np.cross(pos[t[1]] - pos[t[0]], pos[t[2]] - pos[t[0]])


@pytest.mark.parametrize("orientation,sign", [("rightHanded", 1.0), ("leftHanded", -1.0)])
def test_winding_follows_orientation(orientation, sign):
    stage = _stage_with_quad(orientation)
    (m,) = collect_meshes(stage, 0.0)
    pos = m.world_positions(0.0)
    assert np.sign(_geometric_normal(m, pos)[2]) == sign


def test_face_varying_st_is_welded_by_value_and_flipped_for_mitsuba():
    stage = _stage_with_quad()
    (m,) = collect_meshes(stage, 0.0)
    # corners 2 and 3 share st (1,1) but not a point: still 4 render vertices; 2 triangles.
    assert m.vertex_count == 4 and len(m.triangles) == 2
    pos = m.world_positions(0.0)
    for p, uv in zip(pos, m.uvs):
        i = int(np.argmin(np.linalg.norm(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]) - p, axis=1)))
        expected_st = [(0, 0), (1, 0), (1, 1), (1, 1)][i]
        assert uv.tolist() == pytest.approx([expected_st[0], 1 - expected_st[1]])
    assert not m.smooth and m.world_normals(0.0) is None  # subdivisionScheme none, no normals: faceted


def test_authored_normals_and_smooth_default():
    stage = _stage_with_quad(normals=True)
    (m,) = collect_meshes(stage, 0.0)
    np.testing.assert_allclose(m.world_normals(0.0), [[0, 0, 1]] * m.vertex_count, atol=1e-6)
    stage2 = _stage_with_quad(scheme="catmullClark")
    (s,) = collect_meshes(stage2, 0.0)
    assert s.smooth and np.allclose(np.abs(s.world_normals(0.0)[:, 2]), 1.0)


def test_vertex_normals_of_a_tetrahedron_point_outwards():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    tris = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    n = vertex_normals(pts, tris)
    centre = pts.mean(0)
    assert (np.einsum("ij,ij->i", n, pts - centre) > 0).all()


def test_cube_and_sphere_gprims_invisible_and_guides_skipped():
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.Cube.Define(stage, "/Cube").CreateSizeAttr(2.0)
    UsdGeom.Sphere.Define(stage, "/Sphere").CreateRadiusAttr(0.5)
    UsdGeom.Cube.Define(stage, "/Hidden").CreateVisibilityAttr("invisible")
    UsdGeom.Cube.Define(stage, "/Guide").CreatePurposeAttr("guide")
    meshes = {m.path: m for m in collect_meshes(stage, 0.0)}
    assert set(meshes) == {"/Cube", "/Sphere"}
    cube = meshes["/Cube"].world_positions(0.0)
    assert cube.min() == pytest.approx(-1.0) and cube.max() == pytest.approx(1.0)
    sphere = meshes["/Sphere"].world_positions(0.0)
    np.testing.assert_allclose(np.linalg.norm(sphere, axis=1), 0.5, atol=1e-9)


def test_xform_time_samples_move_the_mesh():
    stage = _stage_with_quad()
    op = UsdGeom.Xformable(stage.GetPrimAtPath("/M")).AddTranslateOp()
    op.Set(Gf.Vec3d(0, 0, 0), 0)
    op.Set(Gf.Vec3d(2, 0, 0), 10)
    (m,) = collect_meshes(stage, 0.0)
    assert m.poser.varying
    np.testing.assert_allclose(m.world_positions(5.0) - m.world_positions(0.0), [[1, 0, 0]] * 4, atol=1e-9)


def test_gprims_are_closed_and_wound_outwards():
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.Cube.Define(stage, "/Cube")
    UsdGeom.Sphere.Define(stage, "/Sphere")
    UsdGeom.Cylinder.Define(stage, "/Cylinder").CreateAxisAttr("Y")
    cone = UsdGeom.Cone.Define(stage, "/Cone")
    cone.CreateHeightAttr(4.0)
    cone.CreateAxisAttr("X")
    meshes = {m.path: m for m in collect_meshes(stage, 0.0)}
    assert set(meshes) == {"/Cube", "/Sphere", "/Cylinder", "/Cone"}
    for path, m in meshes.items():
        p = m.world_positions(0.0)
        t = m.triangles
        n = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
        outward = np.einsum("ij,ij->i", n, p[t].mean(axis=1) - p.mean(axis=0))
        assert (outward > 0).all(), path
    cone_pts = meshes["/Cone"].world_positions(0.0)
    assert cone_pts[:, 0].min() == pytest.approx(-2.0) and cone_pts[:, 0].max() == pytest.approx(2.0)
