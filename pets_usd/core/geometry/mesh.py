"""Polygon-mesh helpers shared by the USD readers and the renderer."""

from __future__ import annotations

import numpy as np


def fan_triangulate(counts: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Fan-triangulate polygons (USD faceVertexCounts / faceVertexIndices) -> int64 [F, 3].

    Vectorised per polygon size: triangles come grouped by polygon size (smallest first), then
    by fan position, polygons in order within a group.

    Example:
        >>> fan_triangulate(np.array([4, 3]), np.array([0, 1, 2, 3, 4, 5, 6])).tolist()
        [[4, 5, 6], [0, 1, 2], [0, 2, 3]]
    """
    counts = np.asarray(counts, dtype=np.int64)
    indices = np.asarray(indices, dtype=np.int64)
    if len(counts) and (counts == 3).all():
        return indices.reshape(-1, 3)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    tris = []
    for n in np.unique(counts[counts >= 3]):
        sel = starts[counts == n]
        for k in range(1, n - 1):
            tris.append(np.stack([indices[sel], indices[sel + k], indices[sel + k + 1]], 1))
    return np.concatenate(tris) if tris else np.zeros((0, 3), dtype=np.int64)


def vertex_normals(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Area-weighted smooth normals [N, 3] of points [N, 3] over triangles [F, 3] (+Y where undefined)."""
    p0, p1, p2 = (points[triangles[:, i]] for i in range(3))
    fn = np.cross(p1 - p0, p2 - p0)
    idx = triangles.reshape(-1)
    rep = np.repeat(fn, 3, axis=0)
    n = np.stack([np.bincount(idx, weights=rep[:, k], minlength=len(points)) for k in range(3)], axis=1)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.where(length > 1e-20, n / np.maximum(length, 1e-30), np.array([0.0, 1.0, 0.0]))
