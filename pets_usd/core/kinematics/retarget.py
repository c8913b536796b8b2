"""Retarget leg motion from the template's legs onto a pet's own legs (any quad skeleton).

The motion model generates joint angles for the template cat at the pet's body scale. Copied
onto a pet whose legs are unequal (the "legs +-25 % per leg" cat of issue 19), they put the
paws elsewhere: a short leg's paw hangs in the air while the long legs carry the body, and a
paw the template plants slides. :func:`retarget_legs` keeps what the paws do instead: a
*source* skeleton (:func:`source_skeleton`) is posed with the generated angles, its root
lowered or raised by the two bodies' standing heights (:func:`stand_height_offset`), and each
of the pet's legs is solved by the project's leg IK
(:func:`pets_usd.core.kinematics.legs.solve_legs`) so that its paw lands on the source paw's
ground point with the source paw's orientation, moved by where the pet stands that paw rather
than the source (:func:`pets_usd.core.kinematics.legs.standing_pose`). A planted source paw is
a planted pet paw, on the same surface; the spine, head and tail keep the generated angles,
and the root is the pet's.

The source is the template at the pet's body scale with its legs scaled by the pet's mean leg
scale (:func:`leg_scale`): the angles are kept as they are for the leg length the four legs
share, so the template itself, a scaled template and a cat whose legs are all 25 % longer or
shorter need no retarget (:func:`needs_retarget`); the motion's lengths follow that leg length
(:func:`motion_scale`, the generator's body units). Retargeting those onto the template's legs
too was measured (shipped checkpoint, bedroom, 3 x 6 s): stance paws within 3 cm 0.968 -> 0.996
with 25 % longer legs, but with 25 % shorter ones the template's reach put a fore paw 1.5 cm
into the side of the furniture (frames with a paw inside 0.000 -> 0.024).

Example:
    >>> import numpy as np
    >>> from pets_usd.core.kinematics.legs import leg_chains
    >>> from pets_usd.core.kinematics.skinning import joint_world_positions
    >>> from pets_usd.core.species.quad import quad_from_rest, quad_skeleton
    >>> sk = quad_skeleton()
    >>> rest = sk.rest_positions.copy()
    >>> for j in (6, 7):  # the right fore leg's wrist and hand 30 % higher: a shorter leg
    ...     rest[j, 1] += 0.3 * (rest[4, 1] - rest[j, 1])
    >>> pet = quad_from_rest(rest)
    >>> needs_retarget(pet)
    True
    >>> root = np.eye(4)[None]
    >>> so3 = retarget_legs(pet, root, np.zeros((1, 25, 3)))
    >>> paws = joint_world_positions(pet, so3, root)[0, [leg.paw for leg in leg_chains(pet)]]
    >>> bool(np.ptp(paws[:, 1]) < 0.02)  # the four paws level again
    True
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from pets_usd.core.geometry.rotations import yaw_matrix, yaw_of
from pets_usd.core.kinematics.legs import chain_lengths, end_sole_offsets, leg_chains, solve_legs, standing_pose
from pets_usd.core.kinematics.skinning import forward_kinematics

__all__ = ["RETARGET_TOLERANCE", "leg_scale", "legs_scaled", "motion_scale", "needs_retarget", "retarget_legs", "source_skeleton", "stand_height_offset"]

#: Legs whose bone lengths are within this share of the source's keep the generated angles as they are.
RETARGET_TOLERANCE = 0.02


def legs_scaled(skeleton, factors):
    """``skeleton`` with each leg's links below the shoulder or hip scaled by ``factors`` [4] (in
    :data:`~pets_usd.core.kinematics.legs.LEG_NAMES` order), raised or lowered so its lowest paw
    joint stays at the same height (the rest pose stands on the same ground)."""
    rest = skeleton.rest_positions
    new = rest.copy()
    legs = leg_chains(skeleton)
    for leg, f in zip(legs, np.broadcast_to(np.asarray(factors, dtype=np.float64), (len(legs),))):
        for j in (leg.middle, leg.end, leg.paw):
            p = skeleton.parents[j]
            new[j] = new[p] + f * (rest[j] - rest[p])
    paws = [leg.paw for leg in legs]
    new[:, 1] += rest[paws, 1].min() - new[paws, 1].min()
    return replace(skeleton, rest_positions=new)


def _template_at_body_length(skeleton):
    from pets_usd.core.species.quad import quad_skeleton

    template = quad_skeleton()
    return template.scaled(skeleton.body_length / template.body_length)


def leg_scale(skeleton) -> float:
    """The mean of ``skeleton``'s leg lengths over the template cat's scaled to its body length,
    rounded to 1e-4 (the template and every uniformly scaled copy of it: exactly 1.0).

    Example:
        >>> from pets_usd.core.species.quad import quad_skeleton
        >>> leg_scale(quad_skeleton().scaled(1.7)), leg_scale(legs_scaled(quad_skeleton(), 1.25))
        (1.0, 1.25)
    """
    template = _template_at_body_length(skeleton)
    ratio = chain_lengths(skeleton, leg_chains(skeleton)).sum(1) / chain_lengths(template, leg_chains(template)).sum(1)
    return round(float(ratio.mean()), 4)


def motion_scale(skeleton) -> float:
    """The length unit the motion model works in for this pet (its *body units*): ``body_scale`` x
    :func:`leg_scale`.

    Strides and the body's height over its paws follow the legs (dynamic similarity: the
    quadruped's characteristic length is its leg length), so a cat whose four legs are 25 %
    longer travels 25 % further on the same joint angles instead of sliding its planted paws
    (its paws sweep 25 % further under the same angles). The template and its scaled copies:
    ``body_scale`` itself.
    """
    return float(skeleton.body_scale) * leg_scale(skeleton)


def source_skeleton(skeleton):
    """The skeleton the pet's joint angles are kept for: the template cat scaled to ``skeleton``'s body
    length, its legs scaled by :func:`leg_scale`."""
    return legs_scaled(_template_at_body_length(skeleton), leg_scale(skeleton))


def needs_retarget(skeleton, source=None, tolerance: float = RETARGET_TOLERANCE) -> bool:
    """Whether some leg bone of ``skeleton`` differs from the source's by more than ``tolerance`` of it.

    The template, a uniformly scaled copy of it and the template with all four legs scaled alike do
    not (their motion is authored as generated).
    """
    source = source_skeleton(skeleton) if source is None else source
    mine, theirs = chain_lengths(skeleton, leg_chains(skeleton)), chain_lengths(source, leg_chains(source))
    return bool(np.any(np.abs(mine - theirs) > tolerance * theirs))


def stand_height_offset(skeleton, source) -> float:
    """Root height of ``skeleton`` standing minus the source's standing on the same surface (metres)."""
    return float(standing_pose(skeleton, np.eye(4))[0][1, 3] - standing_pose(source, np.eye(4))[0][1, 3])


def retarget_legs(skeleton, root: np.ndarray, so3: np.ndarray, source=None) -> np.ndarray:
    """The pet's articulation [T, J, 3] whose paws do what the source's paws do under ``so3``.

    Args:
        skeleton: the pet's skeleton (canonical frame).
        root: float64 [T, 4, 4] the pet's world root poses.
        so3: float64 [T, J, 3] the generated articulation (the source's joint angles).
        source: the skeleton ``so3`` is for (default :func:`source_skeleton` of ``skeleton``).

    Returns:
        float64 [T, J, 3]: ``so3`` with the pet's 4 x 4 leg joints solved so each paw reaches
        the source paw's ground point (the source's root ``root`` moved down by
        :func:`stand_height_offset`), shifted in the body's heading by the difference of the
        two skeletons' standing ground points, with the source paw's world orientation.
    """
    source = source_skeleton(skeleton) if source is None else source
    legs, src_legs = leg_chains(skeleton), leg_chains(source)
    root = np.asarray(root, dtype=np.float64)
    src_root = root.copy()
    src_root[:, 1, 3] -= stand_height_offset(skeleton, source)
    world = src_root[:, None] @ forward_kinematics(source.rest_positions, source.parents, np.asarray(so3, np.float64))
    ends = [leg.end for leg in src_legs]
    paw = world[:, ends]  # [T, 4, 4, 4]
    paw_rot = paw[..., :3, :3]
    ground = paw[..., :3, 3] - np.einsum("tkij,kj->tki", paw_rot, end_sole_offsets(source, src_legs))
    # where the pet stands each paw relative to where the template does, in the body's heading
    shift = standing_pose(skeleton, np.eye(4))[1] - standing_pose(source, np.eye(4))[1]
    shift[:, 1] = 0.0
    heading = yaw_matrix(yaw_of(root[:, :3, :3]))  # [T, 3, 3]
    ground = ground + np.einsum("tij,kj->tki", heading, shift)
    return solve_legs(skeleton, legs, root, so3, ground, paw_rot)
