"""Rigging unseen cat meshes: the real Lab4D cat and the template turned Z-up."""

from __future__ import annotations

import numpy as np
import pytest

from pets_usd.cli.main import EXIT_INPUT  # bad input file or an existing output: exit 3
from pets_usd.core.errors import InputError
from pets_usd.ingest.rig import RigConfig, rig_mesh
from pets_usd.core.species.quad import QUAD_NAMES, QUAD_PARENTS

PARENTS = np.array(QUAD_PARENTS)
LINKS = PARENTS >= 0
CHAINS = {7: (4, 5, 6, 7), 11: (8, 9, 10, 11), 20: (17, 18, 19, 20), 24: (21, 22, 23, 24)}


def _length_ratios(got: np.ndarray, want: np.ndarray) -> np.ndarray:
    """got/want per link after the one global scale that best matches them (least squares)."""
    g, w = got[LINKS], want[LINKS]
    s = (g @ w) / (g @ g)
    return g * s / w


def _check_rig(path, template, result):
    import trimesh

    from pets_usd.usd.validate import validate_layer

    skel = template.skeleton
    mesh = trimesh.Trimesh(template.points, template.faces, process=False)
    inside = mesh.contains(skel.rest_positions)
    assert inside.all(), [QUAD_NAMES[i] for i in np.flatnonzero(~inside)]
    w = template.joint_weights
    assert np.allclose(w.sum(1), 1, atol=1e-5) and (w.max(1) > 0).all()  # normalised, every vertex influenced
    dominant = template.dominant_joint()
    for paw, chain in CHAINS.items():
        near = np.argsort(np.linalg.norm(template.points - skel.rest_positions[paw], axis=1))[:40]
        share = np.isin(dominant[near], chain).mean()
        assert share > 0.9, (QUAD_NAMES[paw], share)
    assert validate_layer(path) == []


def test_rig_real_lab4d_cat(shared_data, tmp_path):
    import trimesh

    src = shared_data / "lab4d-cat" / "cat-pikachu-mesh.obj"
    # Lab4D's object space is OpenCV-style: y down, head -z
    out, result = rig_mesh(src, tmp_path / "cat.usda", RigConfig(up="-y"))
    tpl = result.template
    assert result.legs_found
    assert tpl.skeleton.body_length == pytest.approx(0.45)
    _check_rig(out, tpl, result)
    # the skeleton Lab4D learned for this cat (frame 0, posed, same bone lengths)
    bones = trimesh.load(str(shared_data / "lab4d-cat" / "cat-pikachu-0-bone.obj"), process=False, maintain_order=True)
    joints = np.asarray(bones.vertices)[:450].reshape(25, 18, 3).mean(1)
    learned = np.linalg.norm(joints - joints[np.maximum(PARENTS, 0)], axis=1)
    ratio = dict(zip(np.array(QUAD_NAMES)[LINKS], _length_ratios(tpl.skeleton.bone_lengths(), learned)))
    # every link within 25% but tail4. Lab4D learned this cat's tail unevenly (its longest
    # tail link 1.87 x its shortest, over 1.25 / 0.75), so no tail with the template's even
    # spacing has all four tail links within 25% after one scale; the rig keeps that spacing.
    # Nor does this tail's shape mark Lab4D's joints (measured at the rig's 80-voxel grid): it
    # is a straight, evenly tapering tube (chord/arc 0.96, within 1.1 voxels of its chord, bends
    # under 10 degrees past the base); Lab4D's joints at 23/50/84% of its arc sit at no bend or
    # narrowing, and a polyline fit, bend maxima, taper changes or equal volumes miss the 25%.
    tail = learned[[13, 14, 15, 16]]
    assert tail.max() / tail.min() > 1.25 / 0.75
    off = {k: round(v, 2) for k, v in ratio.items() if abs(v - 1) > 0.25}
    assert set(off) <= {"tail4"}, off
    assert abs(ratio["tail4"] - 1) < 0.4, ratio
    # the hind legs are posed differently (one reaching back, one forward and raised): each
    # keeps its own pose, with the same paw size
    assert any("hind legs are posed differently" in n for n in result.notes)
    assert ratio["L_foot"] == pytest.approx(ratio["R_foot"], rel=0.05)


def test_rig_posed_template_raised_paw(tmp_path):
    """The template skinned with a raised, bent front paw and a hind leg swung back."""
    import trimesh

    from pets_usd.core.kinematics.skinning import joint_world_positions, pose_points
    from pets_usd.core.species.template import default_cat

    cat = default_cat()
    so3 = np.zeros((25, 3))
    so3[4], so3[5] = [-0.6, 0, 0], [1.2, 0, 0]  # L_shoulder forward, L_elbow bent: the paw off the floor
    so3[17], so3[18] = [0.5, 0, 0], [-0.5, 0, 0]  # L_hip back, L_knee
    posed = pose_points(cat.skeleton, cat.points, cat.joint_indices, cat.joint_weights, so3)
    want = joint_world_positions(cat.skeleton, so3)
    assert want[7, 1] > cat.skeleton.rest_positions[7, 1] + 0.03  # the left front paw is raised
    src = tmp_path / "posed.obj"
    trimesh.Trimesh(posed, cat.faces, process=False).export(src)
    out, result = rig_mesh(src, tmp_path / "cat.usda", RigConfig(units="m"))
    tpl = result.template
    _check_rig(out, tpl, result)
    got = tpl.skeleton.rest_positions - (tpl.points - posed).mean(0)
    assert any("front legs are posed differently" in n for n in result.notes)
    # each paw, wrist and ankle where the posed template has it, raised or reaching back
    for i in (6, 7, 10, 11, 19, 20, 23, 24):
        assert np.linalg.norm(got[i] - want[i]) < 0.035, (QUAD_NAMES[i], got[i], want[i])
    assert got[7, 1] > got[11, 1] + 0.015  # the raised paw is found raised
    ratio = _length_ratios(tpl.skeleton.bone_lengths(), cat.skeleton.bone_lengths())
    legs = [QUAD_NAMES.index(n) for n in ("L_elbow", "L_wrist", "L_hand", "L_knee", "L_ankle", "L_foot")]
    assert np.abs(ratio[np.searchsorted(np.flatnonzero(LINKS), legs)] - 1).max() <= 0.25


def test_rig_template_turned_z_up(tmp_path):
    import trimesh

    from pets_usd.core.species.template import default_cat

    cat = default_cat()
    y_to_z = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    src = tmp_path / "cat_zup.obj"
    trimesh.Trimesh(cat.points @ y_to_z.T * 100, cat.faces, process=False).export(src)  # Z-up centimetres
    out, result = rig_mesh(src, tmp_path / "cat.usda", RigConfig(up="z", units="cm"))
    tpl = result.template
    shift = (tpl.points - cat.points).mean(0)  # back in the canonical frame, metres (re-centred only)
    assert np.allclose(tpl.points - shift, cat.points, atol=2e-3) and abs(shift[1]) < 1e-6
    _check_rig(out, tpl, result)
    ratio = _length_ratios(tpl.skeleton.bone_lengths(), cat.skeleton.bone_lengths())
    assert np.abs(ratio - 1).max() <= 0.25, dict(zip(np.array(QUAD_NAMES)[LINKS], ratio.round(2)))
    # symmetric
    mirror = np.array([-1.0, 1, 1])
    for a, b in tpl.skeleton.symmetry:
        assert np.allclose(tpl.skeleton.rest_positions[a], tpl.skeleton.rest_positions[b] * mirror, atol=1e-9)


def test_forward_flag_and_auto_agree(tmp_path):
    import trimesh

    from pets_usd.core.species.template import default_cat

    cat = default_cat()
    turn = np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])  # the cat now faces +X
    src = tmp_path / "cat_x.obj"
    trimesh.Trimesh(cat.points @ turn.T, cat.faces, process=False).export(src)
    _, auto = rig_mesh(src, tmp_path / "a.usda", RigConfig(units="m"))
    _, flag = rig_mesh(src, tmp_path / "b.usda", RigConfig(units="m", forward="+x"))
    # the same rig up to a voxel or two (auto takes the principal axis, a hair off +X)
    assert np.abs(auto.template.skeleton.rest_positions - flag.template.skeleton.rest_positions).max() < 0.015
    assert auto.template.skeleton.rest_positions[3, 2] > 0  # head towards +Z


def test_rig_bad_input(tmp_path, capsys):
    import trimesh

    from pets_usd.cli.main import main

    with pytest.raises(InputError, match="no such file"):
        rig_mesh(tmp_path / "none.obj", tmp_path / "o.usda")
    flat = tmp_path / "flat.obj"
    trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], process=False).export(flat)
    assert main(["rig", str(flat), "-o", str(tmp_path / "o.usda")]) == EXIT_INPUT
    err = capsys.readouterr().err
    assert str(flat) in err and "Traceback" not in err
    assert not (tmp_path / "o.usda").exists()


def test_rig_is_deterministic(tmp_path):
    import trimesh

    from pets_usd.core.species.template import default_cat

    cat = default_cat()
    src = tmp_path / "cat.ply"
    trimesh.Trimesh(cat.points, cat.faces, process=False).export(src)
    a, _ = rig_mesh(src, tmp_path / "a.usda", RigConfig(resolution=48))
    b, _ = rig_mesh(src, tmp_path / "b.usda", RigConfig(resolution=48))
    assert a.read_bytes() == b.read_bytes()
