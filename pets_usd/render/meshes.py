"""USD geometry -> triangle tables the renderer can pose per frame.

A :class:`RenderMesh` holds static topology (triangles over *render vertices*,
each render vertex pointing at a USD point), per-vertex texture coordinates,
colours and normals, and a *poser* that returns the USD points in world space
at a time code: rigid meshes through their (possibly animated) world
transform, skinned meshes through UsdSkel itself
(``SkinningQuery.ComputeSkinnedPoints`` with the skeleton's
``ComputeSkinningTransforms``, honouring ``skel:skinningMethod``), then the
skeleton's world transform. No skinning maths lives here.

Meshes bound to several materials through GeomSubsets are split into one
:class:`RenderMesh` per material; they share the poser.

Kept as one module (about 590 lines) on purpose: it has one job, USD prims to posed triangle
tables, and its parts (primvar interpolation and corner indexing, gprim tessellation, posers)
all build and read the same per-corner tables; split, those internals would cross modules.
"""

from __future__ import annotations

import logging
import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from pxr import Gf, Usd, UsdGeom, UsdShade, UsdSkel

from pets_usd.core.errors import InputError
from pets_usd.core.geometry.mesh import vertex_normals

log = logging.getLogger(__name__)

TRAVERSAL = Usd.TraverseInstanceProxies(Usd.PrimIsActive & Usd.PrimIsDefined & Usd.PrimIsLoaded & ~Usd.PrimIsAbstract)


def gf_to_numpy(m: Gf.Matrix4d) -> np.ndarray:
    """Gf matrix (row-vector convention) -> float64 [4, 4] in the same convention."""
    return np.array(m, dtype=np.float64).reshape(4, 4)


def transform_points(points: np.ndarray, m_row: np.ndarray) -> np.ndarray:
    """Apply a row-vector 4x4 ``m_row`` to points [N, 3]."""
    return points @ m_row[:3, :3] + m_row[3, :3]


def transform_normals(normals: np.ndarray, m_row: np.ndarray) -> np.ndarray:
    """Apply the inverse transpose of ``m_row`` to normals [N, 3] and renormalise."""
    inv = np.linalg.inv(m_row[:3, :3])
    n = normals @ inv.T
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


def triangulate(counts: np.ndarray, indices: np.ndarray, holes: np.ndarray | None = None, left_handed: bool = False):
    """Fan-triangulate USD polygons.

    Args:
        counts: faceVertexCounts [P].
        indices: faceVertexIndices [sum(counts)].
        holes: holeIndices (faces to drop).
        left_handed: orientation == leftHanded (reverses the winding so that
            triangles are counter-clockwise, right-handed, like Mitsuba's).

    Returns:
        (corners [F, 3] indices into faceVertexIndices, face_of_triangle [F]).

    Example:
        >>> c, f = triangulate(np.array([4]), np.array([0, 1, 2, 3]))
        >>> c.tolist(), f.tolist()
        ([[0, 1, 2], [0, 2, 3]], [0, 0])
    """
    counts = np.asarray(counts, dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]) if len(counts) else np.zeros(0, np.int64)
    keep = counts >= 3
    if holes is not None and len(holes):
        keep[np.asarray(holes, dtype=np.int64)[np.asarray(holes) < len(counts)]] = False
    ntri = np.where(keep, counts - 2, 0)
    face = np.repeat(np.arange(len(counts)), ntri)
    first = np.repeat(np.cumsum(ntri) - ntri, ntri)
    k = np.arange(len(face)) - first + 1
    s = starts[face]
    corners = np.stack([s, s + k, s + k + 1], axis=1)
    if left_handed:
        corners = corners[:, [0, 2, 1]]
    return corners, face


@dataclass
class Poser:
    """World-space USD points [N, 3] of one prim at a time code."""

    prim: Usd.Prim
    local_points: np.ndarray  # [N, 3] at the default time, for static meshes
    points_vary: bool
    xform_vary: bool

    @property
    def deforming(self) -> bool:
        return self.points_vary

    @property
    def varying(self) -> bool:
        return self.points_vary or self.xform_vary

    def world_matrix(self, time: float) -> np.ndarray:
        return gf_to_numpy(UsdGeom.Xformable(self.prim).ComputeLocalToWorldTransform(Usd.TimeCode(time)))

    def points(self, time: float) -> np.ndarray:
        if self.points_vary:
            pts = np.asarray(UsdGeom.PointBased(self.prim).GetPointsAttr().Get(Usd.TimeCode(time)), dtype=np.float64)
        else:
            pts = self.local_points
        return transform_points(pts, self.world_matrix(time))


@dataclass
class SkinnedPoser(Poser):
    """Points posed by UsdSkel: skinned in skeleton space, then the skeleton's world transform."""

    skinning_query: UsdSkel.SkinningQuery = None
    skel_query: UsdSkel.SkeletonQuery = None

    @property
    def deforming(self) -> bool:
        return True

    @property
    def varying(self) -> bool:
        return True

    def points(self, time: float) -> np.ndarray:
        tc = Usd.TimeCode(time)
        pts = UsdGeom.PointBased(self.prim).GetPointsAttr().Get(tc)
        xforms = self.skel_query.ComputeSkinningTransforms(tc)
        if xforms is None or not self.skinning_query.ComputeSkinnedPoints(xforms, pts, tc):
            warnings.warn(f"{self.prim.GetPath()}: UsdSkel could not skin the mesh at time {time}; drawing it unposed")
            return super().points(time)
        skel_prim = self.skel_query.GetPrim()
        m = gf_to_numpy(UsdGeom.Xformable(skel_prim).ComputeLocalToWorldTransform(tc))
        return transform_points(np.asarray(pts, dtype=np.float64), m)


@dataclass
class RenderMesh:
    """One material's triangles of a USD gprim, ready for a Mitsuba mesh.

    Attributes:
        name: unique, Mitsuba-safe id.
        path: the USD prim path (plus ``:subset`` for GeomSubsets).
        poser: gives USD points [N, 3] in world space at a time.
        source_points: render vertex -> USD point index [V].
        triangles: [F, 3] indices into render vertices (counter-clockwise).
        point_triangles: [F, 3] the same triangles over USD points (for normals).
        uvs: [V, 2] Mitsuba uv (USD st with v flipped) or None.
        colors: [V, 3] linear displayColor per vertex, or None.
        normals: [V, 3] authored normals in the prim's local space, or None.
        smooth: whether to give Mitsuba vertex normals (else faceted).
        material: the bound UsdShade.Material or None.
        display_color: constant linear displayColor (when no per-vertex colours).
        display_opacity: constant displayOpacity.
    """

    name: str
    path: str
    poser: Poser
    source_points: np.ndarray
    triangles: np.ndarray
    point_triangles: np.ndarray
    uvs: np.ndarray | None = None
    colors: np.ndarray | None = None
    normals: np.ndarray | None = None
    smooth: bool = True
    material: UsdShade.Material | None = None
    display_color: tuple[float, float, float] = (0.18, 0.18, 0.18)
    display_opacity: float = 1.0
    extras: dict = field(default_factory=dict)

    @property
    def vertex_count(self) -> int:
        return len(self.source_points)

    def world_positions(self, time: float, points: np.ndarray | None = None) -> np.ndarray:
        """Render-vertex positions [V, 3] in world space at ``time``."""
        pts = self.poser.points(time) if points is None else points
        return pts[self.source_points]

    def world_normals(self, time: float, points: np.ndarray | None = None) -> np.ndarray | None:
        """Render-vertex normals [V, 3] in world space, or None for faceted shading."""
        if not self.smooth:
            return None
        if self.normals is not None and not self.poser.deforming:
            return transform_normals(self.normals, self.poser.world_matrix(time))
        pts = self.poser.points(time) if points is None else points
        return vertex_normals(pts, self.point_triangles)[self.source_points]


def _primvar(mesh_prim: Usd.Prim, name: str):
    pv = UsdGeom.PrimvarsAPI(mesh_prim).GetPrimvar(name)
    if pv and pv.HasValue():
        return pv
    return None


def _corner_values(pv, time, corners, face, fvi, n_points, n_faces):
    """Expand a primvar to per triangle-corner values [F, 3, C], or None if malformed."""
    vals = pv.ComputeFlattened(Usd.TimeCode(time))
    if vals is None:
        return None
    vals = np.asarray(vals, dtype=np.float64)
    if vals.ndim == 1:
        vals = vals[:, None]
    interp = pv.GetInterpolation()
    if interp == UsdGeom.Tokens.constant:
        if len(vals) < 1:
            return None
        return np.broadcast_to(vals[0], corners.shape + (vals.shape[1],)).copy()
    if interp in (UsdGeom.Tokens.vertex, UsdGeom.Tokens.varying):
        if len(vals) < n_points:
            return None
        return vals[fvi[corners]]
    if interp == UsdGeom.Tokens.faceVarying:
        if len(vals) < len(fvi):
            return None
        return vals[corners]
    if interp == UsdGeom.Tokens.uniform:
        if len(vals) < n_faces:
            return None
        return np.repeat(vals[face][:, None, :], 3, axis=1)
    return None


def find_st_name(prim: Usd.Prim, preferred: str | None = None) -> str | None:
    """Name of the texture-coordinate primvar: ``preferred``, ``st``, or the first texCoord2f one."""
    api = UsdGeom.PrimvarsAPI(prim)
    for name in (preferred, "st", "st0", "UVMap", "uv"):
        if name and api.HasPrimvar(name):
            return name
    for pv in api.GetPrimvarsWithValues():
        tn = pv.GetTypeName()
        if tn.role == "TextureCoordinate" or str(tn.scalarType) in ("texCoord2f", "texCoord2d"):
            return pv.GetPrimvarName()
    return None


def _sanitize(path: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in path).strip("_") or "mesh"


def _material_st_name(material: UsdShade.Material | None) -> str | None:
    """The primvar a material's UsdPrimvarReader_float2 reads (for its textures), if any."""
    if material is None:
        return None
    for prim in Usd.PrimRange(material.GetPrim()):
        shader = UsdShade.Shader(prim)
        if shader and str(shader.GetIdAttr().Get() or "").startswith("UsdPrimvarReader_float2"):
            inp = shader.GetInput("varname")
            if inp:
                attrs = inp.GetValueProducingAttributes()  # follows connections to material inputs
                value = attrs[0].Get() if attrs else inp.Get()
                if value:
                    return str(value)
    return None


def _bound_material(prim: Usd.Prim) -> UsdShade.Material | None:
    mat, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial(UsdShade.Tokens.preview)
    return mat if mat and mat.GetPrim().IsValid() else None


def mesh_tables(
    prim: Usd.Prim,
    points: np.ndarray,
    counts: np.ndarray,
    indices: np.ndarray,
    time: float,
    poser: Poser,
    holes=None,
    left_handed: bool = False,
    smooth: bool = True,
    normals_pv=None,
) -> list[RenderMesh]:
    """Build the :class:`RenderMesh` parts of one polygonal prim (one per bound material)."""
    path = str(prim.GetPath())
    fvi = np.asarray(indices, dtype=np.int64)
    n_points = len(points)
    if len(fvi) and (fvi.min() < 0 or fvi.max() >= n_points):
        raise ValueError(f"{path}: faceVertexIndices out of range of {n_points} points")
    if int(np.sum(counts)) != len(fvi):
        raise ValueError(f"{path}: faceVertexCounts sum {int(np.sum(counts))} != {len(fvi)} faceVertexIndices")
    corners, face = triangulate(counts, fvi, holes, left_handed)
    n_faces = len(counts)
    if len(corners) == 0:
        return []

    # Material partition: GeomSubsets with a material binding, the rest on the prim's material.
    parts: list[tuple[str, np.ndarray, UsdShade.Material | None]] = []
    assigned = np.zeros(n_faces, bool)
    if prim.IsA(UsdGeom.Imageable):
        for subset in UsdShade.MaterialBindingAPI(prim).GetMaterialBindSubsets():
            face_ids = np.asarray(subset.GetIndicesAttr().Get(Usd.TimeCode(time)) or [], dtype=np.int64)
            face_ids = face_ids[(face_ids >= 0) & (face_ids < n_faces)]
            mask = np.zeros(n_faces, bool)
            mask[face_ids] = True
            mask &= ~assigned
            assigned |= mask
            if mask.any():
                parts.append((f"{path}:{subset.GetPrim().GetName()}", mask, _bound_material(subset.GetPrim())))
    rest = ~assigned
    if rest.any():
        parts.insert(0, (path, rest, _bound_material(prim)))

    colour_pv = _primvar(prim, "displayColor")
    opacity_pv = _primvar(prim, "displayOpacity")
    out: list[RenderMesh] = []
    for part_path, face_mask, material in parts:
        tri_keep = face_mask[face]
        c, f = corners[tri_keep], face[tri_keep]
        columns = [fvi[c][..., None].astype(np.float64)]
        uv = col = nrm = None
        st_name = find_st_name(prim, _material_st_name(material))
        if st_name:
            uv = _corner_values(_primvar(prim, st_name), time, c, f, fvi, n_points, n_faces)
            if uv is not None:
                uv = uv[..., :2]
                columns.append(uv)
        display_color = (0.18, 0.18, 0.18)
        if colour_pv is not None:
            cv = _corner_values(colour_pv, time, c, f, fvi, n_points, n_faces)
            if cv is not None and cv.shape[-1] >= 3:
                if colour_pv.GetInterpolation() == UsdGeom.Tokens.constant:
                    display_color = tuple(float(x) for x in cv.reshape(-1, cv.shape[-1])[0, :3])
                else:
                    col = cv[..., :3]
                    columns.append(col)
        display_opacity = 1.0
        if opacity_pv is not None:
            ov = np.asarray(opacity_pv.ComputeFlattened(Usd.TimeCode(time)) or [1.0], dtype=np.float64)
            display_opacity = float(np.clip(ov.mean(), 0.0, 1.0)) if len(ov) else 1.0
        if smooth and normals_pv is not None:
            nv = _corner_values(normals_pv, time, c, f, fvi, n_points, n_faces)
            if nv is not None and nv.shape[-1] == 3:
                nrm = nv
                columns.append(nrm)
        # Weld corners that agree on every attribute into one render vertex.
        table = np.concatenate([x.reshape(len(c) * 3, -1) for x in columns], axis=1)
        uniq, inverse = np.unique(np.round(table, 7), axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        first = np.zeros(len(uniq), np.int64)
        first[inverse[::-1]] = np.arange(len(inverse))[::-1]
        flat = lambda a: None if a is None else a.reshape(len(c) * 3, -1)[first]  # noqa: E731
        uvs = flat(uv)
        if uvs is not None:
            uvs = np.stack([uvs[:, 0], 1.0 - uvs[:, 1]], axis=1)
        mesh = RenderMesh(
            name=_sanitize(part_path),
            path=part_path,
            poser=poser,
            source_points=fvi[c].reshape(-1)[first],
            triangles=inverse.reshape(-1, 3),
            point_triangles=fvi[c],
            uvs=uvs,
            colors=flat(col),
            normals=flat(nrm),
            smooth=smooth,
            material=material,
            display_color=display_color,
            display_opacity=display_opacity,
        )
        out.append(mesh)
    return out


def _cube(size: float):
    h = size / 2.0
    pts = np.array([[x, y, z] for x in (-h, h) for y in (-h, h) for z in (-h, h)], dtype=np.float64)
    quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    return pts, np.full(6, 4), np.array(quads).reshape(-1), False


def _sphere(radius: float, nu: int = 32, nv: int = 16):
    pts = [[0.0, 0.0, radius]]
    for j in range(1, nv):
        th = math.pi * j / nv
        for i in range(nu):
            ph = 2 * math.pi * i / nu
            pts.append([radius * math.sin(th) * math.cos(ph), radius * math.sin(th) * math.sin(ph), radius * math.cos(th)])
    pts.append([0.0, 0.0, -radius])
    counts, idx = [], []
    for i in range(nu):
        counts.append(3)
        idx += [0, 1 + (i + 1) % nu, 1 + i][::-1]
    for j in range(nv - 2):
        for i in range(nu):
            a, b = 1 + j * nu + i, 1 + j * nu + (i + 1) % nu
            counts.append(4)
            idx += [a, a + nu, b + nu, b]
    last = len(pts) - 1
    for i in range(nu):
        counts.append(3)
        idx += [last, 1 + (nv - 2) * nu + (i + 1) % nu, 1 + (nv - 2) * nu + i]
    return np.array(pts), np.array(counts), np.array(idx), True


def _lathe(profile: list[tuple[float, float]], nu: int = 32):
    """Surface of revolution about +Z of a (radius, z) profile, capped where the radius is 0 at the ends."""
    pts, counts, idx = [], [], []
    rings = []
    for r, z in profile:
        if r <= 0:
            rings.append([len(pts)])
            pts.append([0.0, 0.0, z])
        else:
            rings.append(list(range(len(pts), len(pts) + nu)))
            pts += [[r * math.cos(2 * math.pi * i / nu), r * math.sin(2 * math.pi * i / nu), z] for i in range(nu)]
    for a, b in zip(rings[:-1], rings[1:]):
        for i in range(nu):
            if len(a) == 1 and len(b) == 1:
                continue
            if len(a) == 1:
                counts.append(3)
                idx += [a[0], b[(i + 1) % nu], b[i]]
            elif len(b) == 1:
                counts.append(3)
                idx += [a[i], a[(i + 1) % nu], b[0]]
            else:
                counts.append(4)
                idx += [a[i], a[(i + 1) % nu], b[(i + 1) % nu], b[i]]
    return np.array(pts, float), np.array(counts), np.array(idx)


def _axis_matrix(axis: str) -> np.ndarray:
    """Rotation [3, 3] (row vectors) taking +Z to the gprim's axis."""
    if axis == "X":
        return np.array([[0, 1.0, 0], [0, 0, 1.0], [1.0, 0, 0]])
    if axis == "Y":
        return np.array([[0, 0, 1.0], [1.0, 0, 0], [0, 1.0, 0]])
    return np.eye(3)


def _gprim_geometry(prim: Usd.Prim, time: float):
    """Tessellated (points, counts, indices, smooth) of a Cube, Sphere, Cylinder, Cone or Plane gprim."""
    tc = Usd.TimeCode(time)

    def get(name, default):
        attr = prim.GetAttribute(name)
        v = attr.Get(tc) if attr else None
        return default if v is None else v

    if prim.IsA(UsdGeom.Cube):
        return _cube(float(get("size", 2.0)))
    if prim.IsA(UsdGeom.Sphere):
        return _sphere(float(get("radius", 1.0)))
    if prim.IsA(UsdGeom.Cylinder) or prim.IsA(UsdGeom.Cone):
        h, r = float(get("height", 2.0)), float(get("radius", 1.0))
        if prim.IsA(UsdGeom.Cone):
            prof = [(0.0, -h / 2), (r, -h / 2), (0.0, h / 2)]
        else:
            prof = [(0.0, -h / 2), (r, -h / 2), (r, h / 2), (0.0, h / 2)]
        pts, counts, idx = _lathe(prof)
        return pts @ _axis_matrix(str(get("axis", "Z"))), counts, idx, False
    if prim.GetTypeName() == "Plane":
        w, length = float(get("width", 2.0)) / 2, float(get("length", 2.0)) / 2
        pts = np.array([[-w, -length, 0], [w, -length, 0], [w, length, 0], [-w, length, 0]], float)
        return pts @ _axis_matrix(str(get("axis", "Z"))), np.array([4]), np.arange(4), False
    return None


def xform_varies(prim: Usd.Prim) -> bool:
    """Whether the world transform of ``prim`` (its own or an ancestor's ops) is time-sampled."""
    p = prim
    while p and not p.IsPseudoRoot():
        x = UsdGeom.Xformable(p)
        if x and x.TransformMightBeTimeVarying():
            return True
        p = p.GetParent()
    return False


def _renderable(prim: Usd.Prim, time: float) -> bool:
    img = UsdGeom.Imageable(prim)
    if img.ComputeVisibility(Usd.TimeCode(time)) == UsdGeom.Tokens.invisible:
        return False
    return img.ComputePurpose() in (UsdGeom.Tokens.default_, UsdGeom.Tokens.render)


def skinning_targets(stage: Usd.Stage) -> dict[str, SkinnedPoser]:
    """Skinned-mesh posers of every SkelRoot on the stage, keyed by mesh path."""
    cache = UsdSkel.Cache()
    out: dict[str, SkinnedPoser] = {}
    for prim in stage.Traverse(TRAVERSAL):
        if not prim.IsA(UsdSkel.Root):
            continue
        root = UsdSkel.Root(prim)
        cache.Populate(root, TRAVERSAL)
        for binding in cache.ComputeSkelBindings(root, TRAVERSAL):
            skel_query = cache.GetSkelQuery(binding.GetSkeleton())
            if not skel_query:
                continue
            for sq in binding.GetSkinningTargets():
                target = sq.GetPrim()
                if not target.IsA(UsdGeom.PointBased):
                    continue
                if sq.HasBlendShapes():
                    warnings.warn(f"{target.GetPath()}: blend shapes are not rendered (skinning only)")
                out[str(target.GetPath())] = SkinnedPoser(
                    prim=target, local_points=np.zeros((0, 3)), points_vary=True, xform_vary=True,
                    skinning_query=sq, skel_query=skel_query,
                )
    return out


def _stage_source(stage: Usd.Stage) -> str:
    layer = stage.GetRootLayer()
    return layer.realPath or layer.identifier


def collect_meshes(stage: Usd.Stage, time: float) -> list[RenderMesh]:
    """Every renderable UsdGeom.Mesh (and Cube/Sphere gprim) of the stage as :class:`RenderMesh` parts."""
    skinned = skinning_targets(stage)
    out: list[RenderMesh] = []
    names: set[str] = set()
    tc = Usd.TimeCode(time)
    unsupported: set[str] = set()
    for prim in stage.Traverse(TRAVERSAL):
        if prim.IsA(UsdGeom.PointInstancer):
            unsupported.add("PointInstancer")
        if not prim.IsA(UsdGeom.Gprim):
            continue
        if not _renderable(prim, time):
            continue
        if prim.IsA(UsdGeom.Mesh):
            mesh = UsdGeom.Mesh(prim)
            pts = mesh.GetPointsAttr().Get(tc)
            counts = mesh.GetFaceVertexCountsAttr().Get(tc)
            idx = mesh.GetFaceVertexIndicesAttr().Get(tc)
            if not pts or counts is None or idx is None:
                continue
            points = np.asarray(pts, dtype=np.float64)
            left = mesh.GetOrientationAttr().Get() == UsdGeom.Tokens.leftHanded
            normals_pv = _primvar(prim, "normals")
            if normals_pv is None and mesh.GetNormalsAttr().HasValue():
                normals_pv = _NormalsAttrPrimvar(mesh)
            scheme = mesh.GetSubdivisionSchemeAttr().Get()
            smooth = normals_pv is not None or scheme != UsdGeom.Tokens.none
            holes = mesh.GetHoleIndicesAttr().Get(tc)
            poser = skinned.get(str(prim.GetPath())) or Poser(
                prim, points, mesh.GetPointsAttr().ValueMightBeTimeVarying(), xform_varies(prim)
            )
            if isinstance(poser, SkinnedPoser):
                poser.local_points = points
            geom = (points, np.asarray(counts), np.asarray(idx), holes, left, smooth, normals_pv)
        else:
            g = _gprim_geometry(prim, time)
            if g is None:
                unsupported.add(prim.GetTypeName())
                continue
            points, counts, idx, smooth = g
            poser = Poser(prim, points, False, xform_varies(prim))
            geom = (points, counts, idx, None, False, smooth, None)
        if not np.isfinite(np.asarray(geom[0], dtype=np.float64)).all():
            raise InputError(_stage_source(stage), f"{prim.GetPath()}: non-finite points")
        try:
            parts = mesh_tables(prim, geom[0], geom[1], geom[2], time, poser, geom[3], geom[4], geom[5], geom[6])
        except ValueError as exc:
            raise InputError(_stage_source(stage), f"malformed mesh {exc}") from None
        for part in parts:
            base, k = part.name, 1
            while part.name in names:
                k += 1
                part.name = f"{base}_{k}"
            names.add(part.name)
            out.append(part)
    if unsupported:
        warnings.warn(f"not rendered (unsupported gprim types): {', '.join(sorted(unsupported))}")
    return out


class _NormalsAttrPrimvar:
    """Adapts the ``normals`` attribute (not a primvar) to the primvar calls used above."""

    def __init__(self, mesh: UsdGeom.Mesh):
        self._attr = mesh.GetNormalsAttr()
        self._interp = mesh.GetNormalsInterpolation()

    def ComputeFlattened(self, time):  # noqa: N802 (USD spelling)
        return self._attr.Get(time)

    def GetInterpolation(self):  # noqa: N802
        return self._interp
