"""Triangles binned into square x/z cells: a face is listed in every cell its x/z bounds overlap.

Shared by the scene's tiled ray structures (:mod:`pets_usd.generate.scene_query`) and the
conditions' nearest-face search (:mod:`pets_usd.data.conditions`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["bin_faces", "cells_in_box"]


def bin_faces(points: np.ndarray, faces: np.ndarray, size: float | None = None, per_cell: int = 50_000,
              min_size: float = 1.0) -> dict:
    """Bin ``faces`` [F, 3] of ``points`` [V, 3] into x/z cells.

    Args:
        size: the cell size; None: about ``per_cell`` faces a cell on average, at least ``min_size``.

    Returns:
        dict of ``origin`` [2] (x, z of the grid's corner), ``size`` (0-d), ``shape`` [2] (cells along
        x and z), ``face_ids`` and ``ptr``: cell ``t = ix * shape[1] + iz`` holds the faces
        ``face_ids[ptr[t]:ptr[t + 1]]`` (ascending).
    """
    tri_xz = points[faces][:, :, [0, 2]]
    lo, hi = tri_xz.min(1), tri_xz.max(1)
    origin = lo.min(0)
    if size is None:
        extent = np.maximum(hi.max(0) - origin, 1e-6)
        size = max(min_size, float(np.sqrt(extent[0] * extent[1] * per_cell / max(len(faces), 1))))
    i0 = np.floor((lo - origin) / size).astype(np.int64)
    i1 = np.floor((hi - origin) / size).astype(np.int64)
    shape = i1.max(0) + 1
    span = i1 - i0 + 1
    count = span[:, 0] * span[:, 1]
    face = np.repeat(np.arange(len(faces)), count)
    local = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    tile = (i0[face, 0] + local % span[face, 0]) * shape[1] + (i0[face, 1] + local // span[face, 0])
    order = np.argsort(tile, kind="stable")
    ptr = np.searchsorted(tile[order], np.arange(shape[0] * shape[1] + 1))
    return {"origin": origin, "size": np.float64(size), "shape": shape, "face_ids": face[order], "ptr": ptr}


def cells_in_box(grid: dict, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Cell indices overlapping the x/z box ``lo``..``hi`` [2] (clipped to the grid)."""
    size, shape = float(grid["size"]), np.asarray(grid["shape"])
    a = np.clip(np.floor((lo - grid["origin"]) / size).astype(np.int64), 0, shape - 1)
    b = np.clip(np.floor((hi - grid["origin"]) / size).astype(np.int64), 0, shape - 1)
    gx, gz = np.meshgrid(np.arange(a[0], b[0] + 1), np.arange(a[1], b[1] + 1), indexing="ij")
    return (gx * shape[1] + gz).ravel()
