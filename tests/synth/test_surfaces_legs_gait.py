"""Support-surface queries, two-bone leg IK and gait cycles."""

from __future__ import annotations

import numpy as np
import pytest

from pets_usd.synth.gait import TROT, WALK, step_feet
from pets_usd.core.kinematics.legs import leg_chains, rest_ground_points, solve_legs
from pets_usd.synth.furniture import rotate_xz
from pets_usd.synth.rooms import generate_room
from pets_usd.synth.surfaces import STAND_PAW_RECT, support_height, surface_map


def test_pose_ok_on_floor_and_against_obstacles():
    room = next(r for r in (generate_room(np.random.default_rng(s)) for s in range(50))
                if any(f.kind in ("box", "sofa", "bed") for f in r.furniture))
    m = surface_map(room, room.floor)
    f = next(f for f in room.furniture if f.kind in ("box", "sofa", "bed"))  # solid down to the floor
    c = np.array([(f.footprint.lo[0] + f.footprint.hi[0]) / 2, (f.footprint.lo[2] + f.footprint.hi[2]) / 2])
    outside = np.array([room.size[0], 0.0])
    ok = m.pose_ok(np.stack([c, outside]), np.zeros(2), paw_rect=STAND_PAW_RECT)
    assert not ok.any()
    free = m.grid()[0]
    assert free.any() and not free.all()
    # a cat can walk under a table (its top is above the cat's height band), not through a leg
    for r in (generate_room(np.random.default_rng(s)) for s in range(30)):
        tables = [f for f in r.furniture if f.kind == "table"]
        if tables:
            t = tables[0]
            mid = np.array([(t.footprint.lo[0] + t.footprint.hi[0]) / 2, (t.footprint.lo[2] + t.footprint.hi[2]) / 2])
            under = surface_map(r, r.floor)
            assert not any(x0 < q[0] < x1 and z0 < q[1] < z1 for x0, z0, x1, z1, yaw, px, pz in under.obstacles
                           for q in [rotate_xz(mid - np.array([px, pz]), -yaw)])
            break


def test_support_height_picks_highest_surface_below():
    room = generate_room(np.random.default_rng(0))
    s = room.furniture[0].surfaces[0]
    xz = s.centre[None]
    assert support_height(room, xz)[0] == pytest.approx(s.height)
    assert support_height(room, xz, below=s.height - 0.1)[0] == pytest.approx(0.0)


def test_ik_bends_elbows_back_and_knees_forward(cat):
    from pets_usd.core.kinematics.skinning import joint_world_positions

    sk = cat.skeleton
    legs = leg_chains(sk)
    root = np.eye(4)[None].copy()
    root[0, 1, 3] = -0.06  # crouch: the legs must fold
    so3 = solve_legs(sk, legs, root, np.zeros((1, 25, 3)), rest_ground_points(sk, legs)[None],
                     np.repeat(np.eye(3)[None, None], 4, 1))
    j = joint_world_positions(sk, so3, root)[0]
    for leg in legs:
        mid_z = 0.5 * (j[leg.upper, 2] + j[leg.end, 2])
        assert np.sign(j[leg.middle, 2] - mid_z) == leg.bend, leg.name
    # only leg joints move
    others = [i for i in range(25) if i not in {x for l in legs for x in (l.upper, l.middle, l.end, l.paw)}]
    assert np.abs(so3[0, others]).max() == 0


def test_ik_reaches_targets_and_soles_sit_on_the_surface(cat):
    from pets_usd.synth.checks import make_probe, skin, sole_heights
    from pets_usd.core.motion import Motion
    from pets_usd.core.kinematics.skinning import joint_world_positions

    sk = cat.skeleton
    legs = leg_chains(sk)
    rng = np.random.default_rng(0)
    n = 20
    root = np.repeat(np.eye(4)[None], n, 0)
    root[:, 1, 3] = 0.3 - rng.uniform(0.02, 0.06, n)  # standing on a surface at 0.3 m, crouched
    root[:, 0, 3] = rng.uniform(-1, 1, n)
    feet = rest_ground_points(sk, legs)[None].repeat(n, 0) + np.array([0, 0.3, 0])
    feet[:, :, [0, 2]] += root[:, None, [0, 2], 3] + rng.uniform(-0.06, 0.06, (n, 4, 2))
    rot = np.repeat(np.eye(3)[None, None], 4, 1).repeat(n, 0)
    so3 = solve_legs(sk, legs, root, np.zeros((n, 25, 3)), feet, rot)
    joints = joint_world_positions(sk, so3, root)
    reached = 0
    for k, leg in enumerate(legs):
        expected = feet[:, k] + np.array([0, sk.rest_positions[leg.end, 1], 0])
        rest = sk.rest_positions
        length = np.linalg.norm(rest[leg.middle] - rest[leg.upper]) + np.linalg.norm(rest[leg.end] - rest[leg.middle])
        shoulder = rest[leg.upper] + root[:, :3, 3]
        ok = np.linalg.norm(expected - shoulder, axis=-1) < 0.999 * length  # within reach
        assert np.abs(joints[ok, leg.end] - expected[ok]).max() < 1e-6
        reached += ok.sum()
    assert reached > 40
    probe = make_probe(cat, legs)
    soles = sole_heights(skin(cat, Motion(30, root, so3), probe), probe)
    assert np.abs(soles - 0.3).max() < 0.005


def _steps(contact):
    return (np.diff(contact.astype(int), axis=0) == -1).sum(0)  # lift-offs per leg


@pytest.mark.parametrize("gait", [WALK, TROT])
def test_gait_cycle(gait, rig):
    n = 90
    xz = np.stack([np.zeros(n), np.linspace(0, 1.2, n) ** 1], -1)
    s = np.linspace(0, 1, n)
    xz[:, 1] = 1.2 * (3 * s**2 - 2 * s**3)
    yaw = np.zeros(n)
    start = np.c_[rig.home[:, 0], np.zeros(4), rig.home[:, 1]]
    feet, contact, phase = step_feet(xz, yaw, 0.0, rig.home, start, gait)
    steps = _steps(contact)
    assert (steps == steps[0]).all() and steps[0] >= 2
    assert contact[0].all() and contact[-1].all()
    # paws do not slide while planted, and are on the surface
    planted = contact[1:] & contact[:-1]
    slide = np.linalg.norm(feet[1:] - feet[:-1], axis=-1)[planted]
    assert slide.max() < 1e-9
    assert np.abs(feet[..., 1][contact]).max() < 1e-12
    # they end near home under the body (within the gait's stance excursion)
    home_end = np.c_[rig.home[:, 0] + xz[-1, 0], np.zeros(4), rig.home[:, 1] + xz[-1, 1]]
    assert np.abs(feet[-1] - home_end).max() < gait.excursion
    # phase offsets: legs lift off in the gait's order
    first_lift = [int(np.argmax(~contact[:, k])) for k in range(4)]
    order = np.argsort(gait.offsets, kind="stable")
    assert [first_lift[i] for i in order] == sorted(first_lift[i] for i in order)
    # duty factor: fraction of frames in stance is about the gait's (mid-segment)
    mid = slice(n // 4, 3 * n // 4)
    assert abs(contact[mid].mean() - gait.duty) < 0.2
