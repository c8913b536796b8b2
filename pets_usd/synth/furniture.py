"""Procedural furniture: named solid parts (boxes and cylinders at any yaw) and the surfaces a cat can stand on.

Every piece is made in its own frame (centred on the origin in x/z, standing on y = 0,
its front facing +Z), then turned by ``yaw`` about +Y (+Z towards +X) and placed in the
room. A part is an oriented box: an axis-aligned box ``lo .. hi`` in its own frame, turned
by ``yaw`` about +Y and moved by ``pivot`` (x, z); collision and support queries transform
points into that frame, where they are exact box tests. Cylinders (round tables, baskets)
are meshed as cylinders and collide as their bounding box (conservative). A real asset
(:mod:`pets_usd.synth.assets`) brings its own triangle mesh with box proxies for collision.

Sizes are believable for real furniture (metres); top heights lie in 0.3 to 1.2 m, clutter
on the floor is lower (0.08 to 0.3 m).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

KINDS = ("table", "round_table", "sofa", "bed", "chair", "shelf", "box", "stool", "cat_tree", "steps", "clutter")

# Display colours per kind (linear RGB), jittered per piece.
_COLOURS = {
    "table": (0.45, 0.30, 0.18),
    "round_table": (0.50, 0.34, 0.20),
    "sofa": (0.25, 0.35, 0.55),
    "bed": (0.75, 0.72, 0.65),
    "chair": (0.50, 0.36, 0.22),
    "shelf": (0.60, 0.55, 0.45),
    "box": (0.70, 0.55, 0.35),
    "stool": (0.35, 0.25, 0.15),
    "cat_tree": (0.80, 0.70, 0.55),
    "steps": (0.55, 0.45, 0.40),
    "clutter": (0.40, 0.50, 0.35),
}

_QUARTER = np.pi / 2


def rotate_xz(xz: np.ndarray, yaw: float) -> np.ndarray:
    """Points ``xz`` [..., 2] turned by ``yaw`` about +Y (+Z towards +X): (x, z) -> (x c + z s, -x s + z c)."""
    xz = np.asarray(xz, dtype=np.float64)
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([xz[..., 0] * c + xz[..., 1] * s, -xz[..., 0] * s + xz[..., 1] * c], -1)


def _canonical_yaw(yaw: float) -> tuple[float, int | None]:
    """``yaw`` wrapped to [0, 2 pi), and its number of quarter turns when it is one (else None)."""
    yaw = float(yaw) % (2 * np.pi)
    q = round(yaw / _QUARTER)
    if abs(yaw - q * _QUARTER) < 1e-9:
        return 0.0, q % 4
    return yaw, None


@dataclass(frozen=True)
class Box:
    """An oriented box: ``lo`` [3] .. ``hi`` [3] in its own frame, turned by ``yaw`` about +Y, moved by ``pivot``.

    With ``yaw == 0`` and ``pivot == (0, 0)`` (all boxes turned by whole quarter turns are
    stored so) it is the axis-aligned box ``lo .. hi`` in room coordinates.

    Attributes:
        shape: ``"box"`` or ``"cylinder"`` (axis +Y, inscribed in the box; meshed round).
    """

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    yaw: float = 0.0
    pivot: tuple[float, float] = (0.0, 0.0)
    shape: str = "box"

    def to_local(self, xz: np.ndarray) -> np.ndarray:
        """Room points ``xz`` [..., 2] in the box's own frame."""
        return rotate_xz(np.asarray(xz, dtype=np.float64) - np.asarray(self.pivot), -self.yaw)

    def to_world(self, xz: np.ndarray) -> np.ndarray:
        """Points ``xz`` [..., 2] of the box's own frame in room coordinates."""
        return rotate_xz(xz, self.yaw) + np.asarray(self.pivot)

    def corners_xz(self) -> np.ndarray:
        """The four footprint corners [4, 2] in room coordinates (counter-clockwise in the own frame)."""
        lo, hi = self.lo, self.hi
        return self.to_world(np.array([[lo[0], lo[2]], [hi[0], lo[2]], [hi[0], hi[2]], [lo[0], hi[2]]]))

    def aabb(self) -> "Box":
        """The axis-aligned box in room coordinates that holds this one."""
        if self.yaw == 0.0:
            p = np.asarray(self.pivot)
            return Box((self.lo[0] + p[0], self.lo[1], self.lo[2] + p[1]), (self.hi[0] + p[0], self.hi[1], self.hi[2] + p[1]),
                       shape=self.shape)
        c = self.corners_xz()
        mn, mx = c.min(0), c.max(0)
        return Box((float(mn[0]), self.lo[1], float(mn[1])), (float(mx[0]), self.hi[1], float(mx[1])))

    def placed(self, yaw: float, offset: tuple[float, float]) -> "Box":
        """This box turned by ``yaw`` about the room origin, then shifted by ``offset`` (x, z).

        Whole quarter turns give an axis-aligned box again (``yaw == 0``).
        """
        total, quarters = _canonical_yaw(self.yaw + yaw)
        pivot = rotate_xz(np.asarray(self.pivot), yaw) + np.asarray(offset)
        if quarters is not None:  # axis-aligned in the room: store as lo .. hi
            c = rotate_xz(np.array([[x, z] for x in (self.lo[0], self.hi[0]) for z in (self.lo[2], self.hi[2])]),
                          quarters * _QUARTER) + pivot
            mn, mx = c.min(0), c.max(0)
            return Box((float(mn[0]), self.lo[1], float(mn[1])), (float(mx[0]), self.hi[1], float(mx[1])), shape=self.shape)
        return Box(self.lo, self.hi, total, (float(pivot[0]), float(pivot[1])), self.shape)

    def moved(self, quarter_turns: int, offset: tuple[float, float]) -> "Box":
        """Turn by ``quarter_turns`` x 90 degrees about +Y (+Z towards +X), then shift in x/z."""
        return self.placed(quarter_turns * _QUARTER, offset)


@dataclass(frozen=True)
class Surface:
    """A horizontal rectangle a cat can stand on, possibly turned by ``yaw`` about +Y.

    Args:
        name: unique name in the room, e.g. ``"floor"`` or ``"sofa_02/seat"``.
        height: y of the surface (metres).
        lo: (x, z) minimum corner in the surface's own frame.
        hi: (x, z) maximum corner in the surface's own frame.
        owner: name of the furniture piece, or ``"floor"``.
        yaw: turn of the own frame about +Y (radians); 0 for axis-aligned surfaces.
        pivot: (x, z) room position of the own frame's origin.
    """

    name: str
    height: float
    lo: tuple[float, float]
    hi: tuple[float, float]
    owner: str
    yaw: float = 0.0
    pivot: tuple[float, float] = (0.0, 0.0)

    @property
    def size(self) -> tuple[float, float]:
        return (self.hi[0] - self.lo[0], self.hi[1] - self.lo[1])

    @property
    def area(self) -> float:
        return self.size[0] * self.size[1]

    @property
    def centre(self) -> np.ndarray:
        return self.to_world(np.array([(self.lo[0] + self.hi[0]) / 2, (self.lo[1] + self.hi[1]) / 2]))

    def to_local(self, xz: np.ndarray) -> np.ndarray:
        """Room points ``xz`` [..., 2] in the surface's own frame."""
        if self.yaw == 0.0 and self.pivot == (0.0, 0.0):
            return np.asarray(xz, dtype=np.float64)
        return rotate_xz(np.asarray(xz, dtype=np.float64) - np.asarray(self.pivot), -self.yaw)

    def to_world(self, xz: np.ndarray) -> np.ndarray:
        """Points ``xz`` [..., 2] of the own frame in room coordinates."""
        if self.yaw == 0.0 and self.pivot == (0.0, 0.0):
            return np.asarray(xz, dtype=np.float64)
        return rotate_xz(xz, self.yaw) + np.asarray(self.pivot)

    def direction(self, local_dir: np.ndarray) -> np.ndarray:
        """A direction [..., 2] of the own frame in room coordinates."""
        return rotate_xz(local_dir, self.yaw)

    def corners(self) -> np.ndarray:
        """The four corners [4, 2] in room coordinates."""
        lo, hi = self.lo, self.hi
        return self.to_world(np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]]))

    def contains(self, xz: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Whether points ``xz`` [..., 2] lie inside the rectangle shrunk by ``margin``."""
        xz = self.to_local(xz)
        return (
            (xz[..., 0] >= self.lo[0] + margin)
            & (xz[..., 0] <= self.hi[0] - margin)
            & (xz[..., 1] >= self.lo[1] + margin)
            & (xz[..., 1] <= self.hi[1] - margin)
        )

    def placed(self, yaw: float, offset: tuple[float, float], prefix: str) -> "Surface":
        """This surface turned by ``yaw`` about the room origin, shifted by ``offset``, named ``prefix/name``."""
        b = Box((self.lo[0], self.height, self.lo[1]), (self.hi[0], self.height, self.hi[1]), self.yaw, self.pivot)
        b = b.placed(yaw, offset)
        return Surface(f"{prefix}/{self.name}", self.height, (b.lo[0], b.lo[2]), (b.hi[0], b.hi[2]), prefix, b.yaw, b.pivot)

    def moved(self, quarter_turns: int, offset: tuple[float, float], prefix: str) -> "Surface":
        return self.placed(quarter_turns * _QUARTER, offset, prefix)

    def record(self) -> list[float]:
        """The ``petsSurfaces`` record: [height, x0, z0, x1, z1] (axis-aligned) or with [yaw, px, pz] appended."""
        out = [self.height, self.lo[0], self.lo[1], self.hi[0], self.hi[1]]
        if self.yaw != 0.0 or self.pivot != (0.0, 0.0):
            out += [self.yaw, self.pivot[0], self.pivot[1]]
        return [float(v) for v in out]

    @staticmethod
    def from_record(name: str, values) -> "Surface":
        """Inverse of :meth:`record`."""
        v = [float(x) for x in values]
        yaw, pivot = (v[5], (v[6], v[7])) if len(v) >= 8 else (0.0, (0.0, 0.0))
        return Surface(name, v[0], (v[1], v[2]), (v[3], v[4]), name.split("/")[0], yaw, pivot)


@dataclass
class Furniture:
    """One piece of furniture: named parts and support surfaces, in room coordinates.

    Attributes:
        mesh: for a real asset, (points [N, 3], triangles [F, 3]) in room coordinates; None for
            procedural pieces, which are meshed from their parts.
        source: where a real asset came from (file name), else "".
    """

    kind: str
    name: str
    parts: list[tuple[str, Box]]
    surfaces: list[Surface]
    color: tuple[float, float, float]
    mesh: tuple[np.ndarray, np.ndarray] | None = None
    source: str = ""
    footprint: Box = field(init=False)

    def __post_init__(self) -> None:
        boxes = [b.aabb() for _, b in self.parts]
        lo = np.min([b.lo for b in boxes], axis=0)
        hi = np.max([b.hi for b in boxes], axis=0)
        self.footprint = Box(tuple(map(float, lo)), tuple(map(float, hi)))

    @property
    def top_height(self) -> float:
        return self.footprint.hi[1]

    def placed(self, yaw: float, offset: tuple[float, float]) -> "Furniture":
        """The same piece turned by ``yaw`` about the room origin, then shifted by ``offset``."""
        parts = [(n, b.placed(yaw, offset)) for n, b in self.parts]
        surfaces = [replace(s.placed(yaw, offset, "x"), name=s.name, owner=s.owner) for s in self.surfaces]
        mesh = None
        if self.mesh is not None:
            p = self.mesh[0].copy()
            p[:, [0, 2]] = rotate_xz(p[:, [0, 2]], yaw) + np.asarray(offset)
            mesh = (p, self.mesh[1])
        return Furniture(self.kind, self.name, parts, surfaces, self.color, mesh, self.source)

    def translated(self, dx: float, dz: float) -> "Furniture":
        """The same piece shifted by (dx, dz) on the floor."""
        return self.placed(0.0, (dx, dz))


def _legs(w: float, d: float, h: float, t: float, inset: float = 0.0) -> list[tuple[str, Box]]:
    """Four square legs of side ``t`` under a w x d top, reaching height ``h``."""
    out = []
    for i, (sx, sz) in enumerate(((-1, -1), (1, -1), (-1, 1), (1, 1))):
        cx = sx * (w / 2 - inset - t / 2)
        cz = sz * (d / 2 - inset - t / 2)
        out.append((f"leg{i}", Box((cx - t / 2, 0.0, cz - t / 2), (cx + t / 2, h, cz + t / 2))))
    return out


def _box(x0, y0, z0, x1, y1, z1) -> Box:
    return Box((float(x0), float(y0), float(z0)), (float(x1), float(y1), float(z1)))


def _cyl(cx, cz, r, y0, y1) -> Box:
    """A cylinder of radius ``r`` about +Y through (cx, cz), from y0 to y1."""
    return Box((float(cx - r), float(y0), float(cz - r)), (float(cx + r), float(y1), float(cz + r)), shape="cylinder")


def _local_piece(kind: str, rng: np.random.Generator) -> tuple[list[tuple[str, Box]], list[Surface]]:
    """Parts and surfaces of one piece of ``kind`` in its own frame (front facing +Z)."""
    u = rng.uniform
    parts: list[tuple[str, Box]] = []
    surfaces: list[Surface] = []
    if kind == "table":
        w, d, h, top = u(0.8, 1.5), u(0.6, 0.9), u(0.65, 0.78), 0.04
        parts = [("top", _box(-w / 2, h - top, -d / 2, w / 2, h, d / 2))] + _legs(w, d, h - top, 0.05, 0.04)
        surfaces = [Surface("top", h, (-w / 2, -d / 2), (w / 2, d / 2), "")]
    elif kind == "round_table":
        r, h, top = u(0.4, 0.6), u(0.55, 0.76), 0.04
        parts = [("top", _cyl(0, 0, r, h - top, h)), ("pedestal", _cyl(0, 0, 0.05, 0.04, h - top)),
                 ("foot", _cyl(0, 0, u(0.2, 0.28), 0.0, 0.04))]
        a = r / np.sqrt(2.0)  # the square inscribed in the round top: every paw on it is on the table
        surfaces = [Surface("top", h, (-a, -a), (a, a), "")]
    elif kind == "sofa":
        w, d = u(1.5, 2.1), u(0.8, 0.95)
        seat, back_h, back_t, arm_w, arm_h, leg = u(0.40, 0.47), u(0.78, 0.92), u(0.15, 0.2), u(0.12, 0.2), u(0.55, 0.65), 0.08
        parts = _legs(w, d, leg, 0.06, 0.03)
        parts += [
            ("base", _box(-w / 2, leg, -d / 2, w / 2, seat, d / 2)),
            ("back", _box(-w / 2, seat, -d / 2, w / 2, back_h, -d / 2 + back_t)),
            ("armL", _box(w / 2 - arm_w, seat, -d / 2 + back_t, w / 2, arm_h, d / 2)),
            ("armR", _box(-w / 2, seat, -d / 2 + back_t, -w / 2 + arm_w, arm_h, d / 2)),
        ]
        surfaces = [Surface("seat", seat, (-w / 2 + arm_w, -d / 2 + back_t), (w / 2 - arm_w, d / 2), "")]
    elif kind == "bed":
        w, length, h, head_h, leg = u(1.0, 1.7), u(1.9, 2.1), u(0.45, 0.6), u(0.9, 1.15), 0.1
        parts = _legs(w, length, leg, 0.07, 0.02)
        parts += [
            ("frame", _box(-w / 2, leg, -length / 2 + 0.06, w / 2, h - 0.2, length / 2)),
            ("mattress", _box(-w / 2, h - 0.2, -length / 2 + 0.06, w / 2, h, length / 2)),
            ("headboard", _box(-w / 2, 0.0, -length / 2, w / 2, head_h, -length / 2 + 0.06)),
        ]
        surfaces = [Surface("mattress", h, (-w / 2, -length / 2 + 0.06), (w / 2, length / 2), "")]
    elif kind == "chair":
        s, h, back_h, t = u(0.42, 0.5), u(0.42, 0.48), u(0.85, 0.98), 0.04
        parts = _legs(s, s, h - t, t)
        parts += [
            ("seat", _box(-s / 2, h - t, -s / 2, s / 2, h, s / 2)),
            ("back", _box(-s / 2, h, -s / 2, s / 2, back_h, -s / 2 + 0.04)),
        ]
        surfaces = [Surface("seat", h, (-s / 2, -s / 2 + 0.04), (s / 2, s / 2), "")]
    elif kind == "shelf":
        w, d, h, t = u(0.6, 1.2), u(0.3, 0.4), u(0.8, 1.2), 0.025
        parts = [
            ("sideL", _box(-w / 2, 0.0, -d / 2, -w / 2 + t, h, d / 2)),
            ("sideR", _box(w / 2 - t, 0.0, -d / 2, w / 2, h, d / 2)),
            ("backPanel", _box(-w / 2, 0.0, -d / 2, w / 2, h, -d / 2 + 0.01)),
        ]
        n = int(rng.integers(2, 5))
        ys = [min(i * h / n, h - t) for i in range(n + 1)]
        for i, y in enumerate(ys):
            parts.append((f"board{i}", _box(-w / 2, y, -d / 2, w / 2, y + t, d / 2)))
        # every level a cat could crouch on: boards at 0.3 m or higher with 0.35 m or more free above
        for i in range(1, n):
            if ys[i] + t >= 0.3 and ys[i + 1] - ys[i] - t >= 0.35:
                surfaces.append(Surface(f"level{i}", ys[i] + t, (-w / 2 + t, -d / 2 + 0.01), (w / 2 - t, d / 2), ""))
        surfaces.append(Surface("top", h, (-w / 2, -d / 2), (w / 2, d / 2), ""))
    elif kind == "box":
        w, d, h = u(0.35, 0.6), u(0.35, 0.6), u(0.3, 0.5)
        parts = [("body", _box(-w / 2, 0.0, -d / 2, w / 2, h, d / 2))]
        surfaces = [Surface("top", h, (-w / 2, -d / 2), (w / 2, d / 2), "")]
    elif kind == "stool":
        s, h, t = u(0.38, 0.44), u(0.45, 0.65), 0.04
        parts = _legs(s, s, h - t, 0.035, 0.02) + [("seat", _box(-s / 2, h - t, -s / 2, s / 2, h, s / 2))]
        surfaces = [Surface("seat", h, (-s / 2, -s / 2), (s / 2, s / 2), "")]
    elif kind == "cat_tree":
        b = u(0.7, 0.8)
        parts = [("base", _box(-b / 2, 0.0, -b / 2, b / 2, 0.05, b / 2))]
        levels = (u(0.35, 0.5), u(0.72, 0.88), u(1.05, 1.2))
        p = u(0.38, 0.42)
        offsets = ((-(b - p) / 2, -(b - p) / 2), ((b - p) / 2, (b - p) / 2), (-(b - p) / 2, (b - p) / 2))
        for i, (y, (ox, oz)) in enumerate(zip(levels, offsets)):
            parts.append((f"post{i}", _box(ox - 0.05, 0.05, oz - 0.05, ox + 0.05, y - 0.03, oz + 0.05)))
            parts.append((f"platform{i}", _box(ox - p / 2, y - 0.03, oz - p / 2, ox + p / 2, y, oz + p / 2)))
            surfaces.append(Surface(f"platform{i}", y, (ox - p / 2, oz - p / 2), (ox + p / 2, oz + p / 2), ""))
    elif kind == "steps":
        # pet steps: 2 or 3 stacked blocks rising towards the back (-Z), one surface per tread
        n, w, depth, rise = int(rng.integers(2, 4)), u(0.45, 0.6), u(0.4, 0.45), u(0.22, 0.28)
        total = n * depth
        for i in range(n):
            z1 = total / 2 - i * depth
            parts.append((f"step{i}", _box(-w / 2, 0.0, -total / 2, w / 2, (i + 1) * rise, z1)))
            surfaces.append(Surface(f"tread{i}", (i + 1) * rise, (-w / 2, z1 - depth), (w / 2, z1), ""))
        # the blocks overlap below each tread; keep only what shows: tread i spans its own depth
        parts = [(f"step{i}", _box(-w / 2, 0.0, total / 2 - (i + 1) * depth, w / 2, (i + 1) * rise, total / 2 - i * depth))
                 for i in range(n)]
    elif kind == "clutter":
        # low things on the floor to walk around: a basket, a pile of books or a cushion (no surface)
        what = int(rng.integers(3))
        if what == 0:
            parts = [("basket", _cyl(0, 0, u(0.15, 0.25), 0.0, u(0.15, 0.3)))]
        elif what == 1:
            w, d, h = u(0.2, 0.32), u(0.15, 0.25), u(0.08, 0.2)
            parts = [("books", _box(-w / 2, 0.0, -d / 2, w / 2, h, d / 2))]
        else:
            s, h = u(0.38, 0.5), u(0.08, 0.14)
            parts = [("cushion", _box(-s / 2, 0.0, -s / 2, s / 2, h, s / 2))]
    else:
        raise ValueError(f"unknown furniture kind {kind!r}; expected one of {KINDS}")
    return parts, surfaces


def make_furniture(
    kind: str, name: str, rng: np.random.Generator, yaw: float = 0.0, offset: tuple[float, float] = (0.0, 0.0)
) -> Furniture:
    """Build one piece of ``kind`` turned by ``yaw`` radians about +Y and centred at ``offset`` (x, z).

    Example:
        >>> f = make_furniture("table", "table_00", np.random.default_rng(0))
        >>> 0.6 < f.top_height < 0.8 and f.surfaces[0].name == "table_00/top"
        True
    """
    parts, surfaces = _local_piece(kind, rng)
    parts = [(n, b.placed(yaw, offset)) for n, b in parts]
    surfaces = [s.placed(yaw, offset, name) for s in surfaces]
    base = np.array(_COLOURS[kind])
    color = tuple(float(c) for c in np.clip(base * rng.uniform(0.8, 1.2, 3), 0.02, 0.98))
    return Furniture(kind, name, parts, surfaces, color)
