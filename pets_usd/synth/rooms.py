"""Random furnished rooms (floor, walls, 3 to 8 pieces of furniture) and their scene layers.

A room is centred on the origin, Y-up, metres, the floor at y = 0. Furniture is laid out
without overlap, with a gap a cat can pass through (``RoomConfig.gap``) or flush against
a wall (sofas, beds and shelves usually stand with their backs to a wall).

Example:
    >>> import numpy as np
    >>> room = generate_room(np.random.default_rng(3))
    >>> 3 <= len(room.furniture) <= 8
    True
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pets_usd.synth.furniture import KINDS, Box, Furniture, Surface, make_furniture

WALL_THICKNESS = 0.1


@dataclass(frozen=True)
class RoomConfig:
    """How rooms are drawn.

    Args:
        size_range: floor side lengths (x and z) in metres.
        furniture_range: inclusive range of the number of pieces.
        gap: least free floor between two pieces, or a piece and a wall (metres).
        wall_height: metres.
        kind_weights: relative frequency of each kind in :data:`KINDS` order.
    """

    size_range: tuple[float, float] = (3.5, 6.0)
    furniture_range: tuple[int, int] = (3, 8)
    gap: float = 0.45
    wall_height: float = 2.5
    kind_weights: tuple[float, ...] = (1.0, 1.0, 0.6, 1.0, 0.8, 1.2, 1.0, 0.8)


@dataclass
class Room:
    """A furnished room in canonical coordinates (Y-up, metres).

    Attributes:
        size: floor extent (x, z); the floor spans [-x/2, x/2] x [-z/2, z/2].
        furniture: the pieces.
        wall_height: height of the walls.
    """

    size: tuple[float, float]
    furniture: list[Furniture]
    wall_height: float = 2.5
    floor: Surface = field(init=False)

    def __post_init__(self) -> None:
        x, z = self.size
        self.floor = Surface("floor", 0.0, (-x / 2, -z / 2), (x / 2, z / 2), "floor")

    @property
    def surfaces(self) -> list[Surface]:
        """The floor first, then every furniture surface."""
        return [self.floor] + [s for f in self.furniture for s in f.surfaces]

    def surface(self, name: str) -> Surface:
        for s in self.surfaces:
            if s.name == name:
                return s
        raise KeyError(name)

    def boxes(self) -> list[tuple[str, Box]]:
        """Every solid box: furniture parts (``piece/part``), walls, and the floor slab below y = 0."""
        x, z = self.size
        t, h = WALL_THICKNESS, self.wall_height
        out = [(f"{f.name}/{n}", b) for f in self.furniture for n, b in f.parts]
        out += [
            ("floor", Box((-x / 2 - t, -0.5, -z / 2 - t), (x / 2 + t, 0.0, z / 2 + t))),
            ("wall0", Box((-x / 2 - t, 0.0, -z / 2 - t), (x / 2 + t, h, -z / 2))),
            ("wall1", Box((-x / 2 - t, 0.0, z / 2), (x / 2 + t, h, z / 2 + t))),
            ("wall2", Box((-x / 2 - t, 0.0, -z / 2), (-x / 2, h, z / 2))),
            ("wall3", Box((x / 2, 0.0, -z / 2), (x / 2 + t, h, z / 2))),
        ]
        return out


def _overlaps(a: Box, b: Box, gap: float) -> bool:
    return not (
        a.hi[0] + gap <= b.lo[0] or b.hi[0] + gap <= a.lo[0] or a.hi[2] + gap <= b.lo[2] or b.hi[2] + gap <= a.lo[2]
    )


def generate_room(rng: np.random.Generator, config: RoomConfig = RoomConfig(), tries: int = 60) -> Room:
    """Draw a room: size, then 3 to 8 pieces placed one by one without overlap.

    Pieces that find no free spot after ``tries`` draws are dropped; the room is redrawn
    when fewer than ``furniture_range[0]`` fit.
    """
    for _ in range(50):
        sx, sz = (float(v) for v in rng.uniform(*config.size_range, 2))
        n = int(rng.integers(config.furniture_range[0], config.furniture_range[1] + 1))
        weights = np.asarray(config.kind_weights, dtype=np.float64)
        kinds = list(rng.choice(KINDS, size=n, p=weights / weights.sum()))
        placed: list[Furniture] = []
        for kind in kinds:
            piece = _place(str(kind), len(placed), placed, (sx, sz), rng, config, tries)
            if piece is not None:
                placed.append(piece)
        if len(placed) >= config.furniture_range[0]:
            return Room((sx, sz), placed, config.wall_height)
    raise RuntimeError("could not lay out a room")  # pragma: no cover - needs absurd config


def _place(kind, index, placed, size, rng, config, tries) -> Furniture | None:
    sx, sz = size
    name = f"{kind}_{index:02d}"
    against_wall = kind in ("sofa", "bed", "shelf") and rng.random() < 0.85
    for _ in range(tries):
        turns = int(rng.integers(0, 4))
        piece = make_furniture(kind, name, np.random.default_rng(rng.integers(2**63)), turns)
        lo, hi = np.array(piece.footprint.lo), np.array(piece.footprint.hi)
        w, d = hi[0] - lo[0], hi[2] - lo[2]
        free_x, free_z = sx - w - 2 * config.gap, sz - d - 2 * config.gap
        if free_x <= 0 or free_z <= 0:
            continue
        cx = rng.uniform(-free_x / 2, free_x / 2)
        cz = rng.uniform(-free_z / 2, free_z / 2)
        if against_wall:
            # The back faces -Z, -X, +Z, +X for 0..3 quarter turns: push it onto that wall.
            if turns == 0:
                cz = -sz / 2 + d / 2
            elif turns == 1:
                cx = -sx / 2 + w / 2
            elif turns == 2:
                cz = sz / 2 - d / 2
            else:
                cx = sx / 2 - w / 2
        # centre the footprint on (cx, cz)
        piece = piece.translated(cx - (lo[0] + hi[0]) / 2, cz - (lo[2] + hi[2]) / 2)
        fp = piece.footprint
        if fp.lo[0] < -sx / 2 - 1e-9 or fp.hi[0] > sx / 2 + 1e-9 or fp.lo[2] < -sz / 2 - 1e-9 or fp.hi[2] > sz / 2 + 1e-9:
            continue
        if any(_overlaps(fp, other.footprint, config.gap) for other in placed):
            continue
        return piece
    return None


# --------------------------------------------------------------------------- USD


def _box_mesh(boxes: list[Box]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points [8B, 3], faceVertexCounts [6B], faceVertexIndices [24B] of closed boxes, faces outward."""
    quads = np.array(
        [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]], dtype=np.int32
    )  # corner index = 4*ix + 2*iy + iz ; counter-clockwise seen from outside
    pts, idx = [], []
    for i, b in enumerate(boxes):
        lo, hi = b.lo, b.hi
        for ix in (0, 1):
            for iy in (0, 1):
                for iz in (0, 1):
                    pts.append((hi[0] if ix else lo[0], hi[1] if iy else lo[1], hi[2] if iz else lo[2]))
        idx.append(quads + 8 * i)
    return np.array(pts, dtype=np.float64), np.full(6 * len(boxes), 4, dtype=np.int32), np.concatenate(idx).ravel()


def _grid_mesh(origin, u, v, cell: float = 0.5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A planar grid of quads spanning ``origin + a u + b v`` (a, b in [0, 1]), cells at most ``cell`` metres.

    Large planes are split so that area-weighted sampling near a point and distance queries
    see triangles close to that point.
    """
    origin, u, v = (np.asarray(x, dtype=np.float64) for x in (origin, u, v))
    nu = max(1, int(np.ceil(np.linalg.norm(u) / cell)))
    nv = max(1, int(np.ceil(np.linalg.norm(v) / cell)))
    a, b = np.meshgrid(np.linspace(0, 1, nu + 1), np.linspace(0, 1, nv + 1), indexing="ij")
    pts = origin + a.reshape(-1, 1) * u + b.reshape(-1, 1) * v
    idx = []
    for i in range(nu):
        for j in range(nv):
            k = i * (nv + 1) + j
            idx.append([k, k + 1, k + nv + 2, k + nv + 1])
    return pts, np.full(nu * nv, 4, dtype=np.int32), np.asarray(idx, dtype=np.int32).ravel()


def _define_mesh(stage, path: str, points, counts, indices, color, double_sided: bool = False) -> None:
    from pxr import Gf, UsdGeom, Vt

    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.asarray(points, dtype=np.float32)))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.asarray(counts, dtype=np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(np.asarray(indices, dtype=np.int32)))
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateDoubleSidedAttr(bool(double_sided))
    p = np.asarray(points, dtype=np.float64)
    mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, p.min(0))), Gf.Vec3f(*map(float, p.max(0)))]))
    mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set(Vt.Vec3fArray([Gf.Vec3f(*color)]))


def room_to_stage(room: Room, comment: str | None = None):
    """An in-memory stage with ``/Room``: ``Floor``, ``Walls/*`` and ``Furniture/<piece>/Geom`` meshes.

    Support surfaces are recorded in ``/Room``'s customData ``petsSurfaces``
    (name -> [height, x0, z0, x1, z1], canonical metres) so tools can read them back
    with :func:`read_surfaces`.
    """
    from pxr import Usd, UsdGeom, Vt

    from pets_usd.usd.stage import CANONICAL, new_stage, set_stage_metadata

    stage = new_stage()
    root = UsdGeom.Xform.Define(stage, "/Room")
    x, z = room.size
    # floor facing +Y, walls facing into the room, as grids of cells of at most 0.5 m
    pts, counts, idx = _grid_mesh((-x / 2, 0, -z / 2), (x, 0, 0), (0, 0, z))
    _define_mesh(stage, "/Room/Floor", pts, counts, idx, (0.55, 0.5, 0.45))
    UsdGeom.Scope.Define(stage, "/Room/Walls")
    h = room.wall_height
    walls = {
        "Wall0": ((-x / 2, 0, -z / 2), (x, 0, 0), (0, h, 0)),
        "Wall1": ((x / 2, 0, z / 2), (-x, 0, 0), (0, h, 0)),
        "Wall2": ((-x / 2, 0, z / 2), (0, 0, -z), (0, h, 0)),
        "Wall3": ((x / 2, 0, -z / 2), (0, 0, z), (0, h, 0)),
    }
    for name, (o, u, v) in walls.items():
        pts, counts, idx = _grid_mesh(o, v, u)
        _define_mesh(stage, f"/Room/Walls/{name}", pts, counts, idx, (0.85, 0.84, 0.8), double_sided=True)
    UsdGeom.Scope.Define(stage, "/Room/Furniture")
    for f in room.furniture:
        prim = UsdGeom.Xform.Define(stage, f"/Room/Furniture/{f.name}").GetPrim()
        prim.SetCustomDataByKey("petsKind", f.kind)
        pts, counts, idx = _box_mesh([b for _, b in f.parts])
        _define_mesh(stage, f"/Room/Furniture/{f.name}/Geom", pts, counts, idx, f.color)
    surfaces = {s.name: Vt.DoubleArray([s.height, s.lo[0], s.lo[1], s.hi[0], s.hi[1]]) for s in room.surfaces}
    root.GetPrim().SetCustomDataByKey("petsSurfaces", surfaces)
    root.GetPrim().SetCustomDataByKey("petsRoomSize", Vt.DoubleArray([x, z]))
    set_stage_metadata(stage, CANONICAL, default_prim="/Room", comment=comment or "pets-usd procedural room")
    Usd.ModelAPI(root.GetPrim()).SetKind("assembly")
    return stage


def write_scene(room: Room, path: str | os.PathLike, force: bool = False, comment: str | None = None) -> Path:
    """Write ``room`` as a scene layer at ``path`` (atomically)."""
    from pets_usd.usd.stage import save_stage

    return save_stage(room_to_stage(room, comment), path, force=force)


def read_surfaces(stage) -> list[Surface]:
    """Support surfaces recorded by :func:`room_to_stage` on the default prim (empty list if none)."""
    prim = stage.GetDefaultPrim()
    if not prim:
        return []
    data = prim.GetCustomDataByKey("petsSurfaces") or {}
    out = []
    for name in sorted(data, key=lambda n: (n != "floor", n)):
        h, x0, z0, x1, z1 = (float(v) for v in data[name])
        out.append(Surface(name, h, (x0, z0), (x1, z1), name.split("/")[0]))
    return out
