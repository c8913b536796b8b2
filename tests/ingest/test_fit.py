"""Fitting template motion to per-frame geometry made from a known motion."""

from __future__ import annotations

import numpy as np
import pytest
from pets_usd.cli.main import EXIT_INPUT  # bad input file or an existing output: exit 3


def _known_motion(cat, num_frames=8, seed=1):
    from pets_usd.core.geometry.rotations import yaw_matrix

    rng = np.random.default_rng(seed)
    t = np.arange(num_frames)
    so3 = np.zeros((num_frames, cat.skeleton.num_joints, 3))
    for j in range(cat.skeleton.num_joints):
        so3[:, j] = rng.uniform(0.05, 0.35, 3) * np.sin(0.4 * t[:, None] + rng.uniform(0, 2 * np.pi, 3))
    root = np.tile(np.eye(4), (num_frames, 1, 1))
    root[:, :3, :3] = yaw_matrix(0.8 + 0.15 * t)
    root[:, :3, 3] = np.stack([0.03 * t, 0.01 * np.sin(t), 0.05 * t], 1) + [0.5, 0, -0.2]
    return so3, root


def _frames(cat, so3, root, n=3000, noise=0.002, seed=2):
    from pets_usd.core.kinematics.skinning import pose_points

    rng = np.random.default_rng(seed)
    pts = pose_points(cat.skeleton, cat.points, cat.joint_indices, cat.joint_weights, so3, root)
    sub = rng.choice(cat.num_vertices, n, replace=False)
    return [p[sub] + rng.normal(0, noise, (n, 3)) for p in pts]


def _model_point_precision(points, faces, model_points: int) -> float:
    """How finely the fit can place the surface, metres: it matches ``model_points`` vertices of the
    template to the data, and a displacement shorter than their spacing barely changes a nearest-point
    match. For points spread over area A (density rho = n / A) the mean nearest-neighbour distance is
    1 / (2 sqrt(rho)) (planar Poisson process)."""
    import trimesh

    return 0.5 * float(np.sqrt(trimesh.Trimesh(points, faces, process=False).area / model_points))


def test_fit_recovers_known_motion():
    import torch

    from pets_usd.ingest.fit import FitConfig, fit_motion
    from pets_usd.core.kinematics.skinning import joint_world_positions
    from pets_usd.core.species.template import default_cat

    torch.set_num_threads(1)
    cat = default_cat()
    so3, root = _known_motion(cat)
    frames = _frames(cat, so3, root)  # 8 frames, 2 mm noise
    config = FitConfig(steps_root=40, steps_coarse=80, steps_fine=100)
    result = fit_motion(frames, cat, config)
    gt = joint_world_positions(cat.skeleton, so3, root)
    got = result.motion.joint_positions(result.skeleton)
    err = np.linalg.norm(gt - got, axis=-1).mean() / cat.skeleton.body_length
    # Bound: the model points' precision (600 of the template's 0.339 m^2: 11.9 mm = 0.026 body
    # lengths; the 2 mm data noise is far below it). Measured 0.011 (margin 2.4).
    bound = _model_point_precision(cat.points, cat.faces, config.model_points) / cat.skeleton.body_length
    assert err <= bound, (err, bound)
    # the fit is an improvement on the rest pose at the fitted root
    rest = joint_world_positions(cat.skeleton, np.zeros_like(so3), result.motion.root)
    assert np.linalg.norm(gt - rest, axis=-1).mean() / cat.skeleton.body_length > 2 * err


def test_fit_cli_writes_layer_from_files(tmp_path, capsys):
    import trimesh

    from pets_usd.cli.main import main
    from pets_usd.core.species.template import default_cat
    from pets_usd.usd.validate import validate_layer

    cat = default_cat()
    so3, root = _known_motion(cat, num_frames=3)
    frames = _frames(cat, so3, root, n=800)
    folder = tmp_path / "frames"
    folder.mkdir()
    for i, f in enumerate(frames):  # Z-up centimetre point clouds
        trimesh.PointCloud(f[:, [0, 2, 1]] * [1, -1, 1] * 100).export(folder / f"{i:05d}.ply")
    out = tmp_path / "anim.usda"
    code = main(["fit", str(folder), "-o", str(out), "--up", "z", "--units", "cm", "--steps", "20",
                 "--model-points", "300", "--data-points", "400", "--fps", "24"])
    assert code == 0, capsys.readouterr().err
    assert validate_layer(out) == []
    from tests.ingest.compose import composed_motion

    template = tmp_path / "cat.usda"
    assert main(["template", "-o", str(template)]) == 0
    motion = composed_motion(template, out)
    assert motion.num_frames == 3 and motion.fps == 24


def test_fit_bad_input(tmp_path, capsys):
    from pets_usd.cli.main import main

    assert main(["fit", str(tmp_path / "missing"), "-o", str(tmp_path / "a.usda")]) == EXIT_INPUT
    assert "no such file or folder" in capsys.readouterr().err
    (tmp_path / "f").mkdir()
    (tmp_path / "f" / "0.xyz").write_text("1 2 nan\n" * 20)
    assert main(["fit", str(tmp_path / "f"), "-o", str(tmp_path / "a.usda")]) == EXIT_INPUT
    err = capsys.readouterr().err
    assert "NaN" in err and "0.xyz" in err and "Traceback" not in err
    assert not (tmp_path / "a.usda").exists()


def test_fit_bone_lengths_stay_near_one():
    import torch

    from pets_usd.ingest.fit import FitConfig, fit_motion
    from pets_usd.core.species.template import default_cat

    torch.set_num_threads(1)
    cat = default_cat()
    so3, root = _known_motion(cat, num_frames=4)
    result = fit_motion(_frames(cat, so3, root), cat, FitConfig(fit_bone_lengths=True, steps_coarse=60, steps_fine=60))
    assert np.abs(result.bone_scales - 1).max() < 0.3
    for a, b in cat.skeleton.symmetry:  # one scale per left/right pair
        assert result.bone_scales[a] == result.bone_scales[b]


def test_fit_is_deterministic(tmp_path):
    from pets_usd.ingest.fit import FitConfig, fit_frames
    from pets_usd.core.species.template import default_cat

    cat = default_cat()
    so3, root = _known_motion(cat, num_frames=2)
    folder = tmp_path / "f"
    folder.mkdir()
    for i, f in enumerate(_frames(cat, so3, root, n=300)):
        np.save(folder / f"{i:03d}.npy", f)
    cfg = FitConfig(model_points=200, data_points=300, steps_root=5, steps_coarse=10, steps_fine=10)
    a, _ = fit_frames(folder, tmp_path / "a.usda", config=cfg)
    b, _ = fit_frames(folder, tmp_path / "b.usda", config=cfg)
    assert a.read_bytes() == b.read_bytes()


def test_fit_lab4d_main_frame_meshes(tmp_path):
    """Lab4D ``main`` per-frame meshes (camera space) -> motion on the imported asset."""
    import sys
    from pathlib import Path

    import torch

    sys.path.insert(0, str(Path(__file__).parent))
    from lab4d_fixtures import CV, fk, write_lab4d_export

    from pets_usd.ingest.fit import FitConfig, fit_frames
    from pets_usd.ingest.lab4d import Lab4DImportConfig, import_lab4d
    from pets_usd.core.species.quad import QUAD_PARENTS, quad_from_rest
    from pets_usd.usd.asset import read_cat_asset

    torch.set_num_threads(1)
    fx = write_lab4d_export(tmp_path / "export", "main", None, num_frames=4, max_vertices=2500)
    out = import_lab4d(fx.folder, tmp_path / "usd", Lab4DImportConfig(world_scale=fx.scale))
    anim, result = fit_frames(str(fx.folder / "cat-[0-9][0-9][0-9][0-9][0-9].obj"), tmp_path / "fit.usda", out["cat"],
                              FitConfig(model_points=500, data_points=1000, steps_root=40, steps_coarse=60,
                                        steps_fine=60, keyframe_step=2), up="-y", scale=fx.scale)
    cat = read_cat_asset(out["cat"])
    got = result.motion.joint_positions(cat.skeleton)
    # truth: the export's joints in its (camera) world, OpenCV axes -> Y-up metres
    ref = fk(fx.rest, QUAD_PARENTS, fx.so3)[..., :3, 3]
    ref = (np.einsum("tab,tnb->tna", fx.object_to_world[:, :3, :3], ref) + fx.object_to_world[:, None, :3, 3]) @ CV.T * fx.scale
    body = quad_from_rest(fx.rest).body_length * fx.scale
    err = np.linalg.norm(got - ref, axis=-1).mean() / body
    assert err < 0.03, err  # measured ~0.014 (not derived: above the 500 model points' precision, 0.0074)
