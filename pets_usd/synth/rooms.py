"""Random furnished rooms (floor, walls, 3 to 8 pieces of furniture) and their scene layers.

A room is centred on the origin, Y-up, metres, the floor at y = 0. Some rooms are L-shaped:
a corner block (``Room.notch``, solid from floor to ceiling) cuts the rectangle. Furniture
is laid out without overlap (of the pieces' room-axis bounding boxes), with a gap a cat can
pass through (``RoomConfig.gap``) or flush against a wall (sofas, beds and shelves usually
stand with their backs to a wall, square to it); other pieces stand at any yaw. A real asset
(:mod:`pets_usd.synth.assets`) joins some rooms. Every piece is written as a triangle mesh.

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

from pets_usd.synth.furniture import KINDS, Box, Furniture, Surface, make_furniture, rotate_xz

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
        l_shape: probability that a room is L-shaped (a corner block cut out).
        notch_range: the corner block's sides as fractions of the room's.
        free_yaw: probability that a piece not against a wall stands at any yaw (else square).
        assets: paths of real assets (:mod:`pets_usd.synth.assets`) to place in some rooms.
        asset_prob: probability that a room gets one real asset (when any are given).
    """

    size_range: tuple[float, float] = (3.5, 6.0)
    furniture_range: tuple[int, int] = (3, 8)
    gap: float = 0.45
    wall_height: float = 2.5
    kind_weights: tuple[float, ...] = (1.0, 0.7, 1.0, 0.6, 1.0, 0.8, 1.2, 1.0, 0.8, 0.6, 0.9)
    l_shape: float = 0.45
    notch_range: tuple[float, float] = (0.3, 0.5)
    free_yaw: float = 0.7
    assets: tuple[str, ...] = ()
    asset_prob: float = 0.6


@dataclass
class Room:
    """A furnished room in canonical coordinates (Y-up, metres).

    Attributes:
        size: floor extent (x, z); the floor spans [-x/2, x/2] x [-z/2, z/2].
        furniture: the pieces.
        wall_height: height of the walls.
        notch: for an L-shaped room, the corner rectangle (x0, z0, x1, z1) cut out of the floor
            (a solid block up to the ceiling); None for a rectangle.
    """

    size: tuple[float, float]
    furniture: list[Furniture]
    wall_height: float = 2.5
    notch: tuple[float, float, float, float] | None = None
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
        if self.notch is not None:
            x0, z0, x1, z1 = self.notch
            out.append(("notch", Box((x0, 0.0, z0), (x1, h, z1))))
        return out

    def outline(self) -> np.ndarray:
        """The floor's outline [P, 2] (x, z) in order round the room, the notch cut out."""
        x, z = self.size[0] / 2, self.size[1] / 2
        rect = [(-x, -z), (x, -z), (x, z), (-x, z)]
        if self.notch is None:
            return np.array(rect)
        x0, z0, x1, z1 = self.notch
        corner = (-x if x0 <= -x + 1e-9 else x, -z if z0 <= -z + 1e-9 else z)
        inner = (x1 if corner[0] < 0 else x0, z1 if corner[1] < 0 else z0)
        out = []
        for k, p in enumerate(rect):
            if p != corner:
                out.append(p)
                continue
            prev = rect[k - 1]
            if abs(prev[0] - corner[0]) < 1e-12:  # arriving along x = const
                out += [(corner[0], inner[1]), inner, (inner[0], corner[1])]
            else:
                out += [(inner[0], corner[1]), inner, (corner[0], inner[1])]
        return np.array(out)

    def inside(self, xz: np.ndarray) -> np.ndarray:
        """Whether ground points ``xz`` [..., 2] lie on the room's floor (in the rectangle, not in the notch)."""
        xz = np.asarray(xz, dtype=np.float64)
        ok = self.floor.contains(xz)
        if self.notch is not None:
            x0, z0, x1, z1 = self.notch
            ok &= ~((xz[..., 0] > x0) & (xz[..., 0] < x1) & (xz[..., 1] > z0) & (xz[..., 1] < z1))
        return ok


def _overlaps(a: Box, b: Box, gap: float) -> bool:
    return not (
        a.hi[0] + gap <= b.lo[0] or b.hi[0] + gap <= a.lo[0] or a.hi[2] + gap <= b.lo[2] or b.hi[2] + gap <= a.lo[2]
    )


def generate_room(rng: np.random.Generator, config: RoomConfig = RoomConfig(), tries: int = 60) -> Room:
    """Draw a room: size (and notch), then 3 to 8 pieces placed one by one without overlap.

    Pieces that find no free spot after ``tries`` draws are dropped; the room is redrawn
    when fewer than ``furniture_range[0]`` fit. A real asset, when drawn, is placed first.
    """
    from pets_usd.synth.assets import load_asset

    for _ in range(50):
        sx, sz = (float(v) for v in rng.uniform(*config.size_range, 2))
        notch = None
        if rng.random() < config.l_shape:
            fx, fz = rng.uniform(*config.notch_range, 2)
            cx, cz = rng.choice([-1.0, 1.0], 2)
            w, d = fx * sx, fz * sz
            x0 = -sx / 2 if cx < 0 else sx / 2 - w
            z0 = -sz / 2 if cz < 0 else sz / 2 - d
            notch = (float(x0), float(z0), float(x0 + w), float(z0 + d))
        n = int(rng.integers(config.furniture_range[0], config.furniture_range[1] + 1))
        weights = np.asarray(config.kind_weights, dtype=np.float64)
        kinds = [str(k) for k in rng.choice(KINDS, size=n, p=weights / weights.sum())]
        if config.assets and rng.random() < config.asset_prob:
            kinds = ["asset:" + config.assets[int(rng.integers(len(config.assets)))]] + kinds[1:]
        blocked = [] if notch is None else [Box((notch[0], 0.0, notch[1]), (notch[2], config.wall_height, notch[3]))]
        placed: list[Furniture] = []
        for kind in kinds:
            asset = load_asset(kind[6:]) if kind.startswith("asset:") else None
            piece = _place(kind, len(placed), placed, blocked, (sx, sz), rng, config, tries, asset)
            if piece is not None:
                placed.append(piece)
        if len(placed) >= config.furniture_range[0]:
            return Room((sx, sz), placed, config.wall_height, notch)
    raise RuntimeError("could not lay out a room")  # pragma: no cover - needs absurd config


def _place(kind, index, placed, blocked, size, rng, config, tries, asset=None) -> Furniture | None:
    from pets_usd.synth.assets import asset_piece

    sx, sz = size
    name = f"{'asset' if asset is not None else kind}_{index:02d}"
    against_wall = kind in ("sofa", "bed", "shelf") and rng.random() < 0.85
    free_yaw = not against_wall and rng.random() < config.free_yaw
    for _ in range(tries):
        turns = int(rng.integers(0, 4))
        yaw = float(rng.uniform(0, 2 * np.pi)) if free_yaw else turns * np.pi / 2
        if asset is not None:
            piece = asset_piece(asset, name, yaw)
        else:
            piece = make_furniture(kind, name, np.random.default_rng(rng.integers(2**63)), yaw)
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
        if any(_overlaps(fp, b, config.gap) for b in blocked):
            continue
        return piece
    return None


# --------------------------------------------------------------------------- USD


_BOX_QUADS = np.array(
    [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]], dtype=np.int64
)  # corner index = 4*ix + 2*iy + iz ; counter-clockwise seen from outside
CYLINDER_SEGMENTS = 24


def _part_triangles(b: Box) -> tuple[np.ndarray, np.ndarray]:
    """Points [N, 3] and outward triangles [F, 3] of one part (box or cylinder) in room coordinates."""
    lo, hi = np.asarray(b.lo), np.asarray(b.hi)
    if b.shape == "cylinder":
        n = CYLINDER_SEGMENTS
        c, r = (lo + hi) / 2, (hi[0] - lo[0]) / 2
        ang = 2 * np.pi * np.arange(n) / n
        ring = np.stack([c[0] + r * np.sin(ang), c[2] + r * np.cos(ang)], -1)  # clockwise seen from +Y
        pts = np.concatenate([np.c_[ring[:, 0], np.full(n, lo[1]), ring[:, 1]],
                              np.c_[ring[:, 0], np.full(n, hi[1]), ring[:, 1]],
                              [[c[0], lo[1], c[2]], [c[0], hi[1], c[2]]]])
        k, k1 = np.arange(n), (np.arange(n) + 1) % n
        tris = np.concatenate([
            np.stack([k, k1, k1 + n], -1), np.stack([k, k1 + n, k + n], -1),  # sides
            np.stack([np.full(n, 2 * n + 1), k1 + n, k + n], -1)[:, ::-1],  # top, facing +Y
            np.stack([np.full(n, 2 * n), k1, k], -1)[:, ::-1][:, [0, 2, 1]],  # bottom, facing -Y
        ])
    else:
        pts = np.array([(hi[0] if ix else lo[0], hi[1] if iy else lo[1], hi[2] if iz else lo[2])
                        for ix in (0, 1) for iy in (0, 1) for iz in (0, 1)], dtype=np.float64)
        tris = np.concatenate([_BOX_QUADS[:, [0, 1, 2]], _BOX_QUADS[:, [0, 2, 3]]])
    pts = pts.copy()
    pts[:, [0, 2]] = b.to_world(pts[:, [0, 2]])
    return pts, tris


def _triangles(parts: list[Box]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points, faceVertexCounts (all 3) and faceVertexIndices of the parts as one triangle mesh."""
    pts, idx, off = [], [], 0
    for b in parts:
        p, t = _part_triangles(b)
        pts.append(p)
        idx.append(t + off)
        off += len(p)
    tris = np.concatenate(idx)
    return np.concatenate(pts), np.full(len(tris), 3, dtype=np.int32), tris.ravel()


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


def _floor_mesh(room: Room) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The floor facing +Y as grids of cells of at most 0.5 m: one rectangle, or two for an L."""
    x, z = room.size
    if room.notch is None:
        return _grid_mesh((-x / 2, 0, -z / 2), (x, 0, 0), (0, 0, z))
    x0, z0, x1, z1 = room.notch
    # the full-depth band beside the notch, and the band in front of it
    if x0 <= -x / 2 + 1e-9:
        a = ((x1, 0, -z / 2), (x / 2 - x1, 0, 0), (0, 0, z))
        b = ((-x / 2, 0, z1 if z0 <= -z / 2 + 1e-9 else -z / 2), (x1 + x / 2, 0, 0), (0, 0, z - (z1 - z0)))
    else:
        a = ((-x / 2, 0, -z / 2), (x0 + x / 2, 0, 0), (0, 0, z))
        b = ((x0, 0, z1 if z0 <= -z / 2 + 1e-9 else -z / 2), (x / 2 - x0, 0, 0), (0, 0, z - (z1 - z0)))
    pa, ca, ia = _grid_mesh(*a)
    pb, cb, ib = _grid_mesh(*b)
    return np.concatenate([pa, pb]), np.concatenate([ca, cb]), np.concatenate([ia, ib + len(pa)])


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
    """An in-memory stage with ``/Room``: ``Floor``, ``Walls/*`` and ``Furniture/<piece>/Geom`` triangle meshes.

    Support surfaces are recorded in ``/Room``'s customData ``petsSurfaces``
    (name -> [height, x0, z0, x1, z1], canonical metres; a turned surface appends
    [yaw, px, pz]: the rectangle x0..x1, z0..z1 of its own frame, turned by yaw radians about
    +Y (+Z towards +X) and moved to (px, pz)) so tools can read them back with
    :func:`read_surfaces`; ``petsRoomOutline`` is the floor outline (x, z pairs, an L for an
    L-shaped room).
    """
    from pxr import Usd, UsdGeom, Vt

    from pets_usd.usd.stage import CANONICAL, new_stage, set_stage_metadata

    stage = new_stage()
    root = UsdGeom.Xform.Define(stage, "/Room")
    x, z = room.size
    # floor facing +Y, walls facing into the room, as grids of cells of at most 0.5 m
    pts, counts, idx = _floor_mesh(room)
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
    if room.notch is not None:
        x0, z0, x1, z1 = room.notch
        pts, counts, idx = _triangles([Box((x0, 0.0, z0), (x1, h, z1))])
        _define_mesh(stage, "/Room/Walls/Notch", pts, counts, idx, (0.85, 0.84, 0.8))
    UsdGeom.Scope.Define(stage, "/Room/Furniture")
    for f in room.furniture:
        prim = UsdGeom.Xform.Define(stage, f"/Room/Furniture/{f.name}").GetPrim()
        prim.SetCustomDataByKey("petsKind", f.kind)
        if f.mesh is not None:
            prim.SetCustomDataByKey("petsSource", f.source)
            pts, tris = f.mesh
            counts, idx = np.full(len(tris), 3, dtype=np.int32), np.asarray(tris).ravel()
        else:
            pts, counts, idx = _triangles([b for _, b in f.parts])
        _define_mesh(stage, f"/Room/Furniture/{f.name}/Geom", pts, counts, idx, f.color)
    surfaces = {s.name: Vt.DoubleArray(s.record()) for s in room.surfaces}
    root.GetPrim().SetCustomDataByKey("petsSurfaces", surfaces)
    root.GetPrim().SetCustomDataByKey("petsRoomSize", Vt.DoubleArray([x, z]))
    root.GetPrim().SetCustomDataByKey("petsRoomOutline", Vt.DoubleArray([float(v) for v in room.outline().ravel()]))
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
    return [Surface.from_record(name, data[name]) for name in sorted(data, key=lambda n: (n != "floor", n))]
