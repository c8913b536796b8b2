"""BVH: parser and FK against an outside reference, UsdSkel round trip, retargeting."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from bvh_fixtures import write_quad_bvh  # noqa: E402

from pets_usd.cli.main import EXIT_INPUT  # bad input file or an existing output: exit 3
from pets_usd.core.errors import InputError  # noqa: E402
from pets_usd.ingest.bvh import RetargetConfig, parse_bvh, retarget_to_quad, write_bvh_skeleton  # noqa: E402


def _validate(path):
    from pxr import Usd, UsdValidation

    stage = Usd.Stage.Open(str(path))
    ctx = UsdValidation.ValidationContext(UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    return [e for e in ctx.Validate(stage) if e.GetType() == UsdValidation.ValidationErrorType.Error]


@pytest.mark.parametrize("up,units,seed", [("y", "cm", 0), ("z", "m", 1), ("y", "m", 2), ("z", "cm", 3)])
def test_usdskel_world_positions_match_reference_fk(tmp_path, up, units, seed):
    from pxr import Usd, UsdGeom, UsdSkel

    bvh = tmp_path / "walk.bvh"
    ref = write_quad_bvh(bvh, num_frames=24, up=up, units=units, seed=seed)
    clip = parse_bvh(bvh)
    assert clip.num_frames == 24 and clip.names == ref["names"]
    out = write_bvh_skeleton(clip, tmp_path / "walk.usda", up=up, units="auto")
    stage = Usd.Stage.Open(str(out))
    assert UsdGeom.GetStageUpAxis(stage) == up.upper()
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(0.01 if units == "cm" else 1.0)
    assert stage.GetDefaultPrim().GetPath() == "/Mocap"
    query = UsdSkel.Cache().GetSkelQuery(UsdSkel.Skeleton(stage.GetPrimAtPath("/Mocap/Skel")))
    size = np.ptp(ref["world"].reshape(-1, 3), axis=0).max()
    for f in range(clip.num_frames):
        world = np.array(query.ComputeJointWorldTransforms(UsdGeom.XformCache(f)))[:, 3, :3]
        assert np.abs(world - ref["world"][f]).max() / size < 1e-5
    assert _validate(out) == []


def test_bvh_layer_is_deterministic(tmp_path):
    bvh = tmp_path / "a.bvh"
    write_quad_bvh(bvh, num_frames=8)
    a = write_bvh_skeleton(parse_bvh(bvh), tmp_path / "a.usda").read_bytes()
    b = write_bvh_skeleton(parse_bvh(bvh), tmp_path / "b.usda").read_bytes()
    assert a == b


@pytest.mark.parametrize("up,units", [("y", "cm"), ("z", "m")])
def test_retarget_paws_follow_source_feet(tmp_path, up, units):
    from pets_usd.core.axes import up_axis_matrix
    from pets_usd.core.species.quad import quad_skeleton

    bvh = tmp_path / "walk.bvh"
    ref = write_quad_bvh(bvh, num_frames=60, up=up, units=units, seed=4)
    skel = quad_skeleton()
    motion, jmap = retarget_to_quad(parse_bvh(bvh), skel, RetargetConfig(up=up, units=units))
    assert jmap["L_hip"] == "LeftUpLeg" and jmap["root"] == "Hips" and jmap["tail1"] == "Tail"
    assert jmap["spine3"] == "Spine1" and jmap["spine2"] == "Spine"  # the joint the front legs hang off
    paws = motion.joint_positions(skel)[:, list(skel.paw_joints)]
    feet = (up_axis_matrix(up)[:3, :3] @ ref["feet"][..., None])[..., 0] * (0.01 if units == "cm" else 1.0)
    # in the body frame (root removed), so the test is about the legs moving
    c = up_axis_matrix(up)[:3, :3]
    hips = (c @ ref["world"][:, 0, :, None])[..., 0] * (0.01 if units == "cm" else 1.0)
    hips_rot = c @ ref["hips_rotation"] @ c.T
    feet_rel = np.einsum("tba,tkb->tka", hips_rot, feet - hips[:, None])
    root_rot = motion.root[:, :3, :3]
    paws_rel = np.einsum("tba,tkb->tka", root_rot, paws - motion.root_translation[:, None])
    for k in range(4):
        for a in range(3):
            if np.std(feet_rel[:, k, a]) < 1e-3:
                continue
            r = np.corrcoef(paws_rel[:, k, a], feet_rel[:, k, a])[0, 1]
            assert r > 0.95, (skel.names[skel.paw_joints[k]], "xyz"[a], r)
        assert np.corrcoef(paws[:, k, 2], feet[:, k, 2])[0, 1] > 0.95


BAD_BVH = {
    "no_motion": "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xrotation Yrotation Zrotation\n}\n",
    "bad_channel": "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 1 Wrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0.03\n0\n",
    "short_frame": "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xrotation Yrotation Zrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0.03\n0 0\n",
    "frame_count": "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 1 Xrotation\n}\nMOTION\nFrames: 3\nFrame Time: 0.03\n0\n1\n",
    "nan": "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 1 Xrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0.03\nnan\n",
    "unclosed": "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 1 Xrotation\nMOTION\nFrames: 1\nFrame Time: 0.03\n0\n",
}


@pytest.mark.parametrize("case", sorted(BAD_BVH))
def test_malformed_bvh_names_file_and_problem(tmp_path, case):
    path = tmp_path / f"{case}.bvh"
    path.write_text(BAD_BVH[case])
    with pytest.raises(InputError) as info:
        parse_bvh(path)
    msg = str(info.value)
    assert msg.startswith(str(path)) and "\n" not in msg


def test_missing_bvh(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        parse_bvh(tmp_path / "nope.bvh")


def test_cli_bvh_own_skeleton_and_retarget(tmp_path, capsys):
    from pets_usd.cli.main import main
    from pets_usd.usd.validate import validate_layer

    bvh = tmp_path / "walk.bvh"
    write_quad_bvh(bvh, num_frames=12, up="z", units="cm")
    own = tmp_path / "own.usda"
    assert main(["import", "bvh", str(bvh), "-o", str(own), "--up", "z", "--units", "cm"]) == 0
    assert validate_layer(own) == []
    cat = tmp_path / "cat.usda"
    assert main(["template", "-o", str(cat)]) == 0
    anim = tmp_path / "anim.usda"
    assert main(["import", "bvh", str(bvh), "-o", str(anim), "--up", "z", "--retarget-to", str(cat)]) == 0
    assert validate_layer(anim) == []
    from tests.ingest.compose import composed_motion

    motion = composed_motion(cat, anim)
    assert motion.num_frames == 12 and motion.num_joints == 25
    assert np.abs(motion.so3).max() > 0.1
    # an explicit map naming an unknown joint is refused, nothing written
    bad = tmp_path / "map.json"
    bad.write_text('{"L_hip": "NoSuchJoint"}')
    out = tmp_path / "x.usda"
    assert main(["import", "bvh", str(bvh), "-o", str(out), "--retarget-to", str(cat), "--map", str(bad)]) == EXIT_INPUT
    err = capsys.readouterr().err
    assert "NoSuchJoint" in err and str(bad) in err and not out.exists()
    # a layer is never overwritten without --force
    assert main(["import", "bvh", str(bvh), "-o", str(own)]) == EXIT_INPUT
    assert main(["import", "bvh", str(bvh), "-o", str(own), "--force", "--up", "z"]) == 0


def _leg_lengths(chain_offsets) -> np.ndarray:
    return np.linalg.norm(np.asarray(chain_offsets, dtype=np.float64), axis=1)


def _source_chain(upper: str, lower: str, end: str) -> np.ndarray:
    """Bone lengths of a fixture leg (metres): the two joints below ``upper`` and the End Site."""
    from bvh_fixtures import END_SITES, QUAD_BVH

    offsets = {n: o for n, _, o in QUAD_BVH}
    return _leg_lengths([offsets[lower], offsets[end], END_SITES[end]])


@pytest.mark.parametrize("up,units", [("y", "cm"), ("z", "m")])
def test_retarget_root_travel_and_paw_swing_are_scaled_by_leg_length(tmp_path, up, units):
    """Not only correlated: the hip centre travels the source's root path times the hind-leg length ratio
    (retarget_to_quad's documented scale), and each paw swings about its leg's top joint with the
    source foot's amplitude times that leg's length ratio."""
    from bvh_fixtures import QUAD_BVH

    from pets_usd.core.axes import up_axis_matrix
    from pets_usd.core.species.quad import quad_skeleton

    bvh = tmp_path / "walk.bvh"
    ref = write_quad_bvh(bvh, num_frames=60, up=up, units=units, seed=4)
    skel = quad_skeleton()
    names = list(skel.names)
    motion, _ = retarget_to_quad(parse_bvh(bvh), skel, RetargetConfig(up=up, units=units))
    pos = motion.joint_positions(skel)
    c, unit = up_axis_matrix(up)[:3, :3], (0.01 if units == "cm" else 1.0)
    src_world = (c @ ref["world"][..., None])[..., 0] * unit  # [T, J, 3] canonical metres (the fixture faces +Z)
    src_feet = (c @ ref["feet"][..., None])[..., 0] * unit
    src_names = [n for n, _, _ in QUAD_BVH]

    def quad_chain(*joints) -> np.ndarray:
        return np.linalg.norm(np.diff(skel.rest_positions[[names.index(j) for j in joints]], axis=0), axis=1)

    hind_q, hind_s = quad_chain("L_hip", "L_knee", "L_ankle", "L_foot"), _source_chain("LeftUpLeg", "LeftLeg", "LeftFoot")
    k_hind = hind_q.sum() / hind_s.sum()
    # Root travel: exact up to float32 joint data (1e-6 m).
    hips = pos[:, [names.index("L_hip"), names.index("R_hip")]].mean(1)
    src_root = src_world[:, src_names.index("Hips")]
    assert np.ptp(src_root, axis=0).max() > 0.5  # the fixture walks (0.77 m along +Z)
    np.testing.assert_allclose(hips - hips[0], k_hind * (src_root - src_root[0]), atol=1e-6)

    legs = [("L_hand", "L_shoulder", "L_elbow", "L_wrist", "LeftArm", "LeftForeArm", "LeftHand", 0),
            ("L_foot", "L_hip", "L_knee", "L_ankle", "LeftUpLeg", "LeftLeg", "LeftFoot", 2)]
    for paw, top, mid, low, s_top, s_mid, s_low, foot in legs:
        lq, ls = quad_chain(top, mid, low, paw), _source_chain(s_top, s_mid, s_low)
        k = lq.sum() / ls.sum()
        # Each quad bone points where its source bone points, so the paw-from-leg-top vector is
        # sum_i Lq_i u_i(t) against the source's sum_i Ls_i u_i(t): its peak-to-peak on any axis differs
        # from k times the source's by at most 2 sum_i |Lq_i - k Ls_i| (derived from the two skeletons:
        # 4.1 cm for the hind leg, 5.8 cm for the front).
        bound = 2 * np.abs(lq - k * ls).sum()
        vq = pos[:, names.index(paw)] - pos[:, names.index(top)]
        vs = src_feet[:, foot] - src_world[:, src_names.index(s_top)]
        assert np.ptp(vs[:, 2]) > 2 * bound  # the swing is larger than the bound, so the check has teeth
        np.testing.assert_array_less(np.abs(np.ptp(vq, axis=0) - k * np.ptp(vs, axis=0)), bound, err_msg=paw)
