"""Ground-contact clean-up of generated motions: keep planted paws on the support surface.

A standard motion clean-up step, applied by the generator after the model (switch it off with
``GenerateConfig(contact_cleanup=False)`` / ``--no-contact-cleanup`` to see the raw model
output). Only the root height changes: per frame, the root moves vertically so that the
planted (slow) paws' soles meet the support surface under them; frames with no planted paw
(flight) take the offset interpolated from their neighbours, so jump arcs keep their shape
relative to take-off and landing; no paw is left below the surface beneath it.
"""

from __future__ import annotations

import numpy as np

from pets_usd.core.kinematics.legs import (
    MAX_EXTENSION,
    chain_lengths,
    end_sole_offsets,
    leg_chains,
    paw_sole_heights,
    solve_legs,
)
from pets_usd.core.kinematics.skinning import joint_world_positions
from pets_usd.generate.scene_query import SceneQuery
from pets_usd.core.species.quad import Skeleton

STANCE_SPEED_MPS = 0.15  # a template paw moving slower than this horizontally (m/s) is planted


def horizontal_speeds(points: np.ndarray, fps: float) -> np.ndarray:
    """Horizontal (x, z) speed [T, P] of points [T, P, 3] in m/s; frame 0 takes frame 1's."""
    speed = np.zeros(points.shape[:2])
    if len(points) > 1:
        speed[1:] = np.linalg.norm(np.diff(points[..., [0, 2]], axis=0), axis=-1) * fps
        speed[0] = speed[1]
    return speed


def support_under_paws(query: SceneQuery, joints: np.ndarray, legs, search: float) -> np.ndarray:
    """Support height [T, 4] under each paw: the highest surface below ``search`` above the paw, and
    below the leg's shoulder or hip (a table top over a paw under the table does not carry it)."""
    paws = joints[:, [leg.paw for leg in legs]]
    uppers = joints[:, [leg.upper for leg in legs], 1]
    below = np.minimum(paws[..., 1] + search, uppers)
    return query.support_height(paws.reshape(-1, 3)[:, [0, 2]], below.reshape(-1)).reshape(paws.shape[:2])


def _flat_paw_support(root: np.ndarray, joints: np.ndarray, legs, skeleton: Skeleton, query: SceneQuery,
                      search: float) -> tuple[np.ndarray, np.ndarray]:
    """The body's yaw [T, 3, 3] and the support height [T, 4] under each paw once laid flat.

    A flat paw sits at its rest offset from the end joint turned with the body's yaw; the surface
    is looked for there, so a paw at a surface's edge lands on the surface it ends up over.
    """
    t = len(joints)
    yaw_only = np.zeros((t, 3, 3))
    fwd = root[:, :3, 2].copy()
    fwd[:, 1] = 0
    fwd /= np.maximum(np.linalg.norm(fwd, axis=1, keepdims=True), 1e-9)
    yaw_only[:, :, 2] = fwd
    yaw_only[:, :, 1] = [0, 1, 0]
    yaw_only[:, :, 0] = np.cross(yaw_only[:, :, 1], fwd)
    rest = skeleton.rest_positions
    paw_idx = [leg.paw for leg in legs]
    paw_offset = np.array([rest[leg.paw] - rest[leg.end] for leg in legs]) * [1.0, 0.0, 1.0]
    flat = joints.copy()
    flat[:, paw_idx] = joints[:, [leg.end for leg in legs]] + np.einsum("tij,kj->tki", yaw_only, paw_offset)
    flat[:, paw_idx, 1] = joints[:, paw_idx, 1]
    return yaw_only, support_under_paws(query, flat, legs, search)


def _smooth(x: np.ndarray, sigma: float) -> np.ndarray:
    if sigma <= 0 or len(x) < 3:
        return x
    r = int(3 * sigma)
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma) ** 2)
    k /= k.sum()
    padded = np.pad(x, r, mode="edge")
    return np.convolve(padded, k, mode="valid")


def ground_root_heights(root: np.ndarray, so3: np.ndarray, fps: float, skeleton: Skeleton, query: SceneQuery,
                        sigma: float = 1.5, search: float = 0.3) -> np.ndarray:
    """Root poses [T, 4, 4] with heights corrected so planted paws rest on the surface below them.

    Args:
        root: [T, 4, 4] world root poses (canonical frame).
        so3: [T, J, 3] articulation.
        fps: frame rate (sets what counts as a planted paw).
        skeleton: the pet's skeleton (paw joints and their rest heights above the sole).
        query: the scene's support-surface queries.
        sigma: temporal smoothing of the correction, in frames.
        search: how far above a paw (metres) a support surface is still looked for (never above
            the leg's shoulder or hip).
    """
    legs = leg_chains(skeleton)
    joints = joint_world_positions(skeleton, so3, root)  # [T, J, 3]
    paws = joints[:, [leg.paw for leg in legs]]  # [T, P, 3]
    t, p = paws.shape[:2]
    sole = paws[..., 1] - paw_sole_heights(skeleton, legs)
    _, support = _flat_paw_support(root, joints, legs, skeleton, query, search)
    speed = horizontal_speeds(paws, fps)
    gap = support - sole  # > 0: the sole is below the surface
    planted = (speed < stance_speed(skeleton)) & np.isfinite(gap)
    offset = _masked_median(gap, planted)
    known = np.flatnonzero(np.isfinite(offset))
    if len(known) == 0:
        return root.copy()
    offset = np.interp(np.arange(t), known, offset[known])
    offset = _smooth(offset, sigma)
    # no paw left inside the surface beneath it ...
    floor_gap = np.where(np.isfinite(gap), gap, -np.inf).max(1)
    offset = np.maximum(offset, np.where(np.isfinite(floor_gap), floor_gap, offset))
    # ... but never lifted so high that a planted leg cannot reach its surface (plant_paws lifts a
    # paw out of the surface by folding its leg; no leg stretches further than it is long)
    offset = np.minimum(offset, _reach_cap(joints, legs, skeleton, support, planted))
    out = root.copy()
    out[:, 1, 3] += offset
    return out


def _masked_median(x: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Per row of ``x`` [T, P], the median of the entries where ``mask`` (nan where none): what
    ``np.median(x[i, mask[i]])`` gives row by row (the middle entry, or the mean of the middle two).

    Example:
        >>> _masked_median(np.array([[3.0, 1.0, 2.0, 9.0], [1.0, 2.0, 4.0, 8.0]]),
        ...                np.array([[True, True, True, False], [True, False, True, False]])).tolist()
        [2.0, 2.5]
    """
    count = mask.sum(1)
    if x.shape[1] == 0:
        return np.full(len(x), np.nan)
    s = np.sort(np.where(mask, x, np.inf), axis=1)  # the masked entries first, ascending
    rows = np.arange(len(x))
    lo, hi = s[rows, np.maximum(count - 1, 0) // 2], s[rows, count // 2]
    mid = np.where(count % 2 == 1, lo, (lo + hi) / 2)
    return np.where(count > 0, mid, np.nan)


def stance_speed(skeleton: Skeleton) -> float:
    """Horizontal paw speed (m/s) under which a paw of this pet is planted: :data:`STANCE_SPEED_MPS`
    for the template's legs, scaled by the square root of the leg length (dynamic similarity)."""
    from pets_usd.core.species.quad import quad_skeleton

    template = quad_skeleton()
    ratio = chain_lengths(skeleton, leg_chains(skeleton)).sum() / chain_lengths(template, leg_chains(template)).sum()
    return STANCE_SPEED_MPS * float(np.sqrt(ratio))


def _reach_cap(joints: np.ndarray, legs, skeleton: Skeleton, support: np.ndarray, planted: np.ndarray) -> np.ndarray:
    """Highest root lift [T] at which every planted, reachable leg still reaches the surface under it (inf: none)."""
    lengths = chain_lengths(skeleton, legs).sum(1) * MAX_EXTENSION
    lift = end_sole_offsets(skeleton, legs)[:, 1]
    upper = joints[:, [leg.upper for leg in legs]]
    end = joints[:, [leg.end for leg in legs]]
    r2 = ((end[..., [0, 2]] - upper[..., [0, 2]]) ** 2).sum(-1)
    reach2 = lengths**2 - r2
    ok = planted & (reach2 > 0) & np.isfinite(support)
    cap = np.where(ok, support + lift - upper[..., 1] + np.sqrt(np.maximum(reach2, 0.0)), np.inf)
    return cap.min(1)


def plant_paws(root: np.ndarray, so3: np.ndarray, fps: float, skeleton: Skeleton, query: SceneQuery,
               blend_frames: int = 3, search: float = 0.3) -> np.ndarray:
    """Articulation [T, J, 3] whose planted paws rest flat on the support surface below them.

    Each leg is re-solved by the synth corpus's analytic two-bone IK
    (:func:`pets_usd.core.kinematics.legs.solve_legs`, the one leg IK of the project): a paw's target is
    where it already is, moved vertically onto the surface by a weight that rises to 1 over
    ``blend_frames`` frames around the planted phases, so swing phases keep their height.
    """
    legs = leg_chains(skeleton)
    joints = joint_world_positions(skeleton, so3, root)
    paw_idx = [leg.paw for leg in legs]
    paws = joints[:, paw_idx]  # [T, 4, 3]
    t = len(paws)
    ground = joints[:, [leg.end for leg in legs]].copy()  # under each end joint, at sole level
    ground[..., 1] = paws[..., 1] - paw_sole_heights(skeleton, legs)
    yaw_only, support = _flat_paw_support(root, joints, legs, skeleton, query, search)
    speed = horizontal_speeds(paws, fps)
    planted = ((speed < stance_speed(skeleton)) & np.isfinite(support)).astype(np.float64)
    k = np.ones(2 * blend_frames + 1) / (2 * blend_frames + 1)
    weight = np.stack([np.clip(np.convolve(np.pad(planted[:, i], blend_frames, mode="edge"), k, mode="valid") * 1.5, 0, 1)
                       for i in range(len(legs))], 1)
    weight = np.where(planted > 0, 1.0, weight)
    target = ground.copy()
    target[..., 1] += np.where(np.isfinite(support), weight * (support - ground[..., 1]), 0.0)
    # no paw, planted or swinging, is left inside the surface under it
    target[..., 1] = np.maximum(target[..., 1], np.where(np.isfinite(support), support, -np.inf))
    # a planted paw its leg cannot reach at any body height (a rest pose stretched far forward or
    # back) is brought in towards under its shoulder or hip until it can: on the surface, not in the air
    reach = chain_lengths(skeleton, legs).sum(1) * MAX_EXTENSION
    upper = joints[:, [leg.upper for leg in legs]]
    end_target = target[..., 1] + end_sole_offsets(skeleton, legs)[:, 1]
    out = target[..., [0, 2]] - upper[..., [0, 2]]
    r = np.linalg.norm(out, axis=-1)
    r_max = np.sqrt(np.maximum(reach**2 - (upper[..., 1] - end_target) ** 2, 0.0))
    pull = np.where(r > r_max, r_max / np.maximum(r, 1e-12), 1.0)
    target[..., [0, 2]] -= (weight * (1.0 - pull))[..., None] * out
    return solve_legs(skeleton, legs, root, so3, target, np.repeat(yaw_only[:, None], len(legs), 1))
