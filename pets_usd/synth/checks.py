"""Physical checks of a clip with the real DQS-skinned template mesh.

Used by the clip generator to reject segments that break the rules, and by the tests:
paws on their support surface during stance, no vertex inside furniture, walls or floor,
cat-like speeds and accelerations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pets_usd.core.kinematics.skinning import pose_points


@dataclass(frozen=True)
class SkinProbe:
    """A subset of template vertices to skin for checks, and which leg each sole vertex belongs to.

    Attributes:
        ids: int [M] vertex ids.
        leg_of: int [M] leg 0..3 (LF, RF, LH, RH) of sole vertices, -1 for others.
    """

    ids: np.ndarray
    leg_of: np.ndarray


def make_probe(template, legs, stride: int = 1, paw_stride: int = 1) -> SkinProbe:
    """Every ``stride``-th vertex plus every ``paw_stride``-th paw vertex (dominated by a leg's end or paw joint)."""
    dom = template.dominant_joint()
    leg_of = np.full(template.num_vertices, -1)
    for k, leg in enumerate(legs):
        leg_of[np.isin(dom, (leg.end, leg.paw))] = k
    keep = np.zeros(template.num_vertices, dtype=bool)
    keep[::stride] = True
    paws = np.flatnonzero(leg_of >= 0)
    keep[paws[::paw_stride]] = True
    keep[paws[np.argsort(template.points[paws, 1])[:64]]] = True  # the soles always
    ids = np.flatnonzero(keep)
    return SkinProbe(ids, leg_of[ids])


def skin(template, motion, probe: SkinProbe | None = None, method: str = "dqs", chunk: int = 64) -> np.ndarray:
    """World vertex positions [T, M, 3] of the (probed) template mesh over the motion."""
    ids = np.arange(template.num_vertices) if probe is None else probe.ids
    out = []
    for s in range(0, motion.num_frames, chunk):
        out.append(
            pose_points(
                template.skeleton,
                template.points[ids],
                template.joint_indices[ids],
                template.joint_weights[ids],
                motion.so3[s : s + chunk],
                motion.root[s : s + chunk],
                method,
            )
        )
    return np.concatenate(out)


def sole_heights(verts: np.ndarray, probe: SkinProbe) -> np.ndarray:
    """Lowest y [T, 4] of each leg's paw vertices."""
    out = np.empty((len(verts), 4))
    for k in range(4):
        out[:, k] = verts[:, probe.leg_of == k, 1].min(-1)
    return out


def stance_error(verts: np.ndarray, probe: SkinProbe, contact: np.ndarray, support: np.ndarray) -> float:
    """Largest |lowest paw vertex - support height| over stance paws (metres); 0 if none."""
    soles = sole_heights(verts, probe)
    mask = contact & np.isfinite(support)[:, None]
    if not mask.any():
        return 0.0
    return float(np.abs(soles - support[:, None])[mask].max())


def penetration_depth(verts: np.ndarray, boxes) -> np.ndarray:
    """Per frame [T]: the deepest any vertex reaches inside any (possibly turned) box (metres, 0 if none)."""
    depth = np.zeros(verts.shape[0])
    fmin, fmax = verts.min(1), verts.max(1)  # [T, 3] per-frame bounds, to skip far boxes
    for _, b in boxes:
        lo, hi = np.asarray(b.lo), np.asarray(b.hi)
        ab = b.aabb() if getattr(b, "yaw", 0.0) != 0.0 or tuple(getattr(b, "pivot", (0.0, 0.0))) != (0.0, 0.0) else b
        frames = np.flatnonzero(((fmax > np.asarray(ab.lo)) & (fmin < np.asarray(ab.hi))).all(-1))
        if len(frames) == 0:
            continue
        v = verts[frames]  # [t, M, 3]
        if ab is not b:  # a turned box: the vertices in its own frame
            v = v.copy()
            v[..., [0, 2]] = b.to_local(v[..., [0, 2]])
        m = ((v > lo) & (v < hi)).all(-1)  # [t, M] strictly inside
        if not m.any():
            continue
        t_idx, v_idx = np.nonzero(m)
        p = v[t_idx, v_idx]
        inside = np.minimum(p - lo, hi - p).min(-1)
        np.maximum.at(depth, frames[t_idx], inside)
    return depth


def root_kinematics(motion) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal root speed [T-1] (m/s) and acceleration magnitude [T-2] (m/s^2) by finite differences."""
    p = motion.root_translation
    v = np.diff(p, axis=0) * motion.fps
    a = np.diff(v, axis=0) * motion.fps
    return np.linalg.norm(v[:, [0, 2]], axis=-1), np.linalg.norm(a, axis=-1)
