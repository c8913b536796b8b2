"""The one leg IK (core.kinematics.legs) on any quad skeleton: total, exact where reachable,
clamped where not, no half-turn twists; the standing pose on the pet's own legs; pet checks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pets_usd.core.errors import InputError
from pets_usd.core.geometry.rotations import axis_angle_to_matrix
from pets_usd.core.kinematics.legs import (
    MAX_EXTENSION,
    MIN_EXTENSION,
    STAND_CROUCH,
    chain_lengths,
    end_sole_offsets,
    leg_chains,
    paw_sole_heights,
    rest_ground_points,
    solve_legs,
    standing_pose,
)
from pets_usd.core.kinematics.skinning import forward_kinematics, joint_world_positions
from pets_usd.core.species.quad import quad_from_rest, quad_skeleton

SKEL = quad_skeleton()
LEGS = leg_chains(SKEL)
EPS = np.finfo(np.float64).eps
# A solved end joint goes through a few dozen float64 operations (law of cosines, two bone
# frames, axis-angle and back, FK down four joints), each exact to a few ulps of the
# coordinates involved: 1000 ulps of the largest length in play bounds the error.
ULPS = 1000
PROPS = settings(derandomize=True, max_examples=60, deadline=None)


def _skeleton(seed: int, degenerate: bool = False):
    """A quad skeleton with random leg bone lengths (0.5-1.5x) and rest directions (any, crossed,
    along the body axis); ``degenerate`` also zeroes some bones."""
    rng = np.random.default_rng(seed)
    rest = SKEL.rest_positions.copy()
    for leg in LEGS:
        for j in (leg.middle, leg.end, leg.paw):
            p = SKEL.parents[j]
            link = SKEL.rest_positions[j] - SKEL.rest_positions[p]
            length = np.linalg.norm(link) * rng.uniform(0.5, 1.5)
            if degenerate and rng.random() < 0.3:
                length = 0.0
            d = rng.normal(size=3)
            choice = rng.random()
            if choice < 0.2:
                d = np.array([0.0, 0.0, rng.choice([-1.0, 1.0])])  # along the body (the pole)
            elif choice < 0.6:
                d = link / np.linalg.norm(link) + 0.3 * d
            rest[j] = rest[p] + length * d / np.linalg.norm(d)
    return quad_from_rest(rest)


def _roots(rng, n):
    root = np.repeat(np.eye(4)[None], n, 0)
    root[:, :3, :3] = axis_angle_to_matrix(rng.normal(0, 0.6, (n, 3)))
    root[:, :3, 3] = rng.uniform(-3, 3, (n, 3))
    return root


def _shoulders(sk, root, so3):
    zeroed = np.array(so3)
    for leg in leg_chains(sk):
        zeroed[:, [leg.upper, leg.middle, leg.end, leg.paw]] = 0
    return joint_world_positions(sk, zeroed, root)[:, [leg.upper for leg in leg_chains(sk)]]


def _targets_for_ends(sk, ends, paw_rot):
    """Ground points whose end-joint targets are ``ends`` [T, 4, 3]."""
    return ends - np.einsum("tkij,kj->tki", paw_rot, end_sole_offsets(sk, leg_chains(sk)))


@PROPS
@given(st.integers(0, 2**31 - 1), st.booleans())
def test_solve_legs_never_returns_nan(seed, degenerate):
    """Any quad skeleton (zero-length bones included), any root, any target: finite rotations."""
    sk = _skeleton(seed, degenerate)
    legs = leg_chains(sk)
    rng = np.random.default_rng([seed, 1])
    n = 12
    root = _roots(rng, n)
    so3 = rng.normal(0, 0.3, (n, 25, 3))
    shoulders = _shoulders(sk, root, so3)
    ends = shoulders + rng.normal(0, 0.3, (n, 4, 3)) * rng.choice([0.0, 0.01, 1.0, 10.0], (n, 4, 1))
    ends[0] = shoulders[0]  # exactly at the shoulder or hip
    ends[1] = shoulders[1] + 0.1 * root[1, :3, 2]  # straight ahead: the pole is parallel to the leg
    ends[2] = shoulders[2] - 0.1 * root[2, :3, 2]
    paw_rot = axis_angle_to_matrix(rng.normal(0, 1.0, (n, 4, 3)))
    out = solve_legs(sk, legs, root, so3, _targets_for_ends(sk, ends, paw_rot), paw_rot)
    assert np.isfinite(out).all()
    assert np.isfinite(joint_world_positions(sk, out, root)).all()


@PROPS
@given(st.integers(0, 2**31 - 1))
def test_reachable_targets_are_reached_with_the_paw_turned_as_asked(seed):
    sk = _skeleton(seed)
    legs = leg_chains(sk)
    rng = np.random.default_rng([seed, 2])
    n = 16
    root = _roots(rng, n)
    so3 = rng.normal(0, 0.3, (n, 25, 3))
    shoulders = _shoulders(sk, root, so3)
    lengths = chain_lengths(sk, legs)
    total = lengths.sum(1)
    lo = np.maximum(np.abs(lengths[:, 0] - lengths[:, 1]) + 1e-3 * total, MIN_EXTENSION * total)
    reach = lo + rng.uniform(0, 1, (n, 4)) * (MAX_EXTENSION * total - lo)
    d = rng.normal(size=(n, 4, 3))
    ends = shoulders + reach[..., None] * d / np.linalg.norm(d, axis=-1, keepdims=True)
    paw_rot = axis_angle_to_matrix(rng.normal(0, 1.0, (n, 4, 3)))
    out = solve_legs(sk, legs, root, so3, _targets_for_ends(sk, ends, paw_rot), paw_rot)
    world = root[:, None] @ forward_kinematics(sk.rest_positions, sk.parents, out)
    scale = total.max() + np.abs(root[:, :3, 3]).max() + np.abs(ends).max()
    tol = ULPS * EPS * scale
    for k, leg in enumerate(legs):
        assert np.abs(world[:, leg.end, :3, 3] - ends[:, k]).max() < tol, leg.name
        assert np.abs(world[:, leg.end, :3, :3] - paw_rot[:, k]).max() < ULPS * EPS, leg.name
    # the spine, head and tail are untouched
    others = [j for j in range(25) if j not in {x for leg in legs for x in (leg.upper, leg.middle, leg.end, leg.paw)}]
    assert np.array_equal(out[:, others], so3[:, others])


@PROPS
@given(st.integers(0, 2**31 - 1))
def test_unreachable_targets_land_at_full_extension_towards_them(seed):
    sk = _skeleton(seed)
    legs = leg_chains(sk)
    rng = np.random.default_rng([seed, 3])
    n = 8
    root = _roots(rng, n)
    so3 = np.zeros((n, 25, 3))
    shoulders = _shoulders(sk, root, so3)
    total = chain_lengths(sk, legs).sum(1)
    d = rng.normal(size=(n, 4, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    ends = shoulders + total[:, None] * rng.uniform(1.0, 20.0, (n, 4, 1)) * d
    paw_rot = np.repeat(np.eye(3)[None, None], 4, 1).repeat(n, 0)
    out = solve_legs(sk, legs, root, so3, _targets_for_ends(sk, ends, paw_rot), paw_rot)
    got = joint_world_positions(sk, out, root)[:, [leg.end for leg in legs]]
    want = shoulders + MAX_EXTENSION * total[:, None] * d
    tol = ULPS * EPS * (total.max() + np.abs(root[:, :3, 3]).max() + np.abs(ends).max())
    assert np.abs(got - want).max() < tol


@pytest.mark.parametrize("k, side", [(0, 1.0), (0, -1.0), (2, 1.0), (2, -1.0)])
def test_no_half_turn_twist_as_a_paw_swings_forward_or_back(k, side):
    """A paw target swept from under the shoulder or hip to 83 degrees forward or back (short of
    the pole singularity along the body axis): both bones' world rotations move continuously. The
    old IK turned the upper or the middle bone half a turn about itself in each of these sweeps."""
    n = 200
    root = np.repeat(np.eye(4)[None], n, 0)
    leg = LEGS[k]
    top = SKEL.rest_positions[leg.upper]
    total = chain_lengths(SKEL, LEGS)[k].sum()
    ang = np.linspace(0.0, 1.45, n)
    ends = np.repeat((rest_ground_points(SKEL, LEGS) + end_sole_offsets(SKEL, LEGS))[None], n, 0)
    ends[:, k] = top + 0.8 * total * np.stack([np.zeros(n), -np.cos(ang), side * np.sin(ang)], 1)
    paw_rot = np.repeat(np.eye(3)[None, None], 4, 1).repeat(n, 0)
    out = solve_legs(SKEL, LEGS, root, np.zeros((n, 25, 3)), _targets_for_ends(SKEL, ends, paw_rot), paw_rot)
    for j in (leg.upper, leg.middle):
        g = forward_kinematics(SKEL.rest_positions, SKEL.parents, out)[:, j, :3, :3]
        step = np.swapaxes(g[:-1], -1, -2) @ g[1:]
        angle = np.degrees(np.arccos(np.clip((np.trace(step, axis1=-2, axis2=-1) - 1) / 2, -1, 1)))
        # the target turns 1.45 rad over 199 steps; a bone turns at most a few times that per step
        assert angle.max() < 5 * np.degrees(1.45 / (n - 1)), (SKEL.names[j], angle.max())


def _standing_sole_heights(sk, root, so3, ground):
    paws = joint_world_positions(sk, so3[None], root[None])[0, [leg.paw for leg in leg_chains(sk)]]
    return paws[:, 1] - paw_sole_heights(sk), paws


@pytest.mark.parametrize("scale", [0.3 / 0.45, 1.0, 0.8 / 0.45])
def test_standing_pose_crouch_follows_the_body(scale):
    """The template stands exactly as the corpus does (STAND_CROUCH); a scaled one by the scaled crouch."""
    from pets_usd.generate.sampling import standing_start

    sk = SKEL.scaled(scale)
    start = np.eye(4)
    start[:3, 3] = [0.5, 0.4, -1.0]
    root, ground = standing_pose(sk, start)
    assert root[1, 3] == pytest.approx(0.4 - STAND_CROUCH * scale, abs=ULPS * EPS)
    r2, so3 = standing_start(sk, start)
    soles, _ = _standing_sole_heights(sk, r2, so3, ground)
    assert np.abs(soles - 0.4).max() < ULPS * EPS * 2


def _legs_scaled(factors):
    rest = SKEL.rest_positions.copy()
    new = rest.copy()
    for leg, f in zip(LEGS, factors):
        for j in (leg.middle, leg.end, leg.paw):
            new[j] = new[SKEL.parents[j]] + f * (rest[j] - rest[SKEL.parents[j]])
    new[:, 1] -= new[[leg.paw for leg in LEGS], 1].min() - SKEL.rest_positions[[leg.paw for leg in LEGS], 1].min()
    return quad_from_rest(new)


def _posed_rest(so3):
    """A skeleton whose rest pose is the template posed by ``so3`` (joints only), standing on y = 0."""
    rest = joint_world_positions(SKEL, so3)
    paws = [leg.paw for leg in LEGS]
    rest[:, 1] += SKEL.rest_positions[paws, 1].min() - rest[paws, 1].min()
    return quad_from_rest(rest)


def _stride():
    so3 = np.zeros((25, 3))
    so3[4], so3[5], so3[8] = [-0.45, 0, 0], [0.3, 0, 0], [0.35, 0, 0]
    so3[17], so3[18], so3[21], so3[22] = [0.4, 0, 0], [-0.2, 0, 0], [-0.35, 0, 0], [0.15, 0, 0]
    return so3


def _raised_paw():
    so3 = np.zeros((25, 3))
    so3[4], so3[5] = [-0.6, 0, 0], [1.2, 0, 0]  # the rig test's raised front paw
    return so3


def _sitting():
    so3 = np.zeros((25, 3))
    so3[17], so3[18], so3[21], so3[22] = [-1.3, 0, 0], [2.2, 0, 0], [-1.3, 0, 0], [2.2, 0, 0]  # hind legs folded
    return so3


@pytest.mark.parametrize("name, sk", [
    ("long legs", _legs_scaled([1.25] * 4)),
    ("short legs", _legs_scaled([0.75] * 4)),
    ("mixed legs", _legs_scaled([1.25, 0.75, 0.75, 1.25])),
    ("mid-stride", _posed_rest(_stride())),
    ("raised paw", _posed_rest(_raised_paw())),
    ("sitting", _posed_rest(_sitting())),
])
def test_standing_start_puts_every_paw_on_the_surface(name, sk):
    from pets_usd.generate.sampling import standing_start

    start = np.eye(4)
    start[:3, :3] = axis_angle_to_matrix(np.array([0.0, 0.8, 0.0]))
    start[:3, 3] = [1.0, 0.7, 2.0]
    root, so3 = standing_start(sk, start)
    assert np.isfinite(so3).all()
    soles, _ = _standing_sole_heights(sk, root, so3, None)
    assert np.abs(soles - 0.7).max() < ULPS * EPS * 4, (name, soles - 0.7)
    # no leg spans more of its length than the template's standing legs do
    legs = leg_chains(sk)
    j = joint_world_positions(sk, so3[None], root[None])[0]
    span = np.array([np.linalg.norm(j[leg.end] - j[leg.upper]) for leg in legs]) / chain_lengths(sk, legs).sum(1)
    j0 = joint_world_positions(SKEL, standing_start(SKEL, start)[1][None], standing_start(SKEL, start)[0][None])[0]
    span0 = np.array([np.linalg.norm(j0[leg.end] - j0[leg.upper]) for leg in LEGS]) / chain_lengths(SKEL, LEGS).sum(1)
    assert (span <= span0 + 1e-9).all(), (name, span, span0)


def test_longer_legs_crouch_by_their_length():
    """The template stretched 1.25x vertically: same body length, legs about 25 % longer, every rest
    paw standing. It crouches by the template's crouch scaled by its legs, not by its body length."""
    sk = quad_from_rest(SKEL.rest_positions * [1.0, 1.25, 1.0])
    ratio = chain_lengths(sk, LEGS).sum(1) / chain_lengths(SKEL, LEGS).sum(1)
    root, _ = standing_pose(sk, np.eye(4))
    # the legs are not purely vertical, so their length grows by a little less than 1.25
    assert -root[1, 3] == pytest.approx(ratio.min() * STAND_CROUCH, rel=0.05)
    assert ratio.min() > 1.2 and ratio.min() / sk.body_scale > 1.15  # the legs grew, the body barely did


def test_raised_rest_paw_stands_on_its_partners_sole():
    sk = _posed_rest(_raised_paw())
    sole = paw_sole_heights(sk)
    assert sk.rest_positions[LEGS[0].paw, 1] > sole[0] + 0.03  # raised in the rest pose
    assert sole[0] == sk.rest_positions[LEGS[1].paw, 1]
    assert np.array_equal(paw_sole_heights(SKEL), SKEL.rest_positions[[leg.paw for leg in LEGS], 1])


# ---- refusing bad pets ------------------------------------------------------------------------

def _template_with(rest=None, points=None, names=None, parents=None):
    from dataclasses import replace

    from pets_usd.core.species.quad import Skeleton
    from pets_usd.core.species.template import default_cat

    cat = default_cat()
    sk = cat.skeleton
    new = Skeleton(tuple(names or sk.names), np.array(parents if parents is not None else sk.parents),
                   sk.rest_positions if rest is None else rest, sk.symmetry, sk.limb_joints, sk.paw_joints)
    return replace(cat, skeleton=new, points=cat.points if points is None else points)


def test_check_pet_passes_the_template_and_refuses_bad_pets():
    from pets_usd.generate.pet_check import check_pet, min_link_length, paw_clearance
    from pets_usd.core.species.quad import QUAD_NAMES, QUAD_PARENTS

    check_pet(_template_with(), "cat.usda")
    rest = SKEL.rest_positions
    cases = []
    r = rest.copy()
    r[18] = np.nan
    cases.append((_template_with(rest=r), "L_knee", "non-finite"))
    r = rest.copy()
    r[9] = r[8] + 0.5 * min_link_length(SKEL) * np.array([0, -1.0, 0])  # the elbow on the shoulder
    cases.append((_template_with(rest=r), "R_elbow", "coincident"))
    short = SKEL.rest_positions.copy()
    leg = LEGS[3]
    f = 0.9 * paw_clearance(SKEL) / chain_lengths(SKEL, LEGS)[3].sum()
    for j in (leg.middle, leg.end, leg.paw):
        short[j] = short[SKEL.parents[j]] + f * (rest[j] - rest[SKEL.parents[j]])
    cases.append((_template_with(rest=short), "R_hip", "cannot step"))
    names = list(QUAD_NAMES)
    names[5] = "L_forearm"
    cases.append((_template_with(names=names), "L_forearm", "quad skeleton"))
    parents = list(QUAD_PARENTS)
    parents[18] = 0
    cases.append((_template_with(parents=parents), "L_knee", "hangs off"))
    pts = _template_with().points.copy()
    pts[10] = np.inf
    cases.append((_template_with(points=pts), "mesh point 10", "not finite"))
    r = rest.copy()
    r[3, 2] = r[12, 2] - 0.5  # the head behind the tail base
    cases.append((_template_with(rest=r), "spine4", "body length"))
    for tpl, joint, why in cases:
        with pytest.raises(InputError) as err:
            check_pet(tpl, "my_cat.usda")
        msg = str(err.value)
        assert msg.startswith("my_cat.usda: ") and joint in msg and why in msg and "\n" not in msg, msg
