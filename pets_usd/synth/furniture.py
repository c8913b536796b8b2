"""Procedural furniture built from axis-aligned boxes, with the surfaces a cat can stand on.

Every piece is made in its own frame (centred on the origin in x/z, standing on y = 0,
its front facing +Z), then turned by a multiple of 90 degrees about +Y and placed in
the room, so all of its parts stay axis-aligned boxes in room coordinates: collision
and support queries are exact box tests.

Sizes are believable for real furniture (metres); top heights lie in 0.3 to 1.2 m.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

KINDS = ("table", "sofa", "bed", "chair", "shelf", "box", "stool", "cat_tree")

# Display colours per kind (linear RGB), jittered per piece.
_COLOURS = {
    "table": (0.45, 0.30, 0.18),
    "sofa": (0.25, 0.35, 0.55),
    "bed": (0.75, 0.72, 0.65),
    "chair": (0.50, 0.36, 0.22),
    "shelf": (0.60, 0.55, 0.45),
    "box": (0.70, 0.55, 0.35),
    "stool": (0.35, 0.25, 0.15),
    "cat_tree": (0.80, 0.70, 0.55),
}


@dataclass(frozen=True)
class Box:
    """An axis-aligned box ``lo`` [3] .. ``hi`` [3] in metres."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]

    def moved(self, quarter_turns: int, offset: tuple[float, float]) -> "Box":
        """Turn by ``quarter_turns`` x 90 degrees about +Y (+Z towards +X), then shift in x/z."""
        lo, hi = np.array(self.lo), np.array(self.hi)
        corners = np.array([[x, z] for x in (lo[0], hi[0]) for z in (lo[2], hi[2])])
        for _ in range(quarter_turns % 4):
            corners = np.stack([corners[:, 1], -corners[:, 0]], axis=1)  # (x, z) -> (z, -x)
        corners = corners + np.asarray(offset)
        mn, mx = corners.min(0), corners.max(0)
        return Box((float(mn[0]), lo[1], float(mn[1])), (float(mx[0]), hi[1], float(mx[1])))


@dataclass(frozen=True)
class Surface:
    """A horizontal rectangle a cat can stand on.

    Args:
        name: unique name in the room, e.g. ``"floor"`` or ``"sofa_02/seat"``.
        height: y of the surface (metres).
        lo: (x, z) minimum corner.
        hi: (x, z) maximum corner.
        owner: name of the furniture piece, or ``"floor"``.
    """

    name: str
    height: float
    lo: tuple[float, float]
    hi: tuple[float, float]
    owner: str

    @property
    def size(self) -> tuple[float, float]:
        return (self.hi[0] - self.lo[0], self.hi[1] - self.lo[1])

    @property
    def area(self) -> float:
        return self.size[0] * self.size[1]

    @property
    def centre(self) -> np.ndarray:
        return np.array([(self.lo[0] + self.hi[0]) / 2, (self.lo[1] + self.hi[1]) / 2])

    def contains(self, xz: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Whether points ``xz`` [..., 2] lie inside the rectangle shrunk by ``margin``."""
        xz = np.asarray(xz, dtype=np.float64)
        return (
            (xz[..., 0] >= self.lo[0] + margin)
            & (xz[..., 0] <= self.hi[0] - margin)
            & (xz[..., 1] >= self.lo[1] + margin)
            & (xz[..., 1] <= self.hi[1] - margin)
        )

    def moved(self, quarter_turns: int, offset: tuple[float, float], prefix: str) -> "Surface":
        b = Box((self.lo[0], self.height, self.lo[1]), (self.hi[0], self.height, self.hi[1])).moved(quarter_turns, offset)
        return Surface(f"{prefix}/{self.name}", self.height, (b.lo[0], b.lo[2]), (b.hi[0], b.hi[2]), prefix)


@dataclass
class Furniture:
    """One piece of furniture: named box parts and support surfaces, in room coordinates."""

    kind: str
    name: str
    parts: list[tuple[str, Box]]
    surfaces: list[Surface]
    color: tuple[float, float, float]
    footprint: Box = field(init=False)

    def __post_init__(self) -> None:
        lo = np.min([b.lo for _, b in self.parts], axis=0)
        hi = np.max([b.hi for _, b in self.parts], axis=0)
        self.footprint = Box(tuple(map(float, lo)), tuple(map(float, hi)))

    @property
    def top_height(self) -> float:
        return self.footprint.hi[1]

    def translated(self, dx: float, dz: float) -> "Furniture":
        """The same piece shifted by (dx, dz) on the floor."""
        parts = [(n, b.moved(0, (dx, dz))) for n, b in self.parts]
        surfaces = [
            Surface(s.name, s.height, (s.lo[0] + dx, s.lo[1] + dz), (s.hi[0] + dx, s.hi[1] + dz), s.owner)
            for s in self.surfaces
        ]
        return Furniture(self.kind, self.name, parts, surfaces, self.color)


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


def _local_piece(kind: str, rng: np.random.Generator) -> tuple[list[tuple[str, Box]], list[Surface]]:
    """Parts and surfaces of one piece of ``kind`` in its own frame (front facing +Z)."""
    u = rng.uniform
    parts: list[tuple[str, Box]] = []
    surfaces: list[Surface] = []
    if kind == "table":
        w, d, h, top = u(0.8, 1.5), u(0.6, 0.9), u(0.65, 0.78), 0.04
        parts = [("top", _box(-w / 2, h - top, -d / 2, w / 2, h, d / 2))] + _legs(w, d, h - top, 0.05, 0.04)
        surfaces = [Surface("top", h, (-w / 2, -d / 2), (w / 2, d / 2), "")]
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
        for i in range(n + 1):
            y = min(i * h / n, h - t)
            parts.append((f"board{i}", _box(-w / 2, y, -d / 2, w / 2, y + t, d / 2)))
        surfaces = [Surface("top", h, (-w / 2, -d / 2), (w / 2, d / 2), "")]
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
    else:
        raise ValueError(f"unknown furniture kind {kind!r}; expected one of {KINDS}")
    return parts, surfaces


def make_furniture(
    kind: str, name: str, rng: np.random.Generator, quarter_turns: int = 0, offset: tuple[float, float] = (0.0, 0.0)
) -> Furniture:
    """Build one piece of ``kind`` turned by ``quarter_turns`` x 90 degrees and centred at ``offset`` (x, z).

    Example:
        >>> f = make_furniture("table", "table_00", np.random.default_rng(0))
        >>> 0.6 < f.top_height < 0.8 and f.surfaces[0].name == "table_00/top"
        True
    """
    parts, surfaces = _local_piece(kind, rng)
    parts = [(n, b.moved(quarter_turns, offset)) for n, b in parts]
    surfaces = [s.moved(quarter_turns, offset, name) for s in surfaces]
    base = np.array(_COLOURS[kind])
    color = tuple(float(c) for c in np.clip(base * rng.uniform(0.8, 1.2, 3), 0.02, 0.98))
    return Furniture(kind, name, parts, surfaces, color)
