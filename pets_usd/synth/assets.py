"""Real furniture assets in the procedural rooms: a triangle mesh with box proxies and a seat surface.

The asset is read with :func:`pets_usd.ingest.meshes.load_mesh_file` (Y-up, metres), centred
on the origin in x/z, stood on y = 0 and turned so that its back faces -Z like the
procedural pieces. Collision uses boxes derived from the mesh: the whole footprint up to the
seat, and above it one box per cell of a coarse grid where the mesh rises higher (arms,
back). The seat is the largest free block of cells around the middle.

The default asset is ``../shared/data/rooms/SheenChair.glb`` (Khronos sample, CC0) beside the
checkout; where it is absent the corpus is built without it (:func:`default_asset_paths`
logs why).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from pets_usd.synth.furniture import Box, Furniture, Surface

__all__ = ["RealAsset", "default_asset_paths", "load_asset", "asset_piece"]

log = logging.getLogger(__name__)

SHARED_CHAIR = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "rooms" / "SheenChair.glb"
_GRID = 6  # cells per side of the proxy grid
_ABOVE = 0.02  # metres above the seat a cell must rise to count as arm or back


@dataclass(frozen=True)
class RealAsset:
    """A real furniture mesh in its own frame with its collision proxies and seat.

    Attributes:
        name: file stem, e.g. ``"SheenChair"``.
        points: float64 [N, 3]; triangles: int64 [F, 3].
        parts: proxy boxes (own frame); seat: the seat surface (own frame).
        color: mean diffuse colour of its materials (linear RGB).
    """

    name: str
    points: np.ndarray
    triangles: np.ndarray
    parts: tuple[tuple[str, Box], ...]
    seat: Surface
    color: tuple[float, float, float]


def default_asset_paths() -> tuple[str, ...]:
    """The real assets found beside the checkout (the shared SheenChair), logging why one is skipped."""
    if SHARED_CHAIR.is_file():
        return (str(SHARED_CHAIR),)
    log.warning("real chair asset skipped: %s is absent (the corpus is built with procedural pieces only)", SHARED_CHAIR)
    return ()


@lru_cache(maxsize=8)
def load_asset(path: str) -> RealAsset:
    """Read a real furniture asset and derive its proxies (cached per process).

    Raises:
        InputError: the file cannot be read (from :func:`~pets_usd.ingest.meshes.load_mesh_file`).
    """
    from pets_usd.ingest.meshes import load_mesh_file

    meshes = load_mesh_file(path)
    pts, tris, cols, off = [], [], [], 0
    for m in meshes:
        pts.append(np.asarray(m.points, dtype=np.float64))
        tris.append(np.asarray(m.faces, dtype=np.int64) + off)
        off += len(m.points)
        if m.material is not None:
            cols.append((np.asarray(m.material.diffuse, dtype=np.float64), len(m.faces)))
    p = np.concatenate(pts)
    t = np.concatenate(tris)
    lo, hi = p.min(0), p.max(0)
    p = p - np.array([(lo[0] + hi[0]) / 2, lo[1], (lo[2] + hi[2]) / 2])
    seat_h, parts, seat = _proxies(p)
    # turn it so that the back (the tallest side) faces -Z
    tall = p[:, 1] > seat_h + 0.15
    if tall.any() and p[tall, 2].mean() > 0:
        p[:, [0, 2]] = -p[:, [0, 2]]
        seat_h, parts, seat = _proxies(p)
    color = (0.5, 0.4, 0.3)
    if cols:
        w = np.array([n for _, n in cols], dtype=np.float64)
        color = tuple(float(c) for c in np.clip((np.stack([c for c, _ in cols]) * w[:, None]).sum(0) / w.sum(), 0.02, 0.98))
    return RealAsset(Path(path).stem, p, t, tuple(parts), seat, color)


def _proxies(p: np.ndarray):
    """Seat height, proxy boxes and seat surface of a centred mesh ``p`` [N, 3]."""
    lo, hi = p.min(0), p.max(0)
    xs = np.linspace(lo[0], hi[0], _GRID + 1)
    zs = np.linspace(lo[2], hi[2], _GRID + 1)
    mid = (np.abs(p[:, 0]) < 0.15 * (hi[0] - lo[0])) & (np.abs(p[:, 2]) < 0.15 * (hi[2] - lo[2]))
    seat_h = float(p[mid, 1].max())
    ix = np.clip(np.searchsorted(xs, p[:, 0], side="right") - 1, 0, _GRID - 1)
    iz = np.clip(np.searchsorted(zs, p[:, 2], side="right") - 1, 0, _GRID - 1)
    top = np.full((_GRID, _GRID), -np.inf)
    np.maximum.at(top, (ix, iz), p[:, 1])
    parts = [("body", Box((float(lo[0]), 0.0, float(lo[2])), (float(hi[0]), seat_h, float(hi[2]))))]
    high = top > seat_h + _ABOVE
    for i, j in zip(*np.nonzero(high)):
        parts.append((f"upper{i}{j}", Box((float(xs[i]), seat_h, float(zs[j])), (float(xs[i + 1]), float(top[i, j]), float(zs[j + 1])))))
    # the seat: grow a block of free cells from the middle while it stays free
    a0 = a1 = b0 = b1 = _GRID // 2
    a0 -= 1
    b0 -= 1
    grown = True
    while grown:
        grown = False
        for da0, da1, db0, db1 in ((-1, 0, 0, 0), (0, 1, 0, 0), (0, 0, -1, 0), (0, 0, 0, 1)):
            n0, n1, m0, m1 = a0 + da0, a1 + da1, b0 + db0, b1 + db1
            if 0 <= n0 and n1 <= _GRID and 0 <= m0 and m1 <= _GRID and not high[n0:n1, m0:m1].any():
                if (n0, n1, m0, m1) != (a0, a1, b0, b1):
                    a0, a1, b0, b1 = n0, n1, m0, m1
                    grown = True
    seat = Surface("seat", seat_h, (float(xs[a0]), float(zs[b0])), (float(xs[a1]), float(zs[b1])), "")
    return seat_h, parts, seat


def asset_piece(asset: RealAsset, name: str, yaw: float = 0.0, offset: tuple[float, float] = (0.0, 0.0)) -> Furniture:
    """The asset as a furniture piece of kind ``"asset"``, turned by ``yaw`` and centred at ``offset``."""
    from dataclasses import replace

    local = Furniture("asset", name, list(asset.parts), [replace(asset.seat, name=f"{name}/seat", owner=name)],
                      asset.color, (asset.points, asset.triangles), asset.name)
    return local.placed(yaw, offset)

