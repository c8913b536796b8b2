"""Analytic two-bone leg IK on any quad skeleton (through the foundation's FK).

Each leg is a chain ``upper -> middle -> end -> paw`` (shoulder, elbow, wrist, hand for
the forelegs; hip, knee, ankle, foot for the hind legs). Given where each paw should be
(its *ground point*: the point under the end joint on the sole, and the paw's world
orientation), the upper and middle joints are solved in closed form (law of cosines with
a pole direction: elbows bend backwards, knees forwards) and the end joint is turned so
the paw has exactly the requested orientation. A flat paw on a surface therefore has its
sole exactly on that surface whenever the target is within reach.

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

import numpy as np

from pets_usd.core.geometry.rotations import matrix_to_axis_angle, rot6d_to_matrix
from pets_usd.core.kinematics.skinning import forward_kinematics

# Metres the template cat's body is lowered while standing (legs slightly bent); scale by
# ``Skeleton.body_scale``. The corpus stands this way and generation starts this way.
STAND_CROUCH = 0.025
# Order of the four legs everywhere: left fore, right fore, left hind, right hind.
LEG_NAMES = ("LF", "RF", "LH", "RH")
_CHAINS = {
    "LF": ("L_shoulder", "L_elbow", "L_wrist", "L_hand"),
    "RF": ("R_shoulder", "R_elbow", "R_wrist", "R_hand"),
    "LH": ("L_hip", "L_knee", "L_ankle", "L_foot"),
    "RH": ("R_hip", "R_knee", "R_ankle", "R_foot"),
}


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


def rest_ground_points(skeleton, legs) -> np.ndarray:
    """Ground points [4, 3] of the legs in the rest pose: under each end joint, on y = 0."""
    pts = np.array([skeleton.rest_positions[leg.end] for leg in legs], dtype=np.float64)
    pts[:, 1] = 0.0
    return pts


def _frame(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Orthonormal frames [..., 3, 3] whose first column is along ``a`` and second towards ``b``."""
    return rot6d_to_matrix(np.concatenate([a, b], -1))


def solve_legs(
    skeleton,
    legs,
    root: np.ndarray,
    so3: np.ndarray,
    ground_points: np.ndarray,
    paw_rotations: np.ndarray,
) -> np.ndarray:
    """Fill the leg joints of ``so3`` so each paw reaches its target.

    Args:
        skeleton: the template's skeleton (canonical frame).
        legs: :func:`leg_chains` of it.
        root: float64 [T, 4, 4] root poses (canonical -> world).
        so3: float64 [T, J, 3] articulation; the spine, head and tail are kept, the legs replaced.
        ground_points: float64 [T, 4, 3] world position of each paw's ground point.
        paw_rotations: float64 [T, 4, 3, 3] world orientation of each paw (identity-yaw = flat).

    Returns:
        float64 [T, J, 3] articulation with the 4 x 4 leg joints solved.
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
    for k, leg in enumerate(legs):
        p = parents[leg.upper]
        par = world[:, p] if p >= 0 else root  # [T, 4, 4]
        par_r = par[:, :3, :3]
        shoulder = world[:, leg.upper, :3, 3]  # legs zeroed: position independent of its own rotation
        b1 = rest[leg.middle] - rest[leg.upper]
        b2 = rest[leg.end] - rest[leg.middle]
        l1, l2 = np.linalg.norm(b1), np.linalg.norm(b2)
        end_offset = np.array([0.0, rest[leg.end, 1], 0.0])
        target = ground_points[:, k] + paw_rotations[:, k] @ end_offset  # [T, 3]
        d = target - shoulder
        dist = np.linalg.norm(d, axis=-1, keepdims=True)
        ehat = d / np.maximum(dist, 1e-9)
        dist = np.clip(dist, max(abs(l1 - l2) + 1e-3, 0.12 * (l1 + l2)), 0.9995 * (l1 + l2))
        a = (l1**2 - l2**2 + dist**2) / (2 * dist)
        h = np.sqrt(np.maximum(l1**2 - a**2, 0.0))
        pole = leg.bend * forward
        pole_perp = pole - (pole * ehat).sum(-1, keepdims=True) * ehat
        pole_perp /= np.maximum(np.linalg.norm(pole_perp, axis=-1, keepdims=True), 1e-9)
        knee = shoulder + ehat * a + pole_perp * h
        end = shoulder + ehat * dist
        rest_pole = np.broadcast_to(np.array([0.0, 0.0, leg.bend]), b1.shape)
        g_upper = _frame(knee - shoulder, pole) @ np.swapaxes(_frame(b1, rest_pole)[None], -1, -2)
        g_middle = _frame(end - knee, pole) @ np.swapaxes(_frame(b2, rest_pole)[None], -1, -2)
        r_upper = np.swapaxes(par_r, -1, -2) @ g_upper
        r_middle = np.swapaxes(g_upper, -1, -2) @ g_middle
        r_end = np.swapaxes(g_middle, -1, -2) @ paw_rotations[:, k]
        so3[:, leg.upper] = matrix_to_axis_angle(r_upper)
        so3[:, leg.middle] = matrix_to_axis_angle(r_middle)
        so3[:, leg.end] = matrix_to_axis_angle(r_end)
    return so3
