"""Ground-contact clean-up of generated motions: keep planted paws on the support surface.

A standard motion clean-up step, applied by the generator after the model (switch it off with
``GenerateConfig(contact_cleanup=False)`` / ``--no-contact-cleanup`` to see the raw model
output). :func:`ground_root_heights` moves the root vertically, per frame, so that the
planted (slow) paws' soles meet the support surface under them; frames with no planted paw
(flight) take the offset interpolated from their neighbours, so jump arcs keep their shape
relative to take-off and landing; no paw is left below the surface beneath it; a correction that
jumps for a frame or two (:func:`drop_pops`: a paw alone under a low table top) is dropped, and a
drop is never faster than a fall (:func:`no_faster_than_falling`: walking off a seat's edge).
:func:`clear_body` moves a body that walked into furniture (a wall block) horizontally out of it,
:func:`plant_paws` then re-solves the legs so planted paws rest flat on that surface, and
:func:`clear_paws` moves a paw that went sideways into furniture (a chair leg, the side of a bed)
horizontally out of it, which no vertical move can undo.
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
from pets_usd.core.kinematics.skinning import forward_kinematics, joint_world_positions
from pets_usd.core.physics import GRAVITY
from pets_usd.generate.scene_query import SceneQuery
from pets_usd.core.species.quad import Skeleton

STANCE_SPEED_MPS = 0.15  # a template paw moving slower than this horizontally (m/s) is planted
#: A planted paw whose surface lies more than this (metres x body scale) below the surface the other
#: planted paws put the body on hangs over an edge: the affordances' walkable step
#: (:attr:`pets_usd.generate.affordances.AffordanceConfig.step`). While such paws are fewer than half
#: the planted ones, their legs' reach does not cap the body.
EDGE_DROP = 0.06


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
                        sigma: float = 1.5, search: float = 0.3, keep_first: bool = False) -> np.ndarray:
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
        keep_first: frame 0 is already grounded (a chained clip's seam: the frame before it kept):
            its height stays, and the pop and fall limits start from it.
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
    # paw out of the surface by folding its leg; no leg stretches further than it is long); a paw
    # hanging over an edge, a step below the others, does not pull the body down to its floor while
    # most planted paws stand on the body's surface (half the body over a ledge walks off it)
    hanging = planted & (gap < offset[:, None] - EDGE_DROP * skeleton.body_scale)
    few = 2 * hanging.sum(1) < planted.sum(1)
    offset = np.minimum(offset, _reach_cap(joints, legs, skeleton, support, planted & ~(hanging & few[:, None])))
    if keep_first:
        offset[0] = 0.0
    offset = drop_pops(offset, fps, skeleton.body_scale)
    out = root.copy()
    out[:, 1, 3] = no_faster_than_falling(root[:, 1, 3] + offset, fps)
    return out


#: A root-height correction that departs from its running median by more than this (metres, for the
#: template cat; x body scale) for at most :data:`POP_SECONDS` is a pop, not motion: the root bobs
#: about 1 cm in a walk, and a paw alone under a low table top (0.2-0.25 m, beside the body) lifted the
#: whole cat that high for one or two frames.
POP_HEIGHT = 0.03
#: The longest pop (seconds): three frames at 30 fps; a jump's flight lasts 0.2 s or more.
POP_SECONDS = 0.1


def drop_pops(x: np.ndarray, fps: float, body_scale: float = 1.0) -> np.ndarray:
    """Heights ``x`` [T] (metres, at ``fps``) with each pop replaced by the running median: a run of at
    most :data:`POP_SECONDS` that departs from the median over twice that and a frame by more than
    :data:`POP_HEIGHT` x ``body_scale``; the rest unchanged.

    Example:
        >>> drop_pops(np.array([0.0, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0, 0.01]), 30.0).tolist()
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.01]
        >>> drop_pops(np.array([0.0, 0.0, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3]), 30.0).tolist()  # a step stays
        [0.0, 0.0, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3]
    """
    from scipy.ndimage import median_filter

    frames, height = max(1, round(POP_SECONDS * fps)), POP_HEIGHT * body_scale
    if len(x) < 2 * frames + 1:
        return x
    median = median_filter(x, size=2 * frames + 1, mode="nearest")
    return np.where(np.abs(x - median) > height, median, x)


def no_faster_than_falling(y: np.ndarray, fps: float) -> np.ndarray:
    """Heights ``y`` [T] (metres) that never speed up downwards faster than gravity: the ground pushes a
    body up, never pulls it down, so a drop the clean-up asks for (the surface under the paws falling
    away at a seat's edge) becomes a fall; slower motion is unchanged.

    Example:
        >>> y = no_faster_than_falling(np.array([0.3, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), 30.0)
        >>> [round(float(v), 3) for v in y]
        [0.3, 0.3, 0.289, 0.267, 0.235, 0.191, 0.136, 0.071, 0.0]
    """
    out = np.array(y, dtype=np.float64)
    dt = 1.0 / fps
    speed = 0.0  # downwards, m/s
    for t in range(1, len(out)):
        lowest = out[t - 1] - (speed + GRAVITY * dt) * dt
        if out[t] < lowest:
            out[t], speed = lowest, speed + GRAVITY * dt
        else:
            speed = max(0.0, (out[t - 1] - out[t]) / dt)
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


#: Directions (evenly spaced) a free spot is looked for in around a paw inside furniture.
CLEAR_DIRECTIONS = 16
#: Rings (evenly spaced out to the paw's length) a free spot is looked for on: a 0.45 m cat's fore paw
#: (5.6 cm) in 7 mm steps, finer than the 0.5-2.5 cm the bedroom's chair legs took its paws in.
CLEAR_RINGS = 8


def _clear_directions() -> np.ndarray:
    """The :data:`CLEAR_DIRECTIONS` horizontal unit vectors [D, 3] a free spot is looked for along."""
    angles = 2 * np.pi * np.arange(CLEAR_DIRECTIONS) / CLEAR_DIRECTIONS
    return np.stack([np.cos(angles), np.zeros_like(angles), np.sin(angles)], 1)


def _nearest_free(points: np.ndarray, reach: np.ndarray, inside_fn) -> np.ndarray:
    """Horizontal offset [N, 3] from each point [N, 3] to the nearest spot (of :data:`CLEAR_RINGS` rings
    out to ``reach`` [N], :data:`CLEAR_DIRECTIONS` directions) that is not inside furniture and whose
    next ring outwards is not either (a spot with room, not a sliver); zero where none is."""
    dirs = _clear_directions()
    radii = np.arange(1, CLEAR_RINGS + 2) / CLEAR_RINGS  # [R + 1], the last ring only checks room beyond
    spots = points[:, None, None] + reach[:, None, None, None] * radii[None, :, None, None] * dirs[None, None]
    free = ~inside_fn(spots)  # [N, R + 1, D]
    ok = free[:, :-1] & free[:, 1:]
    out = np.zeros_like(points)
    for i in range(len(points)):
        hit = np.argwhere(ok[i])  # ring-major: the first is the nearest ring, its first direction
        if len(hit):
            r, d = hit[0]
            out[i] = reach[i] * radii[r] * dirs[d]
    return out


#: How far (metres x body scale) the body may be moved out of furniture it walked into: a wall block
#: the walker drifted 10-30 cm into (room 27's notch).
BODY_CLEAR_REACH = 0.3
#: Frames over which that move rises and falls (0.33 s at 30 fps): a drift, not a pop.
BODY_CLEAR_FRAMES = 10


def clear_body(root: np.ndarray, so3: np.ndarray, skeleton: Skeleton, query: SceneQuery,
               keep_first: bool = False) -> np.ndarray:
    """Root poses [T, 4, 4] moved horizontally out of furniture the body walked into.

    A frame needs it when a shoulder or hip joint is inside a closed object
    (:meth:`~pets_usd.generate.scene_query.SceneQuery.enclosed`): no paw move undoes a body inside a
    wall block. The move is the nearest of :data:`CLEAR_RINGS` rings out to :data:`BODY_CLEAR_REACH`
    (:data:`CLEAR_DIRECTIONS` directions) at which the shoulders, hips and paws are all clear (else
    the shoulders and hips), along one direction for each stretch of frames that need it (of those
    that free its deepest frame soonest, the one most along the body's heading). Each frame takes the
    largest amount within :data:`BODY_CLEAR_FRAMES` of it, averaged over as many frames either side,
    so the move rises and falls over that many frames, the rings' steps do not jitter the body, and
    no frame gets less than it needs. ``keep_first``: frame 0 (a chained clip's seam) stays, and the move ramps in from it.
    """
    from scipy.ndimage import maximum_filter1d, uniform_filter1d

    legs = leg_chains(skeleton)
    body = [leg.upper for leg in legs]
    points = joint_world_positions(skeleton, so3, root)[:, body + [leg.paw for leg in legs]]  # [T, 8, 3]
    t = len(points)
    need = query.enclosed(points[:, : len(body)].reshape(-1, 3))[0].reshape(t, len(body)).any(1)
    if not need.any():
        return root
    dirs = _clear_directions()
    radii = BODY_CLEAR_REACH * skeleton.body_scale * np.arange(1, CLEAR_RINGS + 1) / CLEAR_RINGS
    idx = np.flatnonzero(need)
    tried = points[idx, None, None] + radii[None, :, None, None, None] * dirs[None, None, :, None]  # [N, R, D, 8, 3]
    inside = query.enclosed(tried.reshape(-1, 3))[0].reshape(tried.shape[:4])
    free = np.where((~inside).all(3).any((1, 2))[:, None, None], (~inside).all(3), (~inside[..., : len(body)]).all(3))
    # the ring [N, D] at which each direction first frees a frame (R: none within reach)
    ring = np.where(free.any(1), free.argmax(1), CLEAR_RINGS)
    k = BODY_CLEAR_FRAMES
    move = np.zeros((t, 3))
    # one direction per stretch of frames that need a move (stretches whose moves would overlap
    # are one), so the per-frame amounts can be widened and averaged without cutting any of
    # them: of those that free its deepest frame soonest, the one most along the body's heading there
    # (a move out of a wall should not undo the walk)
    runs = np.split(np.arange(len(idx)), np.flatnonzero(np.diff(idx) > 4 * k + 1) + 1)  # moves never overlap
    for run in runs:
        deepest = run[np.argmax(ring[run].min(1))]
        soonest = np.flatnonzero(ring[deepest] == ring[deepest].min())
        d = int(soonest[np.argmax(dirs[soonest] @ root[idx[deepest], :3, 2])])
        amount = np.zeros(t)
        amount[idx[run]] = radii[np.minimum(ring[run, d], CLEAR_RINGS - 1)]
        widened = maximum_filter1d(amount, size=2 * k + 1, mode="constant")
        move += uniform_filter1d(widened, size=2 * k + 1, mode="constant")[:, None] * dirs[d]
    if keep_first:
        move *= np.clip(np.arange(t) / k, 0.0, 1.0)[:, None]
    out = root.copy()
    out[:, :3, 3] += move
    return out


def clear_paws(root: np.ndarray, so3: np.ndarray, fps: float, skeleton: Skeleton, query: SceneQuery,
               blend_frames: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Articulation [T, J, 3] with paws that are inside furniture moved horizontally out of it, and which
    paws [T, 4] are inside furniture after it.

    The vertical clean-up (:func:`ground_root_heights`, :func:`plant_paws`) cannot undo a paw that goes
    sideways into the side of a chair leg or a bed; here each paw joint inside a closed object
    (:func:`pets_usd.generate.evaluate_scene.paws_inside`, the measure the scene evaluation uses) is
    moved to the nearest spot with room around it (:func:`_nearest_free`) no farther than its own
    length from its end joint (a paw is shifted by less than itself, never carried away), its leg
    re-solved by the project's leg IK with the paw's orientation kept. The shift rises and falls
    linearly over ``blend_frames`` frames either side of the frames that need it, so neither a swing
    nor a planted phase jumps.
    """
    from pets_usd.generate.evaluate_scene import paws_inside

    legs = leg_chains(skeleton)
    paw_idx = [leg.paw for leg in legs]
    end_idx = [leg.end for leg in legs]
    joints = joint_world_positions(skeleton, so3, root)
    paws = joints[:, paw_idx]  # [T, 4, 3]
    t, p = paws.shape[:2]
    inside = paws_inside(query, paws)
    if not inside.any():
        return so3, inside
    rest = skeleton.rest_positions
    reach = np.array([np.linalg.norm(rest[leg.paw] - rest[leg.end]) for leg in legs])
    ti, pi = np.nonzero(inside)
    shift = np.zeros((t, p, 3))
    shift[ti, pi] = _nearest_free(paws[ti, pi], reach[pi], lambda x: paws_inside(query, x))
    need = np.linalg.norm(shift, axis=-1) > 0
    if not need.any():
        return so3, inside
    # linear ramps either side of the frames that need a shift, each frame taking its nearest such frame's
    frames = np.arange(t)
    blended = np.zeros_like(shift)
    for k in range(p):
        idx = np.flatnonzero(need[:, k])
        if not len(idx):
            continue
        nearest = idx[np.abs(frames[:, None] - idx[None]).argmin(1)]
        w = np.clip(1.0 - np.abs(frames - nearest) / (blend_frames + 1), 0.0, 1.0)
        blended[:, k] = w[:, None] * shift[nearest, k]
    moved = np.flatnonzero(np.abs(blended).sum((1, 2)) > 0)
    world = root[moved, None] @ forward_kinematics(rest, skeleton.parents, so3[moved])  # [M, J, 4, 4]
    ends = world[:, end_idx]  # [M, 4, 4, 4]
    paw_rot = ends[..., :3, :3]  # the end joint's world orientation carries the paw
    ground = ends[..., :3, 3] - np.einsum("mkij,kj->mki", paw_rot, end_sole_offsets(skeleton, legs))
    out = np.array(so3, dtype=np.float64)
    solved = solve_legs(skeleton, legs, root[moved], so3[moved], ground + blended[moved], paw_rot)
    for k, leg in enumerate(legs):  # a leg not shifted in a frame keeps its joints exactly
        rows = moved[np.abs(blended[moved, k]).sum(1) > 0]
        chain = [leg.upper, leg.middle, leg.end]  # the paw joint's own turn is kept: so is the paw's orientation
        out[np.ix_(rows, chain)] = solved[np.ix_(np.searchsorted(moved, rows), chain)]
    after = inside.copy()
    after[moved] = paws_inside(query, joint_world_positions(skeleton, out[moved], root[moved])[:, paw_idx])
    return out, after
