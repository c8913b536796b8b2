"""The clean-up's horizontal step (paws out of furniture sides), the latent draw chosen on what is kept,
and the automatic start on the widest walkable ground (issue 19's bedroom cells)."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from pets_usd.core.geometry.rotations import yaw_matrix
from pets_usd.core.kinematics.legs import leg_chains
from pets_usd.core.kinematics.skinning import forward_kinematics, joint_world_positions
from pets_usd.core.species.template import default_cat
from pets_usd.generate.contact import CLEAR_RINGS, clear_paws
from pets_usd.generate.evaluate_scene import paws_inside
from pets_usd.generate.sampling import _fewest_paws_inside, _kept_clip, _widest_start, standing_start
from pets_usd.generate.scene_query import SceneQuery
from pets_usd.usd.scene import SceneMesh

FPS = 30.0


def box(lo, hi) -> SceneMesh:
    """A closed axis-aligned box, outward normals."""
    v = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], float)
    quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    return SceneMesh(v, np.array([t for q in quads for t in ([q[0], q[1], q[2]], [q[0], q[2], q[3]])]))


FLOOR = box((-3, -0.1, -3), (3, 0, 3))


@pytest.fixture(scope="module")
def cat():
    return default_cat()


def _standing(cat, frames: int, yaw: float = 0.0):
    start = np.eye(4)
    start[:3, :3] = yaw_matrix(np.asarray(yaw))
    pose, a0 = standing_start(cat.skeleton, start)
    return np.repeat(pose[None], frames, 0), np.repeat(a0[None], frames, 0)


def _paws(cat, root, so3):
    return joint_world_positions(cat.skeleton, so3, root)[:, list(cat.skeleton.paw_joints)]


def _reach(cat) -> np.ndarray:
    rest = cat.skeleton.rest_positions
    return np.array([np.linalg.norm(rest[leg.paw] - rest[leg.end]) for leg in leg_chains(cat.skeleton)])


def _side_box(cat, depth: float, z=(-1.0, 1.0), yaw: float = 0.0) -> tuple[SceneQuery, float]:
    """The floor and a box taller than the cat whose -x side is ``depth`` inside the standing left fore paw."""
    root, so3 = _standing(cat, 1, yaw)
    x = _paws(cat, root, so3)[0, 0, 0]  # LF paw, +x side of the body
    scene = SceneMesh.concat([FLOOR, box((x - depth, 0.0, z[0]), (x + 1.0, 0.6, z[1]))])
    return SceneQuery(scene, cat.skeleton.body_length), x


def test_a_paw_in_the_side_of_furniture_is_moved_out_by_less_than_its_own_length(cat):
    """A standing paw 1.5 cm into a box side (what the bedroom's chair legs did, 0.5-2.5 cm): moved out
    horizontally, its height and orientation kept, no farther than the paw's length (its search radius)
    plus one ring, the other legs untouched."""
    query, _ = _side_box(cat, 0.015, yaw=0.5)  # turned: the paws' orientation is not the identity
    root, so3 = _standing(cat, 10, yaw=0.5)
    before = _paws(cat, root, so3)
    assert paws_inside(query, before[:, 0]).all() and not paws_inside(query, before[:, 1:].reshape(-1, 3)).any()
    out, inside = clear_paws(root, so3, FPS, cat.skeleton, query)
    after = _paws(cat, root, out)
    assert not inside.any()
    assert not paws_inside(query, after.reshape(-1, 3)).any()  # the mask it returns is the measure's
    move = after[:, 0] - before[:, 0]
    assert np.abs(move[:, 1]).max() < 1e-6  # horizontal only
    reach = _reach(cat)[0]
    assert 0.015 <= np.linalg.norm(move[:, [0, 2]], axis=1).min() and np.linalg.norm(move, axis=1).max() <= reach * (1 + 1 / CLEAR_RINGS) + 1e-9
    legs = leg_chains(cat.skeleton)
    others = [j for leg in legs[1:] for j in (leg.upper, leg.middle, leg.end, leg.paw)]
    np.testing.assert_array_equal(out[:, others], so3[:, others])
    end = legs[0].end
    g0 = root[:, None] @ forward_kinematics(cat.skeleton.rest_positions, cat.skeleton.parents, so3)
    g1 = root[:, None] @ forward_kinematics(cat.skeleton.rest_positions, cat.skeleton.parents, out)
    np.testing.assert_allclose(g1[:, end, :3, :3], g0[:, end, :3, :3], atol=1e-9)  # the paw keeps its orientation


def test_a_paw_deep_in_furniture_or_clear_of_it_is_left_as_it_is(cat):
    """A paw deeper than its own length (the model walked it through the box: the draw, not the clean-up,
    has to avoid that) keeps its pose and is reported inside; a scene with the paws clear returns the input."""
    query, _ = _side_box(cat, 2.0 * _reach(cat)[0], z=(0.0, 1.0))  # the fore paws' half: the hind paws clear
    root, so3 = _standing(cat, 5)
    out, inside = clear_paws(root, so3, FPS, cat.skeleton, query)
    np.testing.assert_array_equal(out, so3)
    assert inside[:, 0].all() and not inside[:, 1:].any()
    out, inside = clear_paws(root, so3, FPS, cat.skeleton, SceneQuery(FLOOR, cat.skeleton.body_length))
    assert out is so3 and not inside.any()


def test_a_swing_through_a_box_side_ramps_in_and_out(cat):
    """A walk whose left fore paw grazes a box side for a stretch of frames: clear of it after; frames more
    than blend_frames away from the grazing ones untouched, the shift ramping in and out in between."""
    frames, blend = 40, 3
    root, so3 = _standing(cat, frames)
    root[:, 2, 3] = np.linspace(-0.6, 0.6, frames)
    x = _paws(cat, root[:1], so3[:1])[0, 0, 0]
    scene = SceneMesh.concat([FLOOR, box((x - 0.01, 0.0, 0.0), (x + 1.0, 0.6, 0.4))])
    query = SceneQuery(scene, cat.skeleton.body_length)
    before = _paws(cat, root, so3)
    hit = np.flatnonzero(paws_inside(query, before[:, 0]))
    assert 3 <= len(hit) < frames - 2 * blend - 2
    out, inside = clear_paws(root, so3, FPS, cat.skeleton, query, blend_frames=blend)
    assert not inside.any() and not paws_inside(query, _paws(cat, root, out).reshape(-1, 3)).any()
    far = np.ones(frames, bool)
    far[max(hit.min() - blend, 0):hit.max() + blend + 1] = False
    np.testing.assert_array_equal(out[far], so3[far])
    shift = np.linalg.norm((_paws(cat, root, out) - before)[:, 0], axis=1)
    full = shift[hit.min()]
    ramp = shift[hit.min() - blend:hit.min() + 1]  # rises to the first grazing frame's shift in blend + 1 steps
    assert np.all(np.diff(ramp) > 0) and np.diff(ramp).max() <= full / (blend + 1) + 1e-6


def test_the_draw_kept_is_the_one_whose_cleaned_paws_are_clear(cat):
    """Of two draws, one with a paw 1.5 cm into a box side all along (the clean-up moves it out) and one
    with a paw deep in the box for a few frames (nothing moves that out), the first is chained: the draws
    are scored on the motion that is kept, not on the raw paws (which rank the second first)."""
    query, x = _side_box(cat, 0.015)
    frames = 12
    grazing, so3 = _standing(cat, frames)
    through = grazing.copy()
    through[:, 0, 3] -= 0.3  # 0.3 m to -x: all four paws clear of the box ...
    through[4:7, 0, 3] += 0.3 + 0.1  # ... but for 3 frames 11.5 cm into it
    arts = np.stack([so3, so3])
    raw = [int(paws_inside(query, _paws(cat, w, so3).reshape(-1, 3)).reshape(frames, 4).any(1).sum()) for w in (grazing, through)]
    assert raw[0] > raw[1] > 0  # ranked on the raw paws, the second would win
    kept = functools.partial(_kept_clip, cat.skeleton, None, query, FPS)
    for order in ((grazing, through), (through, grazing)):
        pick, (world, art) = _fewest_paws_inside(list(order), arts, cat.skeleton, cat.skeleton, query, kept)
        assert order[pick] is grazing
        assert not paws_inside(query, _paws(cat, world, art).reshape(-1, 3)).any()


def test_an_automatic_start_is_on_the_widest_walkable_ground():
    """A floor cut by a wall into a 3 m room and a 0.4 m strip behind it (a scanned floor running on past
    its wall): of start spots in both, the one in the room, whichever is drawn first."""
    wall = box((0.0, 0.0, -1.5), (0.1, 1.0, 1.5))
    room = box((0.1, -0.1, -1.5), (3.1, 0.0, 1.5))
    strip = box((-0.4, -0.1, -1.5), (0.0, 0.0, 1.5))
    query = SceneQuery(SceneMesh.concat([room, strip, wall]), 0.3)
    behind, inside = [-0.2, 0.0, 0.0, 0.0], [1.6, 0.0, 0.0, 0.0]
    assert query.check_start(np.array(behind[:3]), 0.0).ok  # a 0.3 m cat fits behind the wall
    assert _widest_start(np.array([behind, inside]), query, 0.3 / 0.45, None) == 1
    assert _widest_start(np.array([inside, behind]), query, 0.3 / 0.45, None) == 0
    assert _widest_start(np.array([behind]), query, 0.3 / 0.45, None) == 0


def test_a_body_that_drifts_into_a_wall_block_is_moved_out_of_it_smoothly(cat):
    """Walking along +z past a tall block whose side is at x = 0.3, drifting 0.15 m into it and out again
    (what the walker did at room 27's notch): the clean-up moves the body out, so no shoulder, hip or
    paw is inside in any frame, by no more than BODY_CLEAR_REACH, without a step larger than a linear
    ramp over BODY_CLEAR_FRAMES gives; frames far from the block and the seam frame stay as they were."""
    from pets_usd.generate.contact import BODY_CLEAR_FRAMES, BODY_CLEAR_REACH, clear_body

    frames = 90
    root, so3 = _standing(cat, frames)
    root[:, 2, 3] = np.linspace(0.0, 1.8, frames)
    drift = 0.15 * np.sin(np.linspace(0.0, np.pi, frames)) ** 2  # 0 at both ends, 0.15 m at the middle
    wall_x = 0.3
    root[:, 0, 3] = wall_x - 0.12 + drift  # the hips and shoulders (5-6 cm aside) start 6 cm clear
    query = SceneQuery(SceneMesh.concat([FLOOR, box((wall_x, 0.0, -1.0), (2.0, 2.5, 3.0))]), cat.skeleton.body_length)
    legs = leg_chains(cat.skeleton)
    body = [leg.upper for leg in legs] + [leg.paw for leg in legs]

    def inside(r):
        return query.enclosed(joint_world_positions(cat.skeleton, so3, r)[:, body].reshape(-1, 3))[0].reshape(frames, -1)

    assert inside(root).any(1).sum() > frames // 3  # the set-up: a long stretch inside
    out = clear_body(root, so3, cat.skeleton, query, keep_first=True)
    assert not inside(out).any()
    move = out[:, :3, 3] - root[:, :3, 3]
    assert np.abs(move[:, 1]).max() == 0.0 and np.linalg.norm(move, axis=1).max() <= BODY_CLEAR_REACH + 1e-9
    assert np.array_equal(out[0], root[0]) and np.array_equal(out[:, :3, :3], root[:, :3, :3])
    # a move averaged over 2k + 1 frames changes per frame by at most the gap between two moves of the
    # reach, over 2k + 1; ramping in from the seam by at most the reach over k
    k = BODY_CLEAR_FRAMES
    step = max(2 * BODY_CLEAR_REACH / (2 * k + 1), BODY_CLEAR_REACH / k)
    assert np.linalg.norm(np.diff(move, axis=0), axis=1).max() <= step + 1e-9
    clear = ~inside(root).any(1)
    far = np.flatnonzero(clear)[[0, -1]]  # the first and last frames, well before and after the block
    np.testing.assert_array_equal(out[far], root[far])
