"""Physical checks on generated clips, with the full DQS-skinned template mesh."""

from __future__ import annotations

import numpy as np
import pytest

from pets_usd.core.motion import BEHAVIOURS, JUMP_BEHAVIOURS
from pets_usd.synth.checks import make_probe, penetration_depth, skin, sole_heights
from pets_usd.synth.surfaces import support_height

G = 9.81


def _all_clips(generated_clips, jump_clip):
    return list(generated_clips) + [jump_clip]


@pytest.fixture(scope="module")
def skinned(cat, rig, generated_clips, jump_clip):
    """(room, clip, full-mesh vertices [T, V, 3], probe over all vertices) per clip."""
    probe = make_probe(cat, rig.legs, stride=1)
    return [(room, clip, skin(cat, clip.motion, probe), probe) for room, clip in _all_clips(generated_clips, jump_clip)]


def test_clip_lengths_and_labels(generated_clips):
    for _, clip in generated_clips:
        m = clip.motion
        assert 6 * 30 <= m.num_frames <= 12 * 30  # 6 to 10 s, longer only to finish a jump
        assert set(m.labels) <= set(BEHAVIOURS)
        assert len(set(m.labels)) >= 2  # clips mix behaviours


def test_stance_paws_on_support_surface(skinned):
    worst = 0.0
    for room, clip, verts, probe in skinned:
        soles = sole_heights(verts, probe)
        k = clip.keys
        stance = k.contact & np.isfinite(k.support)[:, None]
        assert stance.any()
        err = np.abs(soles - k.support[:, None])[stance]
        worst = max(worst, err.max())
        # the support height is that of a real surface under the paw
        for leg in range(4):
            f = stance[:, leg]
            h = support_height(room, k.feet[f, leg][:, [0, 2]], below=k.support[f] + 0.001)
            assert np.abs(h - k.support[f]).max() < 1e-6
    assert worst <= 0.01, worst


def test_no_part_inside_furniture(skinned):
    for room, clip, verts, probe in skinned:
        depth = penetration_depth(verts, room.boxes())
        assert depth.max() <= 0.01, (depth.max(), int(depth.argmax()), clip.motion.labels[int(depth.argmax())])


@pytest.fixture(scope="module")
def jump_room_mesh(jump_clip, tmp_path_factory):
    """The jump clip's room as written to USD and read back: the geometry a user's renderer sees,
    not the generator's furniture records."""
    import trimesh

    from pets_usd.synth.rooms import write_scene
    from pets_usd.usd.scene import read_scene_geometry

    scene = read_scene_geometry(write_scene(jump_clip[0], tmp_path_factory.mktemp("jump") / "room.usda"))
    return trimesh.Trimesh(scene.points, scene.faces, process=False)


def _first_hit_below(mesh, xz: np.ndarray, y_from: np.ndarray) -> np.ndarray:
    """Height of the first surface straight below (x, y_from, z) [N], by casting rays on ``mesh``
    (-inf where there is none)."""
    origins = np.c_[xz[:, 0], y_from, xz[:, 1]]
    locations, ray, _ = mesh.ray.intersects_location(origins, np.tile([0.0, -1.0, 0.0], (len(xz), 1)),
                                                     multiple_hits=True)
    out = np.full(len(xz), -np.inf)
    for k in range(len(xz)):
        y = locations[ray == k, 1]
        y = y[y <= y_from[k] + 1e-9]
        if len(y):
            out[k] = y.max()
    return out


CONTACT_M = 0.01  # a paw within 1 cm of a surface stands on it (the corpus's stance bar)
CLEARANCE_M = 0.1  # nothing within 10 cm above a landed paw: it is on the top of what it landed on


def test_jumps_start_and_end_on_surfaces(jump_clip, skinned, jump_room_mesh):
    """Checked against the room as written to USD (ray casts), not the generator's support heights:
    each jump takes off and lands with all four paws on a surface they stand on top of, and its
    flight, the frames with no paw within 1 cm of the surface below it, is ballistic (g = 9.81):
    the root falls at g and keeps its horizontal speed."""
    room, clip = jump_clip
    verts, probe = skinned[-1][2], skinned[-1][3]
    labels = np.array(clip.motion.labels)
    jump = np.isin(labels, JUMP_BEHAVIOURS)
    starts = np.flatnonzero(jump & ~np.r_[False, jump[:-1]])
    ends = np.flatnonzero(jump & ~np.r_[jump[1:], False])
    assert len(starts) == 2 and {labels[starts[0]], labels[starts[1]]} == set(JUMP_BEHAVIOURS)
    soles = sole_heights(verts, probe)  # [T, 4], from the skinned mesh
    feet = clip.keys.feet[..., [0, 2]]  # [T, 4, 2] paw positions on the ground plane
    T = len(labels)
    below = _first_hit_below(jump_room_mesh, feet.reshape(-1, 2), soles.reshape(-1) + 0.005).reshape(T, 4)
    above = _first_hit_below(jump_room_mesh, feet.reshape(-1, 2), soles.reshape(-1) + CLEARANCE_M).reshape(T, 4)
    airborne = (soles - below > CONTACT_M).all(1)
    root = clip.motion.root_translation
    fps = clip.motion.fps
    heights = []
    for a, b in zip(starts, ends):
        for f in (a, b):  # take-off and landing: every paw on a surface, on top of it
            assert (np.abs(soles[f] - below[f]) <= CONTACT_M).all(), (f, soles[f], below[f])
            assert np.allclose(above[f], below[f]), (f, above[f], below[f])
        heights.append(soles[b].mean() - soles[a].mean())
        flight = np.flatnonzero(airborne[a:b + 1]) + a
        assert len(flight) >= 4 and np.all(np.diff(flight) == 1), flight  # one flight, at least 4 frames
        # inside the flight (each second difference over three airborne frames): free fall. Only
        # gravity acts, so the centre of mass falls at g at a constant horizontal speed; the root may
        # sit off it while the trunk turns, which adds omega^2 r: 0.1 m turning at 1 rad/s gives
        # 0.1 m/s^2, about 1 % of g, the allowance on every axis.
        acc = np.diff(root[flight], 2, axis=0) * fps**2
        assert np.abs(acc[:, 1] + G).max() <= 0.01 * G, acc[:, 1]
        assert np.abs(acc[:, [0, 2]]).max() <= 0.01 * G, acc[:, [0, 2]]
    assert heights[0] > 0.2 and heights[1] < -0.2  # up onto furniture, then down


@pytest.mark.xfail(strict=True, reason="synth defect: the unfiltered jump clip accelerates 4.6 m/s^2 on the ground "
                   "next to its jump (limit 4.0); see issue 18's circular-fixture fix")
def test_cat_like_speeds_and_accelerations(generated_clips, jump_clip):
    for _, clip in _all_clips(generated_clips, jump_clip):
        m = clip.motion
        p = m.root_translation
        v = np.diff(p, axis=0) * m.fps
        a = np.diff(p, 2, axis=0) * m.fps**2
        labels = np.array(m.labels)
        jump = np.isin(labels, JUMP_BEHAVIOURS)
        ground_v = ~(jump[1:] | jump[:-1])
        ground_a = ~(jump[2:] | jump[1:-1] | jump[:-2])
        hv = np.linalg.norm(v[:, [0, 2]], axis=-1)
        gallop_v = (labels[1:] == "gallop") | (labels[:-1] == "gallop")
        gallop_a = (labels[2:] == "gallop") | (labels[1:-1] == "gallop") | (labels[:-2] == "gallop")
        assert hv[ground_v & ~gallop_v].max() <= 2.0  # trot tops out below 2 m/s
        if gallop_v.any():  # PlannerConfig.gallop_speed tops out at 3 m/s (x sqrt(scale) <= 1.1 for 0.55 m cats)
            assert hv[gallop_v & ground_v].max() <= 3.0 * 1.11
        walk = (labels[1:] == "walk") & ground_v
        if walk.any():
            assert hv[walk].max() <= 1.0
        trot = (labels[1:] == "trot") & ground_v
        if trot.any():
            assert hv[trot].max() <= 2.0
        assert np.linalg.norm(a[ground_a & ~gallop_a][:, [0, 2]], axis=-1).max() <= 4.0
        if (ground_a & gallop_a).any():  # gallops speed up and corner at GAIT_ACCEL["gallop"] = 6 m/s^2
            assert np.linalg.norm(a[ground_a & gallop_a][:, [0, 2]], axis=-1).max() <= 6.0 * 1.1
        assert np.linalg.norm(a[ground_a], axis=-1).max() <= 1.5 * G
        if jump.any():
            assert np.linalg.norm(a[~ground_a], axis=-1).max() <= 12 * G  # push-off and landing


def test_same_seed_same_clip(cat, rig):
    from pets_usd.synth.clip import make_clip
    from pets_usd.synth.rooms import generate_room

    room = generate_room(np.random.default_rng(4))
    a = make_clip(room, cat, np.random.default_rng(7), rig=rig)
    b = make_clip(room, cat, np.random.default_rng(7), rig=rig)
    assert a.motion.labels == b.motion.labels
    assert np.array_equal(a.motion.root, b.motion.root) and np.array_equal(a.motion.so3, b.motion.so3)


@pytest.mark.parametrize("length", [0.2, 1.0, 3.0])
def test_a_walk_without_the_end_creep_sets_off_and_stops_at_constant_acceleration(cat, rig, length):
    """walk_path's corpus profile (``end_creep``) creeps the first and the last 0.1 m of every walk for
    over 2 s (a walk under 0.3 m never passes 0.02 m/s); without it the ramps v = sqrt(accel x s)
    cover 0.1 m in sqrt(2 x 0.1 / (accel / 2)) s, and the walk takes at most its length at speed plus
    the two ramps (v / (accel / 2) in all)."""
    from pets_usd.synth.behaviours import ClipBuilder
    from pets_usd.synth.furniture import Surface
    from pets_usd.synth.gait import WALK

    speed, accel, fps = 0.7, 2.0, 30.0
    floor = Surface("floor", 0.0, (-5, -5), (5, 5), "floor")

    def walked(end_creep):
        b = ClipBuilder(rig, np.random.default_rng(0), floor, np.zeros(2), 0.0, fps)
        b.walk_path(np.array([[0.0, 0.0], [0.0, length]]), WALK, speed, accel=accel, end_creep=end_creep)
        z = b.keys().xz[:, 1]
        first, last = np.argmax(z > 0.1 * min(1.0, length / 0.2)) / fps, (len(z) - 1 - np.argmax(z > length - 0.1)) / fps
        return z, first, last

    ramp = np.sqrt(2 * 0.1 / (0.5 * accel)) + 1 / fps
    z, first, last = walked(False)
    assert z[-1] == pytest.approx(length, abs=1e-6)
    assert first <= ramp and last <= ramp
    assert (len(z) - 1) / fps <= length / speed + speed / (0.5 * accel) + 1 / fps
    z, first, last = walked(True)
    assert first > 2.0 and last > 2.0  # the creep the shipped checkpoint's corpus has
