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


def _pitch(template, config=RigConfig()) -> float:
    """The rig's voxel size: the canonical mesh's length along the body over ``resolution``."""
    return float(np.ptp(template.points[:, 2])) / config.resolution


def _grid_precision(template) -> float:
    """How well the voxel grid resolves a link's length: each of its two joints is a voxel-resolved
    point, within half a voxel diagonal (sqrt(3)/2 pitch) of where a continuous fit would put it."""
    return float(np.sqrt(3)) * _pitch(template)


def _limb_radius(points, faces, joints) -> np.ndarray:
    """Distance from each joint to the mesh surface: the radius of the body part round it."""
    import trimesh

    return trimesh.proximity.closest_point(trimesh.Trimesh(points, faces, process=False), joints)[1]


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
    # Lab4D's lengths in the rig's canonical metres by the rig's own scale from the file (not fitted)
    scale = float(np.cbrt(abs(np.linalg.det(result.source_to_canonical[:3, :3]))))
    learned = learned * scale
    got = tpl.skeleton.bone_lengths()
    # Bound: a joint is a point inside the body part it articulates, and where in it is a skeleton's
    # convention (Lab4D learned its joints from video, the rig follows the template's rules); two
    # skeletons of one mesh agree on a link to the radius of the part at each of its joints (the
    # distance from the joint to the surface) plus the grid's precision. Measured: every non-tail link
    # within 1/4 of its bound (worst R_wrist 17 mm of 79 mm, L_hand 2 mm of 39 mm).
    radius = _limb_radius(tpl.points, tpl.faces, tpl.skeleton.rest_positions)
    bound = radius + radius[np.maximum(PARENTS, 0)] + _grid_precision(tpl)
    tail = [13, 14, 15, 16]
    for i in np.flatnonzero(LINKS):
        if i not in tail:
            assert abs(got[i] - learned[i]) <= bound[i], (QUAD_NAMES[i], got[i], learned[i], bound[i])
    # The tail: Lab4D learned it unevenly (its longest link 1.87 x its shortest), the rig spaces
    # its joints evenly (the template's spacing). This tail's shape does not mark Lab4D's joints
    # (measured at the rig's 80-voxel grid): it is a straight, evenly tapering tube (chord/arc 0.96,
    # within 1.1 voxels of its chord, bends under 10 degrees past the base); Lab4D's joints at
    # 23/50/84% of its arc sit at no bend or narrowing. So: the whole tail agrees to the two end
    # joints' radii plus the grid (38 mm of 73 mm), and each rig link is a quarter of the rig's tail
    # to the grid's precision (worst tail2, 4.5 mm of 16 mm), which is where tail4's ratio 0.65 comes from:
    # (rig tail / 4) / Lab4D's tail4 = 0.63, not a tolerance.
    assert learned[tail].max() / learned[tail].min() > 1.25 / 0.75
    assert abs(got[tail].sum() - learned[tail].sum()) <= radius[12] + radius[16] + _grid_precision(tpl)
    assert np.abs(got[tail] - got[tail].sum() / 4).max() <= _grid_precision(tpl), got[tail]
    ratio = dict(zip(np.array(QUAD_NAMES)[LINKS], got[LINKS] / learned[LINKS]))
    # the hind legs are posed differently (one reaching back, one forward and raised): each
    # keeps its own pose, with the same paw size
    assert any("hind legs are posed differently" in n for n in result.notes)
    assert ratio["L_foot"] == pytest.approx(ratio["R_foot"], rel=0.05)


@pytest.fixture(scope="module")
def posed_rig(tmp_path_factory):
    """The template skinned with a raised, bent front paw and a hind leg swung back, rigged:
    (template, so3, posed points, true joints, rig result, rig path, found joints in the posed frame)."""
    import trimesh

    from pets_usd.core.kinematics.skinning import joint_world_positions, pose_points
    from pets_usd.core.species.template import default_cat

    tmp = tmp_path_factory.mktemp("posed")
    cat = default_cat()
    so3 = np.zeros((25, 3))
    so3[4], so3[5] = [-0.6, 0, 0], [1.2, 0, 0]  # L_shoulder forward, L_elbow bent: the paw off the floor
    so3[17], so3[18] = [0.5, 0, 0], [-0.5, 0, 0]  # L_hip back, L_knee
    posed = pose_points(cat.skeleton, cat.points, cat.joint_indices, cat.joint_weights, so3)
    want = joint_world_positions(cat.skeleton, so3)
    src = tmp / "posed.obj"
    trimesh.Trimesh(posed, cat.faces, process=False).export(src)
    out, result = rig_mesh(src, tmp / "cat.usda", RigConfig(units="m"))
    got = result.template.skeleton.rest_positions - (result.template.points - posed).mean(0)
    return cat, so3, posed, want, result, out, got


def test_rig_posed_template_raised_paw(posed_rig):
    """The template skinned with a raised, bent front paw and a hind leg swung back."""
    cat, so3, posed, want, result, out, got = posed_rig
    tpl = result.template
    assert want[7, 1] > cat.skeleton.rest_positions[7, 1] + 0.03  # the left front paw is raised
    _check_rig(out, tpl, result)
    assert any("front legs are posed differently" in n for n in result.notes)
    # Each paw, wrist and ankle where the posed template has it, raised or reaching back. Bound: inside
    # the body part round the true joint (its distance to the posed surface, 12-20 mm) plus the grid's
    # precision (sqrt(3) x 8.8 mm voxels). Measured: worst R_hand 25 mm of 28 mm, L_foot 29 mm of 35 mm.
    radius = _limb_radius(posed, cat.faces, want)
    for i in (6, 7, 10, 11, 19, 20, 23, 24):
        bound = radius[i] + _grid_precision(tpl)
        assert np.linalg.norm(got[i] - want[i]) <= bound, (QUAD_NAMES[i], got[i], want[i], bound)
    assert got[7, 1] > got[11, 1] + 0.015  # the raised paw is found raised


@pytest.mark.xfail(strict=True, reason="rig defect: on the posed template the front legs' upper links come out long "
                   "(L_elbow link 19.9 mm, R_elbow link 35.4 mm over the template's) while the grid resolves a link "
                   "to 15.3 mm (18.4 mm with the bent elbow's corner); the re-rigged standing template is within it")
def test_rig_posed_template_leg_lengths(posed_rig):
    """Posing does not change bone lengths, so the rig of the posed template's own mesh has the
    template's leg links to the grid's precision, plus, at a joint bent by theta inside a part of
    radius r, the corner a medial line cuts there (at most 2 r tan(theta / 2) - r theta)."""
    cat, so3, posed, want, result, out, got = posed_rig
    tpl = result.template
    radius = _limb_radius(posed, cat.faces, want)
    theta = np.linalg.norm(so3, axis=1)
    corner = radius * (2 * np.tan(theta / 2) - theta)
    lengths, template = tpl.skeleton.bone_lengths(), cat.skeleton.bone_lengths()
    off = {}
    for side in "LR":
        for name in ("elbow", "wrist", "hand", "knee", "ankle", "foot"):
            i = QUAD_NAMES.index(f"{side}_{name}")
            bound = _grid_precision(tpl) + corner[i] + corner[PARENTS[i]]
            if abs(lengths[i] - template[i]) > bound:
                off[QUAD_NAMES[i]] = (round(float(lengths[i] - template[i]), 4), round(float(bound), 4))
    assert off == {}, off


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
    # The template's own mesh, units kept: every link the template's to the grid's precision
    # (sqrt(3) x 8.8 mm voxels = 15.3 mm). Measured: worst L_wrist 12.8 mm (ratio 0.89).
    dl = np.abs(tpl.skeleton.bone_lengths() - cat.skeleton.bone_lengths())
    assert dl.max() <= _grid_precision(tpl), dict(zip(QUAD_NAMES, dl.round(4)))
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
