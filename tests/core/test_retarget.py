"""Leg retargeting (core.kinematics.retarget): the template's paw motion on a pet's own legs.

A walk is solved on the template (paws planted on y = 0, then swung forward), its joint angles
retargeted onto pets with unequal legs; their paws must land where the template's do, and the
angles copied as they are must not (the issue-19 "legs +-25 % per leg" cat: short legs hanging)."""

from __future__ import annotations

import numpy as np
import pytest

from pets_usd.core.kinematics.legs import leg_chains, paw_sole_heights, solve_legs, standing_pose
from pets_usd.core.kinematics.retarget import legs_scaled, needs_retarget, retarget_legs, source_skeleton, stand_height_offset
from pets_usd.core.kinematics.skinning import joint_world_positions
from pets_usd.core.species.quad import quad_from_rest, quad_skeleton

SKEL = quad_skeleton()
LEGS = leg_chains(SKEL)
FPS, SPEED, STEP = 30.0, 0.3, 0.06  # m/s forward; metres each paw steps per cycle (a short walk)


def _legs_scaled(factors, base=SKEL):
    return quad_from_rest(legs_scaled(base, factors).rest_positions)


def _template_walk(source, frames: int = 90):
    """A walk on ``source``: root [T, 4, 4], so3 [T, J, 3], ground points [T, 4, 3], planted [T, 4].

    The body moves forward at SPEED at its standing height; each paw is planted on y = 0 for 3/4 of
    a cycle and swings STEP forward (lifted 2 cm) in the rest, the diagonal pairs half a cycle apart
    (lengths scaled by the body).
    """
    s = source.body_scale
    root0, ground0 = standing_pose(source, np.eye(4))
    t = np.arange(frames) / FPS
    root = np.repeat(root0[None], frames, 0)
    root[:, 2, 3] += SPEED * s * t
    step = STEP * s
    period = STEP / SPEED
    ground = np.repeat(ground0[None], frames, 0)
    planted = np.zeros((frames, 4), bool)
    for k, phase in enumerate((0.0, 0.5, 0.5, 0.0)):  # LF with RH, RF with LH
        u = (t / period + phase) % 1.0  # 0..0.75 stance, 0.75..1 swing
        cycle = np.floor(t / period + phase)
        swing = np.clip((u - 0.75) / 0.25, 0.0, 1.0)
        ground[:, k, 2] += step * (cycle + swing - phase)
        ground[:, k, 1] = 0.02 * s * np.sin(np.pi * swing)
        planted[:, k] = u < 0.75
    so3 = solve_legs(source, leg_chains(source), root, np.zeros((frames, 25, 3)), ground,
                     np.repeat(np.eye(3)[None, None], frames, 0).repeat(4, 1))
    return root, so3, ground, planted


def _soles(sk, root, so3):
    """Each paw's ground point [T, 4, 3]: under the wrist or ankle, at the height of the paw's sole."""
    joints = joint_world_positions(sk, so3, root)
    out = joints[:, [leg.end for leg in leg_chains(sk)]]
    out[..., 1] = joints[:, [leg.paw for leg in leg_chains(sk)], 1] - paw_sole_heights(sk)
    return out


def test_the_template_scaled_or_with_all_legs_scaled_alike_keeps_the_generated_angles():
    """The source is the template at the pet's body scale, its legs scaled by the pet's mean leg scale."""
    for f in (0.3 / 0.45, 1.0, 0.8 / 0.45):
        for legs in (0.75, 1.0, 1.25):
            pet = _legs_scaled([legs] * 4, SKEL.scaled(f))
            assert not needs_retarget(pet)
            assert np.allclose(source_skeleton(pet).rest_positions, pet.rest_positions, rtol=0, atol=1e-12)
    assert stand_height_offset(SKEL, SKEL) == 0.0
    for factors in ([1.25, 0.75, 0.75, 1.25], [1.0, 1.0, 1.0, 0.9], [0.75, 0.75, 0.8, 0.75]):
        assert needs_retarget(_legs_scaled(factors))
    mixed = source_skeleton(_legs_scaled([1.25, 0.75, 0.75, 1.25]))  # mean leg scale 1: the template
    assert np.allclose(mixed.rest_positions, SKEL.rest_positions, rtol=0, atol=1e-12)


@pytest.mark.parametrize("factors", [[1.25, 0.75, 0.75, 1.25], [0.75, 1.25, 1.0, 1.1], [0.8, 0.8, 1.0, 1.0]])
@pytest.mark.parametrize("body", [1.0, 0.8 / 0.45])
def test_retargeted_paws_land_where_the_template_paws_do(factors, body):
    """Every paw of the pet follows the template's (moved by where the pet stands it), planted paws stay
    put on the surface; the template's angles copied onto the pet leave short legs' paws in the air."""
    pet = _legs_scaled(factors, SKEL.scaled(body))
    source = source_skeleton(pet)
    src_root, src_so3, ground, planted = _template_walk(source)
    root = src_root.copy()
    root[:, 1, 3] += stand_height_offset(pet, source)
    so3 = retarget_legs(pet, root, src_so3)
    assert np.isfinite(so3).all()
    soles = _soles(pet, root, so3)
    shift = standing_pose(pet, np.eye(4))[1] - standing_pose(source, np.eye(4))[1]
    want = ground + shift * [1.0, 0.0, 1.0]
    assert np.abs(soles - want).max() < 1e-6 * body, np.abs(soles - want).max()
    assert np.abs(soles[..., 1][planted]).max() < 1e-6 * body  # on the surface
    # a planted paw does not slide
    still = planted[1:] & planted[:-1]
    assert np.linalg.norm(np.diff(soles, axis=0), axis=-1)[still].max() < 1e-6 * body
    # the spine, head and tail keep the generated angles
    leg_joints = [j for leg in leg_chains(pet) for j in (leg.upper, leg.middle, leg.end, leg.paw)]
    others = [j for j in range(25) if j not in leg_joints]
    assert np.array_equal(so3[:, others], src_so3[:, others])
    # the old way, the template's angles on the pet's legs: planted paws off the template's and, on
    # unequal legs, not level (once the body is lifted out of the floor, the short legs' paws hang)
    copied = _soles(pet, root, src_so3)
    assert np.linalg.norm(copied - want, axis=-1)[planted].max() > 0.005 * body
    f = np.asarray(factors)
    both = planted[:, f < 0.9].any(1) & planted[:, f > 1.1].any(1)
    if both.any():
        level = np.where(planted, copied[..., 1], np.nan)[both]
        assert (np.nanmax(level, 1) - np.nanmin(level, 1) > 0.03 * body).all()


def test_a_standing_template_is_the_pet_standing():
    """The model's first frame (the template's stance) retargets onto the pet's own standing start."""
    from pets_usd.generate.sampling import standing_start

    pet = _legs_scaled([1.25, 0.75, 0.75, 1.25])
    start = np.eye(4)
    start[:3, :3] = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # facing +x
    start[:3, 3] = [0.4, 0.3, -0.2]
    root, want = standing_start(pet, start)
    _, src = standing_start(source_skeleton(pet), start)
    got = retarget_legs(pet, root[None], src[None])[0]
    j_got = joint_world_positions(pet, got[None], root[None])[0]
    j_want = joint_world_positions(pet, want[None], root[None])[0]
    assert np.abs(j_got - j_want).max() < 1e-9
    assert np.abs(_soles(pet, root[None], got[None])[0, :, 1] - 0.3).max() < 1e-9
