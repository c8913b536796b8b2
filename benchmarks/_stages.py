"""Synthetic large stages for benchmarks: a floor plus many furniture-like boxes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pxr import Usd, UsdGeom, Vt


def big_room(path: Path, triangles: int, seed: int = 0) -> Path:
    """A Y-up metre stage of about ``triangles`` triangles: a tessellated floor grid and boxes on it."""
    rng = np.random.default_rng(seed)
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, "Y")
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/Room").GetPrim())
    per_mesh = 20_000
    n_meshes = max(1, triangles // per_mesh)
    side = int(np.sqrt(per_mesh / 2))
    for m in range(n_meshes):
        x0, z0 = (m % 10) * 1.0 - 5, (m // 10) * 1.0 - 5
        gx, gz = np.meshgrid(np.linspace(x0, x0 + 1, side + 1), np.linspace(z0, z0 + 1, side + 1))
        h = 0.0 if m % 3 else 0.45 + 0.01 * rng.random()
        pts = np.stack([gx.ravel(), np.full(gx.size, h), gz.ravel()], 1)
        idx = np.arange(gx.size).reshape(side + 1, side + 1)
        a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
        faces = np.stack([np.stack([a, c, b], 1), np.stack([a, d, c], 1)], 1).reshape(-1, 3)
        mesh = UsdGeom.Mesh.Define(stage, f"/Room/Patch{m:04d}")
        mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(pts.astype(np.float32)))
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(faces), 3, dtype=np.int32)))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(faces.astype(np.int32).ravel()))
    stage.Save()
    return path
