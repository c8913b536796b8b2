"""Read the static geometry of any USD stage as one triangle mesh in the canonical frame.

Handles UsdGeom.Mesh and the implicit gprims (Cube, Sphere, Cylinder, Capsule,
Cone, Plane, tessellated), world transforms at a time code, instance proxies
and PointInstancers, purposes (default and render; guide and proxy skipped),
visibility, payloads (loaded) and the stage's upAxis/metersPerUnit. Pets (any
prim under a SkelRoot) and explicitly excluded prims are left out.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from pxr import Usd, UsdGeom, UsdSkel

from pets_usd.core.errors import InputError
from pets_usd.core.geometry.mesh import fan_triangulate
from pets_usd.usd.stage import StageFrame

_PURPOSES = (UsdGeom.Tokens.default_, UsdGeom.Tokens.render)


@dataclass(frozen=True)
class SceneMesh:
    """Triangles in the canonical frame (Y-up, metres).

    Attributes:
        points: float64 [V, 3].
        faces: int64 [F, 3].
    """

    points: np.ndarray
    faces: np.ndarray

    @property
    def num_triangles(self) -> int:
        return len(self.faces)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.points.min(0), self.points.max(0)

    def triangles(self) -> np.ndarray:
        """Corner positions [F, 3, 3]."""
        return self.points[self.faces]

    @staticmethod
    def concat(meshes: list["SceneMesh"]) -> "SceneMesh":
        if not meshes:
            return SceneMesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))
        offsets = np.cumsum([0] + [len(m.points) for m in meshes[:-1]])
        return SceneMesh(np.concatenate([m.points for m in meshes]),
                         np.concatenate([m.faces + o for m, o in zip(meshes, offsets)]))


# --- tessellation of implicit gprims (unit shapes, then scaled) -------------------------------

def _grid_sphere(n_lat: int = 12, n_lon: int = 24) -> tuple[np.ndarray, np.ndarray]:
    lat = np.linspace(0, np.pi, n_lat + 1)
    lon = np.linspace(0, 2 * np.pi, n_lon, endpoint=False)
    pts = np.array([[np.sin(a) * np.cos(b), np.cos(a), np.sin(a) * np.sin(b)] for a in lat for b in lon])
    faces = []
    for i in range(n_lat):
        for j in range(n_lon):
            a, b = i * n_lon + j, i * n_lon + (j + 1) % n_lon
            c, d = a + n_lon, b + n_lon
            faces += [(a, b, d), (a, d, c)]
    return pts, np.array(faces)


def _cylinder(radius_bottom: float, radius_top: float, height: float, n: int = 24) -> tuple[np.ndarray, np.ndarray]:
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.stack([np.cos(ang), np.zeros(n), np.sin(ang)], 1)
    bottom = ring * radius_bottom + [0, -height / 2, 0]
    top = ring * radius_top + [0, height / 2, 0]
    pts = np.concatenate([bottom, top, [[0, -height / 2, 0], [0, height / 2, 0]]])
    faces = []
    for j in range(n):
        k = (j + 1) % n
        faces += [(j, n + j, n + k), (j, n + k, k), (2 * n, j, k), (2 * n + 1, n + k, n + j)]
    return pts, np.array(faces)


def _axis_matrix(axis: str) -> np.ndarray:
    """Rotation taking the +Y-axis unit shapes onto ``axis``."""
    if axis == "X":
        return np.array([[0.0, 1, 0], [-1, 0, 0], [0, 0, 1]])
    if axis == "Z":
        return np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]).T
    return np.eye(3)


def _gprim_triangles(prim: Usd.Prim, time) -> tuple[np.ndarray, np.ndarray] | None:
    if prim.IsA(UsdGeom.Cube):
        s = UsdGeom.Cube(prim).GetSizeAttr().Get(time) or 2.0
        c = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=np.float64) * (s / 2)
        quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
        return c, np.array([t for a, b, cc, d in quads for t in ((a, b, cc), (a, cc, d))])
    if prim.IsA(UsdGeom.Sphere):
        r = UsdGeom.Sphere(prim).GetRadiusAttr().Get(time) or 1.0
        p, f = _grid_sphere()
        return p * r, f
    if prim.IsA(UsdGeom.Capsule):
        g = UsdGeom.Capsule(prim)
        r, h = g.GetRadiusAttr().Get(time) or 0.5, g.GetHeightAttr().Get(time) or 1.0
        p, f = _grid_sphere(12, 24)
        p = p * r
        p[:, 1] += np.sign(p[:, 1]) * h / 2
        return p @ _axis_matrix(g.GetAxisAttr().Get(time) or "Z").T, f
    if prim.IsA(UsdGeom.Cylinder):
        g = UsdGeom.Cylinder(prim)
        r, h = g.GetRadiusAttr().Get(time) or 1.0, g.GetHeightAttr().Get(time) or 2.0
        p, f = _cylinder(r, r, h)
        return p @ _axis_matrix(g.GetAxisAttr().Get(time) or "Z").T, f
    if prim.IsA(UsdGeom.Cone):
        g = UsdGeom.Cone(prim)
        r, h = g.GetRadiusAttr().Get(time) or 1.0, g.GetHeightAttr().Get(time) or 2.0
        p, f = _cylinder(r, 1e-6, h)
        return p @ _axis_matrix(g.GetAxisAttr().Get(time) or "Z").T, f
    if prim.IsA(UsdGeom.Plane):
        g = UsdGeom.Plane(prim)
        w, l = g.GetWidthAttr().Get(time) or 2.0, g.GetLengthAttr().Get(time) or 2.0
        p = np.array([[-w / 2, 0, -l / 2], [w / 2, 0, -l / 2], [w / 2, 0, l / 2], [-w / 2, 0, l / 2]])
        return p @ _axis_matrix(g.GetAxisAttr().Get(time) or "Z").T, np.array([(0, 2, 1), (0, 3, 2)])
    return None


def _mesh_triangles(prim: Usd.Prim, time, source: str) -> tuple[np.ndarray, np.ndarray] | None:
    mesh = UsdGeom.Mesh(prim)
    pts = mesh.GetPointsAttr().Get(time)
    counts = mesh.GetFaceVertexCountsAttr().Get(time)
    idx = mesh.GetFaceVertexIndicesAttr().Get(time)
    if pts is None or counts is None or idx is None or len(pts) == 0 or len(counts) == 0:
        return None
    pts = np.asarray(pts, dtype=np.float64)
    counts = np.asarray(counts, dtype=np.int64)
    idx = np.asarray(idx, dtype=np.int64)
    if counts.sum() != len(idx) or (counts < 3).any():
        raise InputError(source, f"{prim.GetPath()}: faceVertexCounts do not match faceVertexIndices")
    if idx.min() < 0 or idx.max() >= len(pts):
        raise InputError(source, f"{prim.GetPath()}: face vertex index out of range")
    if not np.isfinite(pts).all():
        raise InputError(source, f"{prim.GetPath()}: non-finite points")
    faces = fan_triangulate(counts, idx)
    if mesh.GetOrientationAttr().Get(time) == UsdGeom.Tokens.leftHanded:
        faces = faces[:, ::-1]
    return pts, faces


def _prim_triangles(prim, time, source):
    if prim.IsA(UsdGeom.Mesh):
        return _mesh_triangles(prim, time, source)
    return _gprim_triangles(prim, time)


def _apply(matrix: np.ndarray, pts: np.ndarray) -> np.ndarray:
    return pts @ matrix[:3, :3].T + matrix[:3, 3]


def _np(m) -> np.ndarray:
    return np.array(m, dtype=np.float64).T


def read_scene_geometry(
    path_or_stage,
    time=None,
    exclude: tuple[str, ...] = (),
    skip_skel_roots: bool = False,
) -> SceneMesh:
    """All visible render/default geometry of a stage, as triangles in the canonical frame.

    Args:
        path_or_stage: a stage or a USD file (.usda/.usdc/.usdz).
        time: time code for transforms and points (default: earliest).
        exclude: prim paths whose subtrees are left out (e.g. the pet).
        skip_skel_roots: leave out everything under a SkelRoot (pets, characters); otherwise
            skinned meshes are posed by UsdSkel at ``time``.

    Raises:
        InputError: the file cannot be opened, has malformed meshes, or no geometry at all.
    """
    from pets_usd.usd.asset import open_stage

    stage = path_or_stage if isinstance(path_or_stage, Usd.Stage) else open_stage(path_or_stage)
    source = stage.GetRootLayer().realPath or stage.GetRootLayer().identifier
    time = Usd.TimeCode.EarliestTime() if time is None else Usd.TimeCode(time)
    frame = StageFrame.from_stage(stage)
    to_canonical = frame.stage_to_canonical()
    xcache = UsdGeom.XformCache(time)
    bcache = UsdGeom.BBoxCache(time, list(_PURPOSES))
    parts: list[SceneMesh] = []
    excluded = tuple(str(p) for p in exclude)
    it = iter(Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)))
    for prim in it:
        path = str(prim.GetPath())
        if excluded and any(path == e or path.startswith(e + "/") for e in excluded):
            it.PruneChildren()
            continue
        if prim.IsA(UsdSkel.Root):
            if not skip_skel_roots:
                parts += _skinned(prim, time, source, to_canonical, xcache)
            it.PruneChildren()
            continue
        if not prim.IsA(UsdGeom.Imageable):
            continue
        img = UsdGeom.Imageable(prim)
        purpose = img.GetPurposeAttr().Get()
        if purpose not in _PURPOSES:
            it.PruneChildren()
            continue
        if img.GetVisibilityAttr().Get(time) == UsdGeom.Tokens.invisible:
            it.PruneChildren()
            continue
        if prim.IsA(UsdGeom.PointInstancer):
            parts += _point_instancer(stage, prim, time, source, to_canonical, xcache)
            it.PruneChildren()
            continue
        tri = _prim_triangles(prim, time, source) if prim.IsA(UsdGeom.Gprim) else None
        if tri is None:
            continue
        world = to_canonical @ _np(xcache.GetLocalToWorldTransform(prim))
        parts.append(SceneMesh(_apply(world, tri[0]), tri[1]))
    del bcache
    scene = SceneMesh.concat(parts)
    if scene.num_triangles == 0:
        raise InputError(source, "the stage has no scene geometry (no visible meshes or gprims)")
    if not np.isfinite(scene.points).all():
        raise InputError(source, "scene geometry has non-finite points")
    return scene


def _skinned(prim, time, source, to_canonical, xcache) -> list[SceneMesh]:
    """Skinned meshes under a SkelRoot, posed by UsdSkel at ``time`` (unbound gprims as they are)."""
    cache = UsdSkel.Cache()
    root = UsdSkel.Root(prim)
    cache.Populate(root, Usd.TraverseInstanceProxies())
    out, bound = [], set()
    for binding in cache.ComputeSkelBindings(root, Usd.TraverseInstanceProxies()):
        skel_query = cache.GetSkelQuery(binding.GetSkeleton())
        xforms = skel_query.ComputeSkinningTransforms(time)
        skel_world = to_canonical @ _np(xcache.GetLocalToWorldTransform(binding.GetSkeleton().GetPrim()))
        for query in binding.GetSkinningTargets():
            target = query.GetPrim()
            if not target.IsA(UsdGeom.Mesh):
                continue
            tri = _mesh_triangles(target, time, source)
            if tri is None:
                continue
            bound.add(str(target.GetPath()))
            from pxr import Vt

            pts = Vt.Vec3fArray.FromNumpy(tri[0].astype(np.float32))
            if xforms is not None and query.ComputeSkinnedPoints(xforms, pts, time):
                out.append(SceneMesh(_apply(skel_world, np.asarray(pts, dtype=np.float64)), tri[1]))
            else:
                world = to_canonical @ _np(xcache.GetLocalToWorldTransform(target))
                out.append(SceneMesh(_apply(world, tri[0]), tri[1]))
    for p in Usd.PrimRange(prim, Usd.TraverseInstanceProxies()):
        if p.IsA(UsdGeom.Gprim) and str(p.GetPath()) not in bound:
            tri = _prim_triangles(p, time, source)
            if tri is not None:
                out.append(SceneMesh(_apply(to_canonical @ _np(xcache.GetLocalToWorldTransform(p)), tri[0]), tri[1]))
    return out


def _point_instancer(stage, prim, time, source, to_canonical, xcache) -> list[SceneMesh]:
    inst = UsdGeom.PointInstancer(prim)
    xforms = inst.ComputeInstanceTransformsAtTime(time, time)
    proto_idx = inst.GetProtoIndicesAttr().Get(time)
    targets = inst.GetPrototypesRel().GetTargets()
    if xforms is None or proto_idx is None or not targets:
        return []
    world = to_canonical @ _np(xcache.GetLocalToWorldTransform(prim))
    protos = []
    for target in targets:
        proto_prim = stage.GetPrimAtPath(target)
        tris = []
        proto_inv = np.linalg.inv(_np(xcache.GetLocalToWorldTransform(proto_prim)))
        for p in Usd.PrimRange(proto_prim, Usd.TraverseInstanceProxies()):
            if p.IsA(UsdGeom.Gprim):
                t = _prim_triangles(p, time, source)
                if t is not None:
                    rel = proto_inv @ _np(xcache.GetLocalToWorldTransform(p))
                    tris.append(SceneMesh(_apply(rel, t[0]), t[1]))
        protos.append(SceneMesh.concat(tris))
    out = []
    for m, pi in zip(xforms, proto_idx):
        proto = protos[pi] if 0 <= pi < len(protos) else None
        if proto is None or proto.num_triangles == 0:
            continue
        out.append(SceneMesh(_apply(world @ _np(m), proto.points), proto.faces))
    return out
