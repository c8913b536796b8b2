"""Gaussian bones and skinning weights (BANMo / the paper, Sec. 3.1).

Each joint owns one Gaussian bone along its link to its primary child: the
centre is the link's midpoint, the orientation maps the bone's local +Z onto
the link, and the scale is (radius, radius, half length). Skinning weights are
``W = softmax(-d_sigma(x)^2 / temperature [+ residual])`` over joints, where
``d_sigma`` is the Mahalanobis distance to each bone, sparsified to the top
``k`` influences and renormalised.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pets_usd.core.species.quad import Skeleton

# Primary child of each quad joint that has several children (spine3 -> the neck).
_PRIMARY_CHILD = {"spine3": "spine4"}

# Bone radii of a cat, metres, by joint leaf name (also the template mesh's limb radii).
CAT_BONE_RADII: dict[str, float] = {
    "spine1": 0.066, "spine2": 0.07, "spine3": 0.066, "spine4": 0.05,
    "L_shoulder": 0.03, "L_elbow": 0.021, "L_wrist": 0.016, "L_hand": 0.017,
    "R_shoulder": 0.03, "R_elbow": 0.021, "R_wrist": 0.016, "R_hand": 0.017,
    "tail1": 0.02, "tail2": 0.017, "tail3": 0.015, "tail4": 0.013, "tail5": 0.011,
    "L_hip": 0.042, "L_knee": 0.022, "L_ankle": 0.016, "L_foot": 0.017,
    "R_hip": 0.042, "R_knee": 0.022, "R_ankle": 0.016, "R_foot": 0.017,
}


@dataclass(frozen=True)
class GaussianBones:
    """Per-joint Gaussian bones.

    Attributes:
        centers: [J, 3] bone centres.
        rotations: [J, 3, 3] bone orientations (local +Z along the bone).
        scales: [J, 3] standard deviations along the bone's local axes.
    """

    centers: np.ndarray
    rotations: np.ndarray
    scales: np.ndarray

    def mahalanobis_squared(self, points: np.ndarray) -> np.ndarray:
        """Squared Mahalanobis distance [V, J] from points [V, 3] to every bone."""
        local = np.einsum("jba,vjb->vja", self.rotations, points[:, None, :] - self.centers[None])
        return ((local / self.scales[None]) ** 2).sum(-1)


def _frame_along(direction: np.ndarray) -> np.ndarray:
    z = direction / max(np.linalg.norm(direction), 1e-12)
    helper = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def bone_segments(skeleton: Skeleton) -> tuple[np.ndarray, np.ndarray]:
    """Start and end points [J, 3] of each joint's bone.

    A joint's bone runs to its primary child (or the mean of its children). A
    leaf's bone continues its parent link by half its length, except paws,
    whose bone points forward along the ground. The first spine joint's bone
    also reaches back over the pelvis to the tail base, since the quad skeleton
    has no separate pelvis joint.
    """
    rest = skeleton.rest_positions
    names = skeleton.names
    starts = rest.copy()
    ends = np.empty_like(rest)
    for i, name in enumerate(names):
        kids = skeleton.children(i)
        if name in _PRIMARY_CHILD and _PRIMARY_CHILD[name] in names:
            ends[i] = rest[names.index(_PRIMARY_CHILD[name])]
        elif kids:
            ends[i] = rest[kids].mean(0)
        elif i in skeleton.paw_joints:
            length = max(skeleton.bone_lengths()[i], 1e-6)
            ends[i] = rest[i] + np.array([0.0, 0.0, 0.6 * length])
        else:
            parent = skeleton.parents[i]
            link = rest[i] - (rest[parent] if parent >= 0 else 0)
            ends[i] = rest[i] + 0.5 * link
    if "spine1" in names and "tail1" in names:
        s1 = names.index("spine1")
        starts[s1] = rest[names.index("tail1")] * [1, 0, 1] + rest[s1] * [0, 1, 0]
    return starts, ends


def gaussian_bones(skeleton: Skeleton, radii: np.ndarray | None = None) -> GaussianBones:
    """Gaussian bones of a skeleton.

    Args:
        skeleton: the skeleton, rest pose.
        radii: [J] radial scale per bone; default: the cat's radii scaled by body length
            (for quad skeletons), else 0.15 x each bone's length.
    """
    starts, ends = bone_segments(skeleton)
    if radii is None:
        if all(n in CAT_BONE_RADII for n in skeleton.names):
            scale = skeleton.body_scale
            radii = np.array([CAT_BONE_RADII[n] for n in skeleton.names]) * scale
        else:
            radii = np.maximum(0.15 * np.linalg.norm(ends - starts, axis=1), 1e-3)
    radii = np.asarray(radii, dtype=np.float64)
    half = 0.5 * np.linalg.norm(ends - starts, axis=1)
    centers = 0.5 * (starts + ends)
    rotations = np.stack([_frame_along(e - s) for s, e in zip(starts, ends)])
    scales = np.stack([radii, radii, np.maximum(half, radii)], axis=1)
    return GaussianBones(centers, rotations, scales)


def skinning_weights(
    points: np.ndarray,
    bones: GaussianBones,
    temperature: float = 1.0,
    top_k: int = 4,
    residual: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Sparse skinning weights from Gaussian bones.

    Args:
        points: [V, 3] rest vertices.
        bones: the Gaussian bones.
        temperature: softmax temperature on the squared Mahalanobis distance.
        top_k: influences kept per vertex.
        residual: optional [V, J] logits added before the softmax (the paper's MLP_W term).

    Returns:
        ``(indices int32 [V, k], weights float32 [V, k])``, weights sorted descending, rows summing to 1.

    Example:
        >>> from pets_usd.core.species.quad import quad_skeleton
        >>> s = quad_skeleton()
        >>> idx, w = skinning_weights(s.rest_positions[[7]] + [0, -0.005, 0], gaussian_bones(s))
        >>> s.names[idx[0, 0]], bool(abs(w.sum() - 1) < 1e-6)
        ('L_hand', True)
    """
    logits = -bones.mahalanobis_squared(np.asarray(points, dtype=np.float64)) / temperature
    if residual is not None:
        logits = logits + residual
    k = min(top_k, logits.shape[1])
    idx = np.argsort(-logits, axis=1, kind="stable")[:, :k]
    top = np.take_along_axis(logits, idx, axis=1)
    w = np.exp(top - top[:, :1])
    w /= w.sum(1, keepdims=True)
    return idx.astype(np.int32), w.astype(np.float32)
