"""The clean-up's root heights (:func:`pets_usd.generate.contact.ground_root_heights`): no one-frame pops
when a paw passes under a low table top, and no drop faster than a fall where the surface ends."""

from __future__ import annotations

import numpy as np
import pytest

from pets_usd.core.kinematics.legs import leg_chains
from pets_usd.core.kinematics.skinning import joint_world_positions
from pets_usd.core.species.template import default_cat
from pets_usd.core.physics import GRAVITY
from pets_usd.generate.contact import POP_HEIGHT, ground_root_heights
from pets_usd.generate.sampling import standing_start
from pets_usd.generate.scene_query import SceneQuery
from pets_usd.usd.scene import SceneMesh
from tests.generate.test_contact_clear import box

FPS = 30.0


@pytest.fixture(scope="module")
def cat():
    return default_cat()


def _stand_glide_stand(cat, height: float, x0: float, speed: float, frames=(10, 12, 10)):
    """Standing at ``(x0, height)`` facing +x, gliding along +x at ``speed`` m/s, standing again: the
    paws are planted (slow) before and after and move during the glide, as in a stepping walk's swing."""
    start = np.eye(4)
    start[:3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]  # +z (forward) turned onto +x
    start[:3, 3] = [x0, height, 0.0]
    pose, a0 = standing_start(cat.skeleton, start)
    x = np.concatenate([np.zeros(frames[0]), np.arange(1, frames[1] + 1) * speed / FPS])
    x = np.concatenate([x, np.full(frames[2], x[-1])])
    root = np.repeat(pose[None], len(x), 0)
    root[:, 0, 3] += x
    return root, np.repeat(a0[None], len(x), 0)


def test_a_paw_passing_under_a_low_table_top_does_not_lift_the_body(cat):
    """A slab below the shoulders and 3 cm deep in x, which the fore paws pass under during a 0.6 m/s
    glide: that paw's support jumps to the slab for about two frames. Before the pop filter the root
    went up to the slab's height for those frames (what room 27 showed: 0.2 m up and down in a frame)."""
    root, so3 = _stand_glide_stand(cat, 0.0, 0.0, 0.6)
    joints = joint_world_positions(cat.skeleton, so3, root)
    legs = leg_chains(cat.skeleton)
    fore_paw_x = joints[0, legs[0].paw, 0]
    shoulder = joints[0, legs[0].upper, 1]
    top = shoulder - 0.03
    x = fore_paw_x + 0.6 * 6 / FPS  # the fore paws are under it 6 frames into the glide
    scene = SceneMesh.concat([box((-3, -0.1, -3), (3, 0, 3)), box((x, top - 0.01, -1), (x + 0.03, top, 1))])
    query = SceneQuery(scene, cat.skeleton.body_length)
    out = ground_root_heights(root, so3, FPS, cat.skeleton, query)
    lift = out[:, 1, 3] - root[:, 1, 3]
    # the standing cat's soles already rest on the floor: its correction is small and steady
    assert np.abs(lift).max() < POP_HEIGHT * cat.skeleton.body_scale, np.round(lift, 3).tolist()


def test_walking_off_a_ledge_falls_no_faster_than_gravity(cat):
    """Standing on a 0.3 m box, gliding off its edge: the root comes down to the floor, but its
    downward speed grows by no more than g per second (before: the whole 0.3 m in one frame)."""
    ledge = 0.3
    root, so3 = _stand_glide_stand(cat, ledge, -0.4, 0.6, frames=(10, 40, 20))
    scene = SceneMesh.concat([box((-3, -0.1, -3), (3, 0, 3)), box((-1.0, 0.0, -1), (0.0, ledge, 1))])
    query = SceneQuery(scene, cat.skeleton.body_length)
    y = ground_root_heights(root, so3, FPS, cat.skeleton, query)[:, 1, 3]
    standing = root[0, 1, 3] - ledge  # the standing root height above its surface
    assert abs(y[0] - root[0, 1, 3]) < 0.01 and abs(y[-1] - standing) < 0.01  # on the box, then on the floor
    speed_gain = -np.diff(np.diff(y)) * FPS * FPS  # downward acceleration per frame, m/s^2
    assert speed_gain.max() <= GRAVITY + 1e-6, speed_gain.max()


def test_a_chained_clip_keeps_its_seam_frame_and_falls_from_it(cat):
    """A clip whose frame 0 is the kept frame before it, 0.2 m above the floor (a clip before it that
    ended mid-fall): with ``keep_first`` frame 0 stays and the body falls from there; without it, frame 0
    and frame 1 snap to the floor (the seam jumped 0.38 m at a seat's edge, room 3)."""
    root, so3 = _stand_glide_stand(cat, 0.2, 0.0, 0.0, frames=(20, 0, 0))
    query = SceneQuery(box((-3, -0.1, -3), (3, 0, 3)), cat.skeleton.body_length)
    y = ground_root_heights(root, so3, FPS, cat.skeleton, query, keep_first=True)[:, 1, 3]
    assert y[0] == root[0, 1, 3]
    assert abs(y[-1] - (root[0, 1, 3] - 0.2)) < 0.01  # on the floor at the end
    assert (-np.diff(np.diff(y)) * FPS * FPS).max() <= GRAVITY + 1e-6 and y[0] - y[1] <= GRAVITY / FPS**2 + 1e-9


def test_a_paw_hanging_over_an_edge_does_not_pull_the_body_off_its_seat(cat):
    """Standing on a 0.45 m seat with one hind paw just past its corner (where a jump onto it can land):
    the leg of that paw cannot reach the floor below it, which before capped the body's height by its
    reach and sank the cat through the seat to the floor (room 4, goal seed 1). The body stays on the seat."""
    seat = 0.45
    root, so3 = _stand_glide_stand(cat, seat, 0.0, 0.0, frames=(20, 0, 0))
    joints = joint_world_positions(cat.skeleton, so3, root)[0]
    paws = joints[[leg.paw for leg in leg_chains(cat.skeleton)]]
    hind = paws[np.argmin(paws[:, 0])]  # the rearmost paw (the cat faces +x)
    edge_x, edge_z = hind[0] + 0.01, hind[2] - np.sign(hind[2]) * 0.01
    side = (edge_z, 1.0) if hind[2] < 0 else (-1.0, edge_z)  # the half of z without that paw
    scene = SceneMesh.concat([box((-3, -0.1, -3), (3, 0, 3)), box((edge_x, 0.0, -1), (1.0, seat, 1)),
                              box((-1.0, 0.0, side[0]), (edge_x, seat, side[1]))])
    query = SceneQuery(scene, cat.skeleton.body_length)
    y = ground_root_heights(root, so3, FPS, cat.skeleton, query, keep_first=True)[:, 1, 3]
    assert np.abs(y - root[:, 1, 3]).max() < 0.01, np.round(y - root[:, 1, 3], 3).tolist()
