"""Support-surface queries: where a cat can stand, walk and land in a :class:`~pets_usd.synth.rooms.Room`.

The cat is reduced to two rectangles in its own ground frame (x = left, z = forward):
``PAW_RECT``, which must lie on the surface, and ``BODY_RECT``, which must not touch any
obstacle standing in the cat's height band above the surface. Surfaces and obstacles may
be turned about +Y (rotated furniture): obstacles are oriented rectangles and the tests are
separating-axis tests on both shapes' axes. The rectangles are those of the template cat
(body length 0.45 m); ``SurfaceMap.scale`` scales them for a smaller or larger cat. These
cheap, exact tests steer planning; the skinned mesh is checked afterwards
(:mod:`pets_usd.synth.checks`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pets_usd.synth.furniture import Surface

# (x_min, x_max, z_min, z_max) in the cat's ground frame, metres.
PAW_RECT = (-0.085, 0.085, -0.27, 0.25)  # walking: paws reach forward and back of their home
STAND_PAW_RECT = (-0.085, 0.085, -0.19, 0.17)  # standing, sitting, turning, take-off and landing
BODY_RECT = (-0.12, 0.12, -0.42, 0.28)  # body and the swaying tail, carried up
TURN_BODY_RECT = (-0.11, 0.11, -0.34, 0.27)  # turning on the spot, the tail is held high
BAND = 0.45  # the cat's height band above its support surface (metres)


@dataclass
class SurfaceMap:
    """A surface with the obstacle rectangles that block a cat standing on it.

    Attributes:
        surface: the support surface.
        obstacles: float [K, 7] oriented rectangles of boxes crossing the band above it:
            (x0, z0, x1, z1) in the box's own frame, its yaw, and its pivot (px, pz).
        scale: the cat's size relative to the template's; the cat-frame rectangles scale with it.
    """

    surface: Surface
    obstacles: np.ndarray
    scale: float = 1.0

    def pose_ok(self, xz: np.ndarray, yaw: np.ndarray, paws: bool = True, body: bool = True,
                paw_rect=PAW_RECT, body_rect=BODY_RECT) -> np.ndarray:
        """Whether the cat at ground positions ``xz`` [N, 2] facing ``yaw`` [N] fits here -> bool [N].

        ``paw_rect`` is :data:`PAW_RECT` for walking poses, :data:`STAND_PAW_RECT` for standing ones.
        """
        xz = np.atleast_2d(np.asarray(xz, dtype=np.float64))
        yaw = np.broadcast_to(np.asarray(yaw, dtype=np.float64), xz.shape[:1])
        paw_rect = tuple(v * self.scale for v in paw_rect)
        body_rect = tuple(v * self.scale for v in body_rect)
        ok = np.ones(len(xz), dtype=bool)
        if paws:
            c = _rect_corners(xz, yaw, paw_rect)  # [N, 4, 2]
            ok &= self.surface.contains(c, margin=0.01).all(-1)
        if body and len(self.obstacles):
            ok &= ~_rects_hit(xz, yaw, body_rect, self.obstacles)
        return ok

    def grid(self, cell: float = 0.05, clearance: float = 0.1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Occupancy for root positions: (free bool [nx, nz], x centres [nx], z centres [nz]).

        The grid lies in the surface's own frame (``surface.to_world`` maps its points to the
        room). A cell is free when a disc of radius ``clearance`` around it touches no obstacle
        and the paw rectangle fits on the surface for at least the heading of its long axis.
        """
        s = self.surface
        xs = np.arange(s.lo[0] + cell / 2, s.hi[0], cell)
        zs = np.arange(s.lo[1] + cell / 2, s.hi[1], cell)
        gx, gz = np.meshgrid(xs, zs, indexing="ij")
        local = np.stack([gx, gz], -1).reshape(-1, 2)
        free = (local[:, 0] >= s.lo[0] - PAW_RECT[0] * self.scale + 0.01) & (local[:, 0] <= s.hi[0] + PAW_RECT[0] * self.scale - 0.01)
        free &= (local[:, 1] >= s.lo[1] - PAW_RECT[0] * self.scale + 0.01) & (local[:, 1] <= s.hi[1] + PAW_RECT[0] * self.scale - 0.01)
        pts = s.to_world(local)
        for x0, z0, x1, z1, oyaw, px, pz in self.obstacles:
            q = _to_frame(pts, oyaw, px, pz)
            dx = np.maximum(np.maximum(x0 - q[:, 0], q[:, 0] - x1), 0)
            dz = np.maximum(np.maximum(z0 - q[:, 1], q[:, 1] - z1), 0)
            free &= np.hypot(dx, dz) > clearance * self.scale
        return free.reshape(gx.shape), xs, zs


def surface_map(room, surface: Surface, band: float = BAND, scale: float = 1.0) -> SurfaceMap:
    """Obstacles above ``surface``: every room box whose height range crosses (h + 1 cm, h + band x scale)."""
    h = surface.height
    rects = []
    for _, b in room.boxes():
        if b.hi[1] > h + 0.01 and b.lo[1] < h + band * scale:
            rects.append((b.lo[0], b.lo[2], b.hi[0], b.hi[2], b.yaw, b.pivot[0], b.pivot[1]))
    return SurfaceMap(surface, np.array(rects, dtype=np.float64).reshape(-1, 7), scale)


def _to_frame(xz: np.ndarray, yaw, px, pz) -> np.ndarray:
    """Room points ``xz`` [..., 2] in the frame turned by ``yaw`` about +Y with origin (px, pz)."""
    from pets_usd.synth.furniture import rotate_xz

    return rotate_xz(np.asarray(xz, dtype=np.float64) - np.array([px, pz]), -yaw)


def _obstacle_corners(obstacles: np.ndarray) -> np.ndarray:
    """Room corners [K, 4, 2] of oriented obstacle rectangles [K, 7]."""
    from pets_usd.synth.furniture import rotate_xz

    o = obstacles
    local = np.stack([o[:, [0, 1]], o[:, [2, 1]], o[:, [2, 3]], o[:, [0, 3]]], axis=1)  # [K, 4, 2]
    c, s = np.cos(o[:, 4])[:, None], np.sin(o[:, 4])[:, None]
    wx = local[..., 0] * c + local[..., 1] * s
    wz = -local[..., 0] * s + local[..., 1] * c
    return np.stack([wx + o[:, 5:6], wz + o[:, 6:7]], -1)


def _rect_corners(xz: np.ndarray, yaw: np.ndarray, rect) -> np.ndarray:
    """Corners [N, 4, 2] of the cat-frame ``rect`` at ground poses (xz [N, 2], yaw [N])."""
    x0, x1, z0, z1 = rect
    local = np.array([[x0, z0], [x1, z0], [x1, z1], [x0, z1]])
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    # yaw turns +Z towards +X: forward = (sin, cos), left = (cos, -sin)
    wx = local[None, :, 0] * c + local[None, :, 1] * s
    wz = -local[None, :, 0] * s + local[None, :, 1] * c
    return np.stack([wx, wz], -1) + xz[:, None, :]


def _rects_hit(xz: np.ndarray, yaw: np.ndarray, rect, obstacles: np.ndarray) -> np.ndarray:
    """Whether the oriented cat rectangle overlaps any oriented obstacle [K, 7] (separating axes) -> [N]."""
    corners = _rect_corners(xz, yaw, rect)  # [N, 4, 2]
    o = obstacles[None]  # [1, K, 7]
    # each obstacle's own axes: the cat's corners in the obstacle's frame
    rel = corners[:, None, :, :] - o[..., None, 5:7]  # [N, K, 4, 2]
    oc_, os_ = np.cos(o[..., 4])[..., None], np.sin(o[..., 4])[..., None]
    lx = rel[..., 0] * oc_ - rel[..., 1] * os_
    lz = rel[..., 0] * os_ + rel[..., 1] * oc_
    sep = (lx.max(-1) <= o[..., 0]) | (lx.min(-1) >= o[..., 2])
    sep |= (lz.max(-1) <= o[..., 1]) | (lz.min(-1) >= o[..., 3])
    # the cat's own axes
    oc = _obstacle_corners(obstacles)[None]  # [1, K, 4, 2]
    c, s = np.cos(yaw), np.sin(yaw)
    fwd = np.stack([s, c], -1)  # [N, 2]
    left = np.stack([c, -s], -1)
    rel = oc - xz[:, None, None, :]  # [N, K, 4, 2]
    for axis, lo, hi in ((left, rect[0], rect[1]), (fwd, rect[2], rect[3])):
        proj = (rel * axis[:, None, None, :]).sum(-1)  # [N, K, 4]
        sep |= (proj.max(-1) <= lo) | (proj.min(-1) >= hi)
    return (~sep).any(-1)


def support_height(room, xz: np.ndarray, below: np.ndarray | float = np.inf, tol: float = 0.02) -> np.ndarray:
    """Height [N] of the highest surface under each of ``xz`` [N, 2] that is not above ``below`` + ``tol``."""
    xz = np.atleast_2d(np.asarray(xz, dtype=np.float64))
    below = np.broadcast_to(np.asarray(below, dtype=np.float64), xz.shape[:1])
    out = np.full(len(xz), -np.inf)
    for s in room.surfaces:
        hit = s.contains(xz) & (s.height <= below + tol)
        out = np.where(hit & (s.height > out), s.height, out)
    return out


def surface_of(room, xz, height: float, tol: float = 0.01) -> Surface | None:
    """The surface at ground point ``xz`` [2] whose height is within ``tol`` of ``height``."""
    for s in room.surfaces:
        if abs(s.height - height) <= tol and bool(s.contains(np.asarray(xz, dtype=np.float64))):
            return s
    return None
