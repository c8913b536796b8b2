"""Refuse a pet that cannot be animated before any generation work starts.

:func:`check_pet` looks at what generation relies on and names the asset and the joint at
fault in one line (:class:`pets_usd.core.errors.InputError`): the quad skeleton's layout (its
25 joints and their parents), finite rest data (joints, mesh points, skin weights), a body
with a length (the head in front of the tail base), and legs that can stand and step: no
zero-length or coincident bones in a leg chain, and each leg longer than the paw clearance
the gaits lift a paw by (scaled to the body).

Example:
    >>> from pets_usd.core.species.template import default_cat
    >>> check_pet(default_cat(), "cat.usda")        # the template passes: returns None
"""

from __future__ import annotations

import os

import numpy as np

from pets_usd.core.errors import InputError

__all__ = ["check_pet", "paw_clearance", "min_link_length"]

# Joints closer than one voxel of the rig's default grid (body length / 80) are coincident:
# the rig cannot place two joints nearer than that, and no cat's bone is that short (the
# template's shortest leg link, the hind paw, is 7 % of its body length).
_RIG_VOXELS_PER_BODY = 80


def paw_clearance(skeleton) -> float:
    """Highest paw lift of the corpus's gaits (walk, trot, turn), scaled to this body (metres)."""
    from pets_usd.synth.gait import TROT, TURN, WALK

    return max(g.lift for g in (WALK, TROT, TURN)) * skeleton.body_scale


def min_link_length(skeleton) -> float:
    """Shortest leg link that is not a coincident pair of joints: one rig voxel of this body."""
    return skeleton.body_length / _RIG_VOXELS_PER_BODY


def check_pet(template, asset_path: str | os.PathLike) -> None:
    """Raise :class:`InputError` naming ``asset_path`` and the joint if ``template`` cannot be animated.

    Args:
        template: the pet (:class:`pets_usd.core.species.template.CatTemplate`, as read from the asset).
        asset_path: the asset's file, for the message.

    Raises:
        InputError: not the quad layout; non-finite joints, points or weights; no body length;
            a zero-length or coincident leg bone; a leg shorter than the paw clearance.
    """
    from pets_usd.core.kinematics.legs import chain_lengths, leg_chains
    from pets_usd.core.species.quad import QUAD_NAMES, QUAD_PARENTS

    sk = template.skeleton
    names = tuple(sk.names)
    if len(names) != len(QUAD_NAMES):
        raise InputError(asset_path, f"pet asset has a {len(names)}-joint skeleton, not the 25-joint quad skeleton")
    for i, (name, want) in enumerate(zip(names, QUAD_NAMES)):
        if name != want:
            raise InputError(asset_path, f"joint {i} is {name!r} where the quad skeleton has {want!r}")
        if int(sk.parents[i]) != QUAD_PARENTS[i]:
            parent = names[sk.parents[i]] if sk.parents[i] >= 0 else "the root"
            expect = QUAD_NAMES[QUAD_PARENTS[i]] if QUAD_PARENTS[i] >= 0 else "the root"
            raise InputError(asset_path, f"joint {name!r} hangs off {parent}, not {expect} as in the quad skeleton")
    bad = ~np.isfinite(sk.rest_positions).all(1)
    if bad.any():
        raise InputError(asset_path, f"joint {names[int(np.argmax(bad))]!r} has a non-finite rest position")
    points = np.asarray(template.points)
    bad_v = ~np.isfinite(points).all(1)
    if bad_v.any():
        raise InputError(asset_path, f"mesh point {int(np.argmax(bad_v))} is not finite")
    weights = np.asarray(template.joint_weights, dtype=np.float64)
    bad_w = ~np.isfinite(weights).all(1)
    if bad_w.any():
        raise InputError(asset_path, f"mesh point {int(np.argmax(bad_w))} has non-finite skin weights")
    if not sk.body_length > 0:
        raise InputError(asset_path, f"joint 'spine4' (the head) is not in front of 'tail1' (the tail base): "
                                     f"body length {sk.body_length:.3g}")
    legs = leg_chains(sk)
    rest = sk.rest_positions
    shortest = min_link_length(sk)
    for leg in legs:
        chain = (leg.upper, leg.middle, leg.end, leg.paw)
        for a, b in zip(chain, chain[1:]):
            link = float(np.linalg.norm(rest[b] - rest[a]))
            if link < shortest:
                raise InputError(asset_path, f"leg joint {names[b]!r} is {100 * link:.2g} cm from {names[a]!r} "
                                             f"(coincident: under {100 * shortest:.2g} cm, one rig voxel of this body)")
    clearance = paw_clearance(sk)
    for leg, (l1, l2) in zip(legs, chain_lengths(sk, legs)):
        if l1 + l2 <= clearance:
            raise InputError(asset_path, f"leg {names[leg.upper]!r} is {100 * (l1 + l2):.2g} cm long, not longer than "
                                         f"the {100 * clearance:.2g} cm a paw is lifted while walking: the pet cannot step")
