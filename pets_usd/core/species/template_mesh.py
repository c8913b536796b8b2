"""The default cat mesh: an SDF built around the skeleton, meshed at level 0.

The SDF is a smooth union of tapered capsules and spheres placed on the
skeleton's bones (torso, neck, head, muzzle, ears, legs, paws, tail), cut at
the ground plane, and meshed by marching cubes (scikit-image) into a
watertight surface. UVs are a cylindrical projection about the body axis, so
coat patterns (stripes along the back) follow the body.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pets_usd.core.species.bones import CAT_BONE_RADII
from pets_usd.core.species.quad import Skeleton


@dataclass(frozen=True)
class TriMesh:
    """A triangle mesh.

    Attributes:
        points: float64 [V, 3].
        faces: int32 [F, 3], counter-clockwise seen from outside (right-handed).
        normals: float32 [V, 3] unit outward vertex normals.
        uvs: float32 [V, 2] texture coordinates in [0, 1].
    """

    points: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray


@dataclass(frozen=True)
class CatShapeConfig:
    """Shape of the default cat mesh; checked on construction.

    Attributes:
        voxel: marching-cubes voxel size in metres (sets the vertex count; positive).
        blend: smooth-union radius (metres) between body parts (positive).
        limb_blend: smooth-union radius for the legs and tail (positive).

    Raises:
        ConfigError: a field that is not a positive number (the error names the field).
    """

    voxel: float = 0.005
    blend: float = 0.03
    limb_blend: float = 0.012

    def __post_init__(self) -> None:
        from pets_usd.core.config import check_positive

        for name in ("voxel", "blend", "limb_blend"):
            check_positive(name, getattr(self, name))


def _tapered_capsule(p: np.ndarray, a: np.ndarray, b: np.ndarray, ra: float, rb: float) -> np.ndarray:
    ba = b - a
    t = np.clip(((p - a) @ ba) / max(ba @ ba, 1e-12), 0.0, 1.0)
    closest = a + t[:, None] * ba
    return np.linalg.norm(p - closest, axis=1) - (ra + (rb - ra) * t)


def _ellipsoid(p: np.ndarray, c: np.ndarray, radii: np.ndarray) -> np.ndarray:
    q = (p - c) / radii
    k = np.linalg.norm(q, axis=1)
    return (k - 1.0) * radii.min()


def _smooth_union(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    h = np.clip(0.5 + 0.5 * (b - a) / k, 0.0, 1.0)
    return b * (1 - h) + a * h - k * h * (1 - h)


def cat_sdf(points: np.ndarray, skeleton: Skeleton, config: CatShapeConfig = CatShapeConfig()) -> np.ndarray:
    """Signed distance (approximate, negative inside) [N] of the cat at ``points`` [N, 3]."""
    s = skeleton.body_scale
    j = {n: skeleton.rest_positions[i] for i, n in enumerate(skeleton.names)}
    r = {n: v * s for n, v in CAT_BONE_RADII.items()}
    tail_dir = j["tail5"] - j["tail4"]
    head = j["spine4"]
    fwd = np.array([0.0, 0.0, 1.0])
    up = np.array([0.0, 1.0, 0.0])

    rump = np.array([0.0, j["spine1"][1] - 0.01 * s, j["tail1"][2] + 0.05 * s])
    chest = np.array([0.0, j["spine3"][1] - 0.015 * s, j["spine3"][2] + 0.005 * s])
    body = _ellipsoid(points, 0.5 * (rump + chest), np.array([0.075, 0.085, 0.5 * (chest[2] - rump[2]) + 0.06]) * [s, s, 1])
    body = _smooth_union(body, _ellipsoid(points, rump, np.array([0.07, 0.075, 0.07]) * s), config.blend)
    body = _smooth_union(body, _ellipsoid(points, chest, np.array([0.068, 0.08, 0.07]) * s), config.blend)
    body = _smooth_union(body, _tapered_capsule(points, j["spine3"] + up * 0.0, head - fwd * 0.01 * s, 0.045 * s, 0.036 * s), config.blend)
    skull = _ellipsoid(points, head + up * 0.005 * s, np.array([0.05, 0.045, 0.048]) * s)
    muzzle = _ellipsoid(points, head + fwd * 0.045 * s - up * 0.014 * s, np.array([0.028, 0.022, 0.024]) * s)
    head_sdf = _smooth_union(skull, muzzle, 0.015 * s)
    for side in (1.0, -1.0):
        base = head + np.array([side * 0.028, 0.03, -0.005]) * s
        tip = head + np.array([side * 0.036, 0.075, -0.012]) * s
        head_sdf = _smooth_union(head_sdf, _tapered_capsule(points, base, tip, 0.019 * s, 0.003 * s), 0.008 * s)
    sdf = _smooth_union(body, head_sdf, 0.02 * s)

    legs = None
    for chain in (("L_shoulder", "L_elbow", "L_wrist", "L_hand"), ("R_shoulder", "R_elbow", "R_wrist", "R_hand"),
                  ("L_hip", "L_knee", "L_ankle", "L_foot"), ("R_hip", "R_knee", "R_ankle", "R_foot")):
        leg = None
        for a, b in zip(chain[:-1], chain[1:]):
            seg = _tapered_capsule(points, j[a], j[b], r[a], r[b])
            leg = seg if leg is None else _smooth_union(leg, seg, config.limb_blend * s)
        paw_r = r[chain[-1]]
        paw_a = j[chain[-1]] * [1, 0, 1] + up * paw_r
        paw = _tapered_capsule(points, paw_a, paw_a + fwd * 0.022 * s, paw_r, paw_r * 0.95)
        paw = _smooth_union(paw, _tapered_capsule(points, j[chain[-1]], paw_a, r[chain[-1]] * 0.9, paw_r), config.limb_blend * s)
        leg = _smooth_union(leg, paw, config.limb_blend * s)
        legs = leg if legs is None else np.minimum(legs, leg)
    sdf = _smooth_union(sdf, legs, config.blend)

    tail_pts = [j["tail1"] - (j["tail2"] - j["tail1"]) * 0.5] + [j[f"tail{i}"] for i in range(1, 6)] + [j["tail5"] + tail_dir * 0.9]
    tail_r = [r["tail1"] * 1.2] + [r[f"tail{i}"] for i in range(1, 6)] + [r["tail5"] * 0.6]
    tail = None
    for a, b, ra, rb in zip(tail_pts[:-1], tail_pts[1:], tail_r[:-1], tail_r[1:]):
        seg = _tapered_capsule(points, a, b, ra, rb)
        tail = seg if tail is None else _smooth_union(tail, seg, 0.006 * s)
    sdf = _smooth_union(sdf, tail, 0.02 * s)
    return np.maximum(sdf, -points[:, 1])  # nothing below the ground plane


def cylindrical_uvs(points: np.ndarray, skeleton: Skeleton) -> np.ndarray:
    """UVs [V, 2]: u around the body's long axis (u = 0/1 along the spine, 0.5 under the belly), v from tail tip to nose."""
    axis_y = skeleton.rest_positions[[0, 1, 2], 1].mean()
    u = (np.arctan2(points[:, 0], points[:, 1] - axis_y) / (2 * np.pi)) % 1.0
    z = points[:, 2]
    v = (z - z.min()) / max(z.max() - z.min(), 1e-9)
    return np.stack([u, v], axis=1).astype(np.float32)


def build_cat_mesh(skeleton: Skeleton, config: CatShapeConfig = CatShapeConfig()) -> TriMesh:
    """Mesh the cat SDF with marching cubes at level 0.

    The vertex count goes as ``1 / voxel**2``: the default 5 mm voxel gives about 19k
    vertices (the default cat), a 2 cm voxel about a sixteenth of that.

    Example:
        >>> import numpy as np
        >>> from pets_usd.core.species.quad import quad_skeleton
        >>> m = build_cat_mesh(quad_skeleton(), CatShapeConfig(voxel=0.02))   # coarse: fast
        >>> 500 <= len(m.points) <= 3_000, m.faces.shape[1]
        (True, 3)
        >>> bool(np.allclose(np.linalg.norm(m.normals, axis=1), 1.0, atol=1e-4))
        True
    """
    from skimage.measure import marching_cubes

    s = skeleton.body_scale
    lo = skeleton.rest_positions.min(0) - np.array([0.12, 0.0, 0.2]) * s
    hi = skeleton.rest_positions.max(0) + np.array([0.12, 0.15, 0.12]) * s
    lo[1] = -2 * config.voxel
    axes = [np.arange(lo[k], hi[k] + config.voxel, config.voxel) for k in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    values = cat_sdf(grid, skeleton, config).reshape(len(axes[0]), len(axes[1]), len(axes[2]))
    verts, faces, normals, _ = marching_cubes(values, level=0.0, spacing=(config.voxel,) * 3, allow_degenerate=False)
    verts = verts + lo
    faces = faces.astype(np.int32)
    # skimage's normals follow the gradient (inside -> outside is +); keep them outward.
    normals = -normals if np.mean(np.einsum("ij,ij->i", normals, verts - verts.mean(0))) < 0 else normals
    normals = (normals / np.linalg.norm(normals, axis=1, keepdims=True)).astype(np.float32)
    return TriMesh(verts.astype(np.float64), faces, normals, cylindrical_uvs(verts, skeleton))
