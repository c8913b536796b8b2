"""Analytic two-bone leg IK on any quad skeleton (through the foundation's FK).

Each leg is a chain ``upper -> middle -> end -> paw`` (shoulder, elbow, wrist, hand for
the forelegs; hip, knee, ankle, foot for the hind legs). Given where each paw should be
(its *ground point*: the point under the end joint on the sole, and the paw's world
orientation), the upper and middle joints are solved in closed form (law of cosines with
a pole direction: elbows bend backwards, knees forwards) and the end joint is turned so
the paw has exactly the requested orientation. A flat paw on a surface therefore has its
sole exactly on that surface whenever the target is within reach.

The solve is total: a target out of reach leaves the leg at :data:`MAX_EXTENSION` of its
length pointing at it, one too close folds the leg to its tightest bend pointing at it, a
pole parallel to the leg falls back to the body's down axis, and zero-length bones (or a
whole zero-length leg) keep their parent's orientation. Finite inputs give finite
rotations for any quad skeleton, including rest poses with raised, crossed, stretched or
folded legs (a raised rest paw stands on the sole height of its standing partner, see
:func:`paw_sole_heights`).

Example:
    >>> import numpy as np
    >>> from pets_usd.core.species.quad import quad_skeleton
    >>> sk = quad_skeleton()
    >>> legs = leg_chains(sk)
    >>> root = np.eye(4)[None].copy()
    >>> feet = rest_ground_points(sk, legs)[None]           # [1, 4, 3]
    >>> root[0, 1, 3] = -0.04  # crouch 4 cm: the legs fold to keep the paws on y = 0
    >>> so3 = solve_legs(sk, legs, root, np.zeros((1, 25, 3)), feet, np.eye(3)[None, None].repeat(4, 1))
    >>> from pets_usd.core.kinematics.skinning import joint_world_positions
    >>> wrist = joint_world_positions(sk, so3, root)[0, legs[0].end]
    >>> bool(np.allclose(wrist, feet[0, 0] + [0, sk.rest_positions[legs[0].end, 1], 0]))
    True
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from pets_usd.core.geometry.rotations import matrix_to_axis_angle
from pets_usd.core.kinematics.skinning import forward_kinematics

# Metres the template cat's body is lowered while standing (legs slightly bent). Other bodies
# stand at the template's leg extension (:func:`standing_pose`), which scales it by their legs.
STAND_CROUCH = 0.025
# Metres the template cat's body is lowered below that when lying (a loaf, legs folded).
LIE_LOWERING = 0.085
# Order of the four legs everywhere: left fore, right fore, left hind, right hind.
LEG_NAMES = ("LF", "RF", "LH", "RH")
_CHAINS = {
    "LF": ("L_shoulder", "L_elbow", "L_wrist", "L_hand"),
    "RF": ("R_shoulder", "R_elbow", "R_wrist", "R_hand"),
    "LH": ("L_hip", "L_knee", "L_ankle", "L_foot"),
    "RH": ("R_hip", "R_knee", "R_ankle", "R_foot"),
}
# The solved leg spans at most this share of its length (a straight leg has no bend plane) ...
MAX_EXTENSION = 0.9995
# ... and at least this share (folded tighter, the elbow or knee would pass the shoulder or hip).
MIN_EXTENSION = 0.12
# Lengths below this share of the leg count as zero (a bone has no direction, a leg no reach).
_DEGENERATE = 1e-9
# A standing leg reaches its ground point no further out than this angle from the vertical.
MAX_STANCE_ANGLE = np.radians(60.0)


@dataclass(frozen=True)
class LegChain:
    """Joint indices of one leg and its bend direction (+1: middle joint bends forward)."""

    name: str
    upper: int
    middle: int
    end: int
    paw: int
    bend: float


def leg_chains(skeleton) -> tuple[LegChain, ...]:
    """The four leg chains of a quad skeleton, in :data:`LEG_NAMES` order."""
    out = []
    for name in LEG_NAMES:
        idx = [skeleton.names.index(j) for j in _CHAINS[name]]
        out.append(LegChain(name, *idx, bend=-1.0 if name.endswith("F") else 1.0))
    return tuple(out)


def chain_lengths(skeleton, legs) -> np.ndarray:
    """Upper and middle bone lengths [4, 2] of each leg (upper -> middle, middle -> end)."""
    rest = skeleton.rest_positions
    return np.array([[np.linalg.norm(rest[leg.middle] - rest[leg.upper]), np.linalg.norm(rest[leg.end] - rest[leg.middle])]
                     for leg in legs])


def raised_paws(skeleton, legs) -> np.ndarray:
    """bool [4]: legs whose rest paw is off the ground the rest pose stands on.

    A paw is raised when its lowest joint (end or paw) is more than half its paw link above the
    lowest paw joint of the skeleton: a standing paw's joint sits within its own paw (the template's
    hind paws stand 13 mm above its fore paws, under half their 34 mm link).
    """
    rest = skeleton.rest_positions
    lowest = min(rest[leg.paw, 1] for leg in legs)
    return np.array([min(rest[leg.end, 1], rest[leg.paw, 1]) - lowest > 0.5 * np.linalg.norm(rest[leg.paw] - rest[leg.end])
                     for leg in legs])


def paw_sole_heights(skeleton, legs=None) -> np.ndarray:
    """Height [4] of each paw joint above its sole when the paw stands flat in its rest orientation.

    A standing rest paw's is its rest height (the rest mesh stands on y = 0); a raised one takes
    its partner's (left/right) where that stands, else the lowest standing paw's.
    """
    legs = leg_chains(skeleton) if legs is None else legs
    rest = skeleton.rest_positions
    heights = np.array([rest[leg.paw, 1] for leg in legs])
    raised = raised_paws(skeleton, legs)
    if raised.all():
        return np.full(len(legs), heights.min())
    out = heights.copy()
    for k in np.flatnonzero(raised):
        partner = k ^ 1  # LF <-> RF, LH <-> RH
        out[k] = heights[partner] if not raised[partner] else heights[~raised].min()
    return out


def end_sole_offsets(skeleton, legs) -> np.ndarray:
    """Offset [4, 3] from each leg's ground point to its end joint, paw flat in its rest orientation."""
    rest = skeleton.rest_positions
    sole = paw_sole_heights(skeleton, legs)
    # rest end height plus the paw's lift (exactly zero for a standing rest paw)
    return np.array([[0.0, rest[leg.end, 1] + (sole[k] - rest[leg.paw, 1]), 0.0] for k, leg in enumerate(legs)])


def rest_ground_points(skeleton, legs) -> np.ndarray:
    """Ground points [4, 3] of the legs in the rest pose: under each end joint, on y = 0."""
    pts = np.array([skeleton.rest_positions[leg.end] for leg in legs], dtype=np.float64)
    pts[:, 1] = 0.0
    return pts


@lru_cache(maxsize=1)
def _template_stand_extension() -> tuple[float, ...]:
    """Each template leg's span / length when standing: rest ground points, body lowered by STAND_CROUCH."""
    from pets_usd.core.species.quad import quad_skeleton

    sk = quad_skeleton()
    legs = leg_chains(sk)
    ends = rest_ground_points(sk, legs) + end_sole_offsets(sk, legs)
    uppers = sk.rest_positions[[leg.upper for leg in legs]] - [0.0, STAND_CROUCH, 0.0]
    return tuple(np.linalg.norm(uppers - ends, axis=1) / chain_lengths(sk, legs).sum(1))


def standing_pose(skeleton, start_pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where a pet stands at ``start_pose`` (support surface at its height): root [4, 4], ground points [4, 3].

    The paws stand under the rest pose's wrists and ankles (brought in to
    :data:`MAX_STANCE_ANGLE` from under the shoulder or hip where the rest leg reaches further),
    and the body is lowered until no leg spans more of its length than the same template leg
    standing with :data:`STAND_CROUCH`: the template's crouch for the template, that crouch
    scaled by the legs for a scaled or longer-legged cat, lower for a rest pose in mid-stride or
    stretching, and whatever the standing legs allow for a sitting one.
    """
    legs = leg_chains(skeleton)
    rest = skeleton.rest_positions
    length = chain_lengths(skeleton, legs).sum(1)
    span = np.asarray(_template_stand_extension()) * length
    ground = rest_ground_points(skeleton, legs)
    uppers = rest[[leg.upper for leg in legs]]
    reach = ground[:, [0, 2]] - uppers[:, [0, 2]]
    r = np.linalg.norm(reach, axis=1)
    r_max = span * np.sin(MAX_STANCE_ANGLE)
    pull = np.where(r > r_max, r_max / np.maximum(r, _DEGENERATE), 1.0)
    ground[:, [0, 2]] = uppers[:, [0, 2]] + reach * pull[:, None]
    r = np.minimum(r, r_max)
    ends_y = ground[:, 1] + end_sole_offsets(skeleton, legs)[:, 1]
    # root height (relative to the surface) at which each leg spans exactly `span`
    heights = ends_y + np.sqrt(np.maximum(span**2 - r**2, 0.0)) - uppers[:, 1]
    drop = float(np.min(heights))
    local = np.eye(4)
    local[1, 3] = drop
    root = start_pose @ local
    world_ground = ground @ start_pose[:3, :3].T + start_pose[:3, 3]
    return root, world_ground


def standing_start(skeleton, start_pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The corpus's standing pose at ``start_pose`` (root on the support surface): root [4, 4], so3 [J, 3].

    Clips in the training corpus start standing with the body lowered by the synth's standing
    crouch and the legs bent to keep the paws flat on the surface; starting the same way keeps
    generation inside the training distribution. The pet stands on its own legs
    (:func:`standing_pose`): its paws on the surface under its rest
    wrists and ankles, its body lowered by the template's crouch scaled by its own legs.
    """
    legs = leg_chains(skeleton)
    root, ground = standing_pose(skeleton, start_pose)
    paw_rot = np.repeat(start_pose[None, None, :3, :3], len(legs), 1)
    so3 = solve_legs(skeleton, legs, root[None], np.zeros((1, skeleton.num_joints, 3)), ground[None], paw_rot)
    return root, so3[0]


def _normalise(v: np.ndarray, fallback: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors [..., 3] along ``v`` (``fallback`` where ``v`` is ~0) and the lengths [..., 1]."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    ok = n > _DEGENERATE
    return np.where(ok, v / np.where(ok, n, 1.0), fallback), n


def _perpendicular(v: np.ndarray, axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Component of ``v`` [..., 3] perpendicular to unit ``axis`` [..., 3], and its length [..., 1]."""
    p = v - (v * axis).sum(-1, keepdims=True) * axis
    return p, np.linalg.norm(p, axis=-1, keepdims=True)


def _bone_frame(direction: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Right-handed frames [..., 3, 3]: columns the bone direction, normal x direction, the normal."""
    return np.stack([direction, np.cross(normal, direction), normal], axis=-1)


def _rest_frames(rest: np.ndarray, leg: LegChain) -> tuple[np.ndarray, np.ndarray]:
    """Rest frames [3, 3] of the upper and middle bones: the bone and the normal of its bend plane.

    The bend plane holds the bone and the body's forward axis (times the bend); where the bone
    runs along that axis its normal is the body's side axis (as for a bone just below it); a zero-length bone takes its
    partner bone's direction (the leg's down axis if both are zero).
    """
    pole = np.array([0.0, 0.0, leg.bend])
    down = np.array([0.0, -1.0, 0.0])
    b1 = rest[leg.middle] - rest[leg.upper]
    b2 = rest[leg.end] - rest[leg.middle]
    d2, _ = _normalise(b2, down)
    d1, _ = _normalise(b1, d2)
    d2, _ = _normalise(b2, d1)
    frames = []
    for d in (d1, d2):
        n = np.cross(d, pole)
        if np.linalg.norm(n) < 1e-6:  # the bone runs along the pole: the normal a bone just below it has
            n, _ = _perpendicular(np.array([-leg.bend, 0.0, 0.0]), d)
        frames.append(_bone_frame(d, n / np.linalg.norm(n)))
    return frames[0], frames[1]


def solve_legs(
    skeleton,
    legs,
    root: np.ndarray,
    so3: np.ndarray,
    ground_points: np.ndarray,
    paw_rotations: np.ndarray,
) -> np.ndarray:
    """Fill the leg joints of ``so3`` so each paw reaches its target (or as near as the leg allows).

    Args:
        skeleton: the pet's skeleton (canonical frame).
        legs: :func:`leg_chains` of it.
        root: float64 [T, 4, 4] root poses (canonical -> world).
        so3: float64 [T, J, 3] articulation; the spine, head and tail are kept, the legs replaced.
        ground_points: float64 [T, 4, 3] world position of each paw's ground point.
        paw_rotations: float64 [T, 4, 3, 3] world orientation of each paw (identity-yaw = flat).

    Returns:
        float64 [T, J, 3] articulation with the 4 x 4 leg joints solved. The end joint (wrist,
        ankle) lands on ``ground point + paw rotation @`` :func:`end_sole_offsets` when that is
        within :data:`MIN_EXTENSION` to :data:`MAX_EXTENSION` of the leg's length from the
        upper joint, else on the nearest point of that shell along the line towards it. A
        non-finite target (frame and leg) leaves that leg in its rest pose.
    """
    rest = skeleton.rest_positions
    parents = skeleton.parents
    so3 = np.array(so3, dtype=np.float64)
    for leg in legs:
        for j in (leg.upper, leg.middle, leg.end, leg.paw):
            so3[:, j] = 0.0
    glob = forward_kinematics(rest, parents, so3)  # [T, J, 4, 4] skeleton space
    world = root[:, None] @ glob  # [T, J, 4, 4]
    rot_root = root[:, :3, :3]
    forward = rot_root[:, :, 2]  # [T, 3]
    down = -rot_root[:, :, 1]
    offsets = end_sole_offsets(skeleton, legs)
    lengths = chain_lengths(skeleton, legs)
    for k, leg in enumerate(legs):
        p = parents[leg.upper]
        par = world[:, p] if p >= 0 else root  # [T, 4, 4]
        par_r = par[:, :3, :3]
        shoulder = world[:, leg.upper, :3, 3]  # legs zeroed: position independent of its own rotation
        l1, l2 = lengths[k]
        total = l1 + l2
        paw_rot = paw_rotations[:, k]
        target = ground_points[:, k] + paw_rot @ offsets[k]  # [T, 3]
        finite = np.isfinite(target).all(-1) & np.isfinite(paw_rot).all((-1, -2))
        if total <= _DEGENERATE * max(1.0, float(np.abs(rest).max())):  # no reach: only the paw turns
            r_end = np.swapaxes(par_r, -1, -2) @ np.where(finite[:, None, None], paw_rot, par_r)
            so3[:, leg.end] = matrix_to_axis_angle(r_end)
            continue
        rest_dir = par_r @ (rest[leg.end] - rest[leg.upper])  # the rest leg's line, the fallback direction
        rest_dir, _ = _normalise(rest_dir, down)
        target = np.where(finite[:, None], target, shoulder + rest_dir * np.linalg.norm(rest[leg.end] - rest[leg.upper]))
        ehat, dist = _normalise(target - shoulder, rest_dir)
        lo = min(max(abs(l1 - l2) + 1e-3 * total, MIN_EXTENSION * total), MAX_EXTENSION * total)
        dist = np.clip(dist, lo, MAX_EXTENSION * total)
        a = (l1**2 - l2**2 + dist**2) / (2 * dist)
        h = np.sqrt(np.maximum(l1**2 - a**2, 0.0))
        pole_perp, n_f = _perpendicular(leg.bend * forward, ehat)
        down_perp, n_d = _perpendicular(down, ehat)
        use_f = n_f > 1e-6  # else the leg points along the body's forward axis: bend towards down
        pole_perp = np.where(use_f, pole_perp / np.maximum(n_f, 1e-300), down_perp / np.maximum(n_d, 1e-300))
        normal = np.cross(ehat, pole_perp)  # unit: ehat and pole_perp are orthonormal
        knee = shoulder + ehat * a + pole_perp * h
        end = shoulder + ehat * dist
        upper_dir, _ = _normalise(knee - shoulder, ehat)
        middle_dir, _ = _normalise(end - knee, ehat)
        f1, f2 = _rest_frames(rest, leg)
        # the rest bend plane's normal is x-like (-bend * x for a leg hanging down); orient the
        # solved plane's normal alike so the bones do not twist half a turn
        g_upper = _bone_frame(upper_dir, normal) @ f1.T
        g_middle = _bone_frame(middle_dir, normal) @ f2.T
        r_upper = np.swapaxes(par_r, -1, -2) @ g_upper
        r_middle = np.swapaxes(g_upper, -1, -2) @ g_middle
        r_end = np.swapaxes(g_middle, -1, -2) @ np.where(finite[:, None, None], paw_rot, g_middle)
        so3[:, leg.upper] = matrix_to_axis_angle(r_upper)
        so3[:, leg.middle] = matrix_to_axis_angle(r_middle)
        so3[:, leg.end] = matrix_to_axis_angle(r_end)
    return so3
