"""Lab4D exports in both layouts, written here from a known motion, imported to USD."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from lab4d_fixtures import CV, bone_centres, fk, write_lab4d_export  # noqa: E402

from pets_usd.cli.main import EXIT_INPUT  # bad input file or an existing output: exit 3
from pets_usd.core.errors import InputError  # noqa: E402
from pets_usd.ingest.lab4d import Lab4DImportConfig, import_lab4d, read_export  # noqa: E402

CV4 = np.diag([1.0, -1.0, -1.0, 1.0])


def _source_mesh(mesh: str):
    """The mesh the export is written from: ``"real"`` is the Lab4D cat in ../shared/data, and where
    it is absent the case is skipped with its reason (and fails under ``CI``, tests/conftest.py's rule
    for ../shared), never swapped for another mesh; ``"template"`` (None) is the template's own mesh,
    a case of its own that always runs."""
    if mesh == "template":
        return None
    from tests.conftest import SHARED_DATA, need_shared

    p = SHARED_DATA / "lab4d-cat" / "cat-pikachu-mesh.obj"
    need_shared(p, "the real Lab4D cat mesh")
    return p


def _world_points(fx, points_obj_t: np.ndarray) -> np.ndarray:
    """Object-space points [T, N, 3] -> USD world metres, independently of the importer."""
    m = fx.object_to_world  # export world (CV axes) units
    out = np.einsum("tab,tnb->tna", m[:, :3, :3], points_obj_t) + m[:, None, :3, 3]
    return (out @ CV.T) * fx.scale


def _skel_world(shot: Path, times: int):
    from pxr import Usd, UsdGeom, UsdSkel

    stage = Usd.Stage.Open(str(shot))
    cache = UsdSkel.Cache()
    root = UsdSkel.Root(stage.GetPrimAtPath("/Shot/Cat"))
    cache.Populate(root, Usd.PrimDefaultPredicate)
    binding = cache.ComputeSkelBindings(root, Usd.PrimDefaultPredicate)[0]
    query = cache.GetSkelQuery(binding.GetSkeleton())
    skinning = binding.GetSkinningTargets()[0]
    mesh = UsdGeom.Mesh(skinning.GetPrim())
    rest_pts = mesh.GetPointsAttr().Get()
    joints, skinned = [], []
    for f in range(times):
        xc = UsdGeom.XformCache(f)
        joints.append(np.array(query.ComputeJointWorldTransforms(xc))[:, 3, :3])
        xforms = query.ComputeSkinningTransforms(f)
        from pxr import Vt

        pts = Vt.Vec3fArray(rest_pts)
        assert skinning.ComputeSkinnedPoints(xforms, pts, f)
        skel_to_world = np.array(xc.GetLocalToWorldTransform(binding.GetSkeleton().GetPrim())).T
        pts = np.array(pts, dtype=np.float64)
        skinned.append(pts @ skel_to_world[:3, :3].T + skel_to_world[:3, 3])
    del rest_pts
    return stage, np.stack(joints), np.stack(skinned)


@pytest.mark.parametrize("layout,dict_frames,mesh", [("main", False, "real"), ("ppr", False, "real"),
                                                     ("ppr", True, "real"), ("main", False, "template")])
def test_import_recovers_skeleton_and_motion(tmp_path, layout, dict_frames, mesh):
    from pets_usd.core.species.quad import QUAD_PARENTS, quad_from_rest, quad_skeleton
    from pets_usd.usd.validate import validate_layer

    fx = write_lab4d_export(tmp_path / "export", layout, _source_mesh(mesh), num_frames=6, dict_frames=dict_frames)
    out = import_lab4d(fx.folder, tmp_path / "usd", Lab4DImportConfig(world_scale=fx.scale))
    assert {"cat", "anim", "shot"} <= set(out)
    if layout == "ppr":
        assert {"scene", "camera"} <= set(out)
    body = quad_from_rest(fx.rest).body_length * fx.scale

    # the rest skeleton is recovered, and it is not the default template's
    from pets_usd.usd.asset import read_cat_asset

    cat = read_cat_asset(out["cat"])
    got = cat.skeleton.bone_lengths()
    want = quad_from_rest(fx.rest).bone_lengths() * fx.scale
    assert np.allclose(got, want, atol=1e-6 * body)
    default = quad_skeleton(body).bone_lengths()
    assert np.abs(got / np.maximum(default, 1e-9) - 1)[default > 0].max() > 0.15

    # joint world positions through UsdSkel == independent FK of the JSON
    stage, joints, skinned = _skel_world(out["shot"], fx.so3.shape[0])
    ref = _world_points(fx, fk(fx.rest, QUAD_PARENTS, fx.so3)[..., :3, 3])
    err = np.abs(joints - ref).max() / body
    assert err < 1e-5, err
    # the skinned rest mesh lands where the export's per-frame meshes are
    mesh_ref = _world_points(fx, fx.frame_points)
    mesh_err = np.linalg.norm(skinned - mesh_ref, axis=-1)
    assert mesh_err.max() / body < 1e-5, mesh_err.max() / body  # measured ~2.5e-7: same Gaussian bones, same DQS
    for p in out.values():
        assert validate_layer(p) == [], p


def test_bone_files_give_weights_and_scale_from_body_length(tmp_path):
    from pets_usd.ingest.lab4d import convert_export

    fx = write_lab4d_export(tmp_path / "e", "main", None, num_frames=3, max_vertices=800)
    r = convert_export(read_export(fx.folder))
    assert r.weights_from == "ellipsoids"
    assert r.template.skeleton.body_length == pytest.approx(0.45, rel=1e-9)  # no world scale: a cat's length
    for f in fx.folder.glob("*-bone.obj"):
        f.unlink()
    r2 = convert_export(read_export(fx.folder))
    assert r2.weights_from == "skeleton"
    w = r.template.joint_weights
    assert np.allclose(w.sum(1), 1, atol=1e-5)


def test_real_skeleton_drawing_is_recognised(tmp_path, shared_data):
    from pets_usd.ingest.lab4d import read_bone_ellipsoids, read_skeleton_drawing

    real = shared_data / "lab4d-cat" / "cat-pikachu-0-bone.obj"
    assert read_bone_ellipsoids(real, 25) is None
    joints = read_skeleton_drawing(real, 25)
    assert joints is not None and joints.shape == (25, 3)
    # left and right limbs of Lab4D's learned skeleton have the same lengths
    from pets_usd.core.species.quad import QUAD_PARENTS, QUAD_SYMMETRY

    par = np.maximum(np.array(QUAD_PARENTS), 0)
    lengths = np.linalg.norm(joints - joints[par], axis=1)
    for a, b in QUAD_SYMMETRY:
        assert lengths[a] == pytest.approx(lengths[b], rel=0.02)


@pytest.mark.parametrize("layout", ["main", "ppr"])
def test_skeleton_drawing_checks_the_recovered_skeleton(tmp_path, layout):
    from pets_usd.ingest.lab4d import convert_export

    fx = write_lab4d_export(tmp_path / "e", layout, None, num_frames=3, max_vertices=600, bone_style="drawing")
    r = convert_export(read_export(fx.folder))
    assert r.weights_from == "skeleton"
    assert r.drawing_error is not None and r.drawing_error < 1e-6


def test_deterministic_layers(tmp_path):
    fx = write_lab4d_export(tmp_path / "e", "ppr", None, num_frames=3, max_vertices=600)
    a = import_lab4d(fx.folder, tmp_path / "a")
    b = import_lab4d(fx.folder, tmp_path / "b")
    for k in a:
        assert a[k].read_bytes() == b[k].read_bytes(), k


def test_dataset_can_read_the_shot(tmp_path):
    from pets_usd.usd.animation import read_animation
    from pets_usd.usd.asset import read_cat_asset

    fx = write_lab4d_export(tmp_path / "e", "ppr", None, num_frames=4, max_vertices=600)
    out = import_lab4d(fx.folder, tmp_path / "usd", Lab4DImportConfig(fps=24))
    motion = read_animation(out["shot"], "/Shot/Cat")
    cat = read_cat_asset(out["shot"], "/Shot/Cat")
    assert motion.num_frames == 4 and motion.fps == 24 and motion.num_joints == cat.skeleton.num_joints
    from pets_usd.data.dataset import read_shot

    clips, scene, template, _, deps = read_shot(out["shot"])  # what the training dataset reads
    assert clips[0][0] == "lab4d" and clips[0][1].num_frames == 4
    assert len(scene.points) > 0 and template.skeleton.num_joints == 25
    from pxr import Usd

    stage = Usd.Stage.Open(str(out["shot"]))
    assert stage.GetPrimAtPath("/Shot/Scene").IsValid() and stage.GetPrimAtPath("/Shot/Camera").IsValid()
    assert stage.GetTimeCodesPerSecond() == 24


def _corrupt(folder: Path, key: str, fn):
    path = folder / "fg" / "motion.json"
    data = json.loads(path.read_text())
    data[key] = fn(data[key])
    path.write_text(json.dumps(data))
    return path


BAD = {
    "nan": ("field2cam", lambda v: [[[float("nan")] * 4] * 4] + v[1:], "NaN"),
    "non_rigid": ("field2cam", lambda v: [[[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]] + v[1:], "not a rigid"),
    "frame_count": ("joint_so3", lambda v: v[:-1], "mismatched frame counts"),
    "joint_count": ("joint_so3", lambda v: [f[:-1] for f in v], "the quad skeleton has 25"),
    "art_non_rigid": ("t_articulation", lambda v: [[[[1, 1, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]] * 25] + v[1:], "not a rigid"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_exports_fail_cleanly(tmp_path, case, capsys):
    from pets_usd.cli.main import main

    fx = write_lab4d_export(tmp_path / "e", "ppr", None, num_frames=3, max_vertices=300)
    key, fn, words = BAD[case]
    path = _corrupt(fx.folder, key, fn)
    with pytest.raises(InputError, match=words) as info:
        read_export(fx.folder)
    assert str(info.value).startswith(str(path))
    out = tmp_path / "usd"
    code = main(["import", "lab4d", str(fx.folder), "-o", str(out)])
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if "error" in line]
    assert code == EXIT_INPUT and len(errors) == 1 and str(path) in errors[0] and "Traceback" not in err
    assert not out.exists() or not any(out.iterdir())


def test_missing_and_mismatched_files(tmp_path, capsys):
    from pets_usd.cli.main import main

    assert main(["import", "lab4d", str(tmp_path / "nope"), "-o", str(tmp_path / "o")]) == EXIT_INPUT
    assert "no such folder" in capsys.readouterr().err
    fx = write_lab4d_export(tmp_path / "e", "main", None, num_frames=3, max_vertices=300)
    next(fx.folder.glob("cat-00001.obj")).unlink()
    with pytest.raises(InputError, match="mismatched frame counts"):
        read_export(fx.folder)
    (fx.folder / "cat.obj").unlink()
    with pytest.raises(InputError, match="rest mesh"):
        read_export(fx.folder)


def test_camera_projects_like_the_intrinsics(tmp_path):
    from pxr import Gf, Usd, UsdGeom

    from pets_usd.core.species.quad import QUAD_PARENTS

    fx = write_lab4d_export(tmp_path / "e", "ppr", None, num_frames=3, max_vertices=300)
    out = import_lab4d(fx.folder, tmp_path / "usd", Lab4DImportConfig(world_scale=fx.scale))
    stage = Usd.Stage.Open(str(out["shot"]))
    cam_prim = stage.GetPrimAtPath("/Shot/Camera")
    joints_obj = fk(fx.rest, QUAD_PARENTS, fx.so3)[..., :3, 3]
    world = _world_points(fx, joints_obj)  # USD world metres
    fxy, cxy = np.array([500.0, 510.0]), np.array([320.0, 240.0])  # the fixture's intrinsics, 640 x 480
    for f in range(3):
        # what the export says: pixel = K (field2cam_fg @ p_obj)
        cam_pts = joints_obj[f] @ fx.field2cam_fg[f, :3, :3].T + fx.field2cam_fg[f, :3, 3]
        want = cam_pts[:, :2] / cam_pts[:, 2:] * fxy + cxy
        gf_cam = UsdGeom.Camera(cam_prim).GetCamera(f)
        view = gf_cam.frustum.ComputeViewMatrix()
        proj = gf_cam.frustum.ComputeProjectionMatrix()
        m = np.array(view * proj)
        h = np.c_[world[f], np.ones(len(world[f]))] @ m
        ndc = h[:, :2] / h[:, 3:]
        got = np.stack([(ndc[:, 0] + 1) / 2 * 640, (1 - ndc[:, 1]) / 2 * 480], 1)
        assert np.abs(got - want).max() < 0.05, np.abs(got - want).max()  # pixels
    del Gf
