"""The asset layer: SkelRoot, Skeleton, skinned Mesh and material (the USD contract).

```
/Cat            SkelRoot (kind component), defaultPrim
/Cat/Skel       Skeleton: joints, bindTransforms, restTransforms; PetsLimbAPI
/Cat/Geom/Body  Mesh + SkelBindingAPI (jointIndices/jointWeights, geomBindTransform,
                skel:skinningMethod), normals, primvars:st; material binding
/Cat/Looks/Coat UsdPreviewSurface material (optionally textured)
```
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from pxr import Gf, Kind, Sdf, Usd, UsdGeom, UsdShade, UsdSkel, Vt

from pets_usd.core.errors import InputError
from pets_usd.core.geometry.mesh import fan_triangulate, vertex_normals
from pets_usd.core.species.quad import Skeleton
from pets_usd.core.species.template import CatTemplate
from pets_usd.usd.schema import (
    ATTR_LIMB_JOINTS,
    ATTR_PAW_JOINTS,
    LIMB_API,
    apply_limb_joints,
    gf_matrix,
)
from pets_usd.usd.stage import CANONICAL, new_stage, open_stage, save_stage, set_stage_metadata  # noqa: F401

SKINNING_METHODS = {"dqs": "dualQuaternion", "lbs": "classicLinear"}
DEFAULT_COAT = (0.78, 0.45, 0.18)


def _translation(t: np.ndarray) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = t
    return m


def author_skeleton(stage: Usd.Stage, path: str, skeleton: Skeleton) -> UsdSkel.Skeleton:
    """Define a Skeleton prim with joints, bind (world) and rest (local) transforms."""
    skel = UsdSkel.Skeleton.Define(stage, path)
    skel.CreateJointsAttr(skeleton.joint_paths)
    skel.CreateJointNamesAttr(list(skeleton.names))
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray([gf_matrix(_translation(p)) for p in skeleton.rest_positions]))
    skel.CreateRestTransformsAttr(Vt.Matrix4dArray([gf_matrix(_translation(t)) for t in skeleton.local_rest_translations()]))
    paths = skeleton.joint_paths
    if skeleton.limb_joints:
        apply_limb_joints(skel.GetPrim(), [paths[i] for i in skeleton.limb_joints], [paths[i] for i in skeleton.paw_joints])
    return skel


def author_preview_material(stage: Usd.Stage, path: str, color=DEFAULT_COAT, roughness: float = 0.8,
                            texture: str | None = None) -> UsdShade.Material:
    """A UsdPreviewSurface material; ``texture`` (asset path) feeds diffuseColor through UsdUVTexture."""
    material = UsdShade.Material.Define(stage, path)
    shader = UsdShade.Shader.Define(stage, f"{path}/PreviewSurface")
    shader.CreateIdAttr("UsdPreviewSurface")
    shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(float(roughness))
    shader.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(0.0)
    diffuse = shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f)
    if texture:
        reader = UsdShade.Shader.Define(stage, f"{path}/StReader")
        reader.CreateIdAttr("UsdPrimvarReader_float2")
        st_name = material.CreateInput("frame:stPrimvarName", Sdf.ValueTypeNames.String)
        st_name.Set("st")
        reader.CreateInput("varname", Sdf.ValueTypeNames.String).ConnectToSource(st_name)
        tex = UsdShade.Shader.Define(stage, f"{path}/DiffuseTexture")
        tex.CreateIdAttr("UsdUVTexture")
        tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath(texture))
        tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("sRGB")
        tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(reader.ConnectableAPI(), "result")
        tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
        diffuse.ConnectToSource(tex.ConnectableAPI(), "rgb")
    else:
        diffuse.Set(Gf.Vec3f(*color))
    material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    return material


def author_mesh(stage: Usd.Stage, path: str, points: np.ndarray, faces: np.ndarray,
                normals: np.ndarray | None = None, uvs: np.ndarray | None = None,
                color=None) -> UsdGeom.Mesh:
    """Define a triangle Mesh (rightHanded, no subdivision) with optional normals, st and displayColor."""
    mesh = UsdGeom.Mesh.Define(stage, path)
    pts = Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(points, dtype=np.float32))
    mesh.CreatePointsAttr(pts)
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(faces), 3, dtype=np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(np.ascontiguousarray(faces, dtype=np.int32).ravel()))
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateOrientationAttr(UsdGeom.Tokens.rightHanded)
    mesh.CreateExtentAttr(UsdGeom.PointBased.ComputeExtent(pts))
    if normals is not None:
        mesh.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(normals, dtype=np.float32)))
        mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
    if uvs is not None:
        st = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex)
        st.Set(Vt.Vec2fArray.FromNumpy(np.ascontiguousarray(uvs, dtype=np.float32)))
    if color is not None:
        mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set(Vt.Vec3fArray([Gf.Vec3f(*color)]))
    return mesh


def write_cat_asset(template: CatTemplate, path: str | os.PathLike, skinning: str = "dqs", force: bool = False,
                    texture: str | None = None, color=DEFAULT_COAT, source: str = "template") -> Path:
    """Write the asset layer for ``template`` (canonical frame: Y-up, metres).

    Args:
        template: skeleton, mesh and weights.
        path: output ``.usda``/``.usdc``; refused if it exists unless ``force``.
        skinning: ``"dqs"`` (``dualQuaternion``, default) or ``"lbs"`` (``classicLinear``).
        texture: optional asset path of a diffuse texture, as it should be written in the layer.
        color: diffuse colour when no texture is given (also the mesh's displayColor).
        source: provenance source string.

    Example:
        >>> import tempfile, os
        >>> from pets_usd.core.species.template import default_cat
        >>> p = write_cat_asset(default_cat(), os.path.join(tempfile.mkdtemp(), "cat.usda"))
        >>> p.name
        'cat.usda'
    """
    if skinning not in SKINNING_METHODS:
        raise ValueError(f"skinning must be one of {sorted(SKINNING_METHODS)}, not {skinning!r}")
    from pets_usd.usd.schema import Provenance, apply_provenance

    stage = new_stage()
    root = UsdSkel.Root.Define(stage, "/Cat")
    Usd.ModelAPI(root.GetPrim()).SetKind(Kind.Tokens.component)
    apply_provenance(root.GetPrim(), Provenance(model_id="template", source=source))
    skel = author_skeleton(stage, "/Cat/Skel", template.skeleton)
    UsdGeom.Scope.Define(stage, "/Cat/Geom")
    mesh = author_mesh(stage, "/Cat/Geom/Body", template.points, template.faces, template.normals, template.uvs, color)
    binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
    binding.CreateSkeletonRel().SetTargets([skel.GetPath()])
    k = template.joint_indices.shape[1]
    binding.CreateJointIndicesPrimvar(False, k).Set(Vt.IntArray.FromNumpy(np.ascontiguousarray(template.joint_indices, dtype=np.int32).ravel()))
    binding.CreateJointWeightsPrimvar(False, k).Set(Vt.FloatArray.FromNumpy(np.ascontiguousarray(template.joint_weights, dtype=np.float32).ravel()))
    binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1.0))
    binding.CreateSkinningMethodAttr(SKINNING_METHODS[skinning])
    UsdGeom.Scope.Define(stage, "/Cat/Looks")
    material = author_preview_material(stage, "/Cat/Looks/Coat", color=color, texture=texture)
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
    set_stage_metadata(stage, CANONICAL, default_prim="/Cat", comment="pets-usd cat asset")
    return save_stage(stage, path, force)


def _find_skel_root(stage: Usd.Stage, root_path: str | None, source: str) -> Usd.Prim:
    if root_path:
        prim = stage.GetPrimAtPath(root_path)
        if not prim or not prim.IsA(UsdSkel.Root):
            raise InputError(source, f"no SkelRoot at {root_path}")
        return prim
    default = stage.GetDefaultPrim()
    if default and default.IsA(UsdSkel.Root):
        return default
    for prim in stage.Traverse():
        if prim.IsA(UsdSkel.Root):
            return prim
    raise InputError(source, "no SkelRoot prim (not a pet asset)")


def read_cat_asset(path_or_stage, root_path: str | None = None) -> CatTemplate:
    """Read a pet asset (SkelRoot with a Skeleton and one skinned Mesh) into a :class:`CatTemplate`.

    The Skeleton's bind transforms must be pure translations (Lab4D's identity rest
    rotations), as every asset this project writes has.
    """
    stage = path_or_stage if isinstance(path_or_stage, Usd.Stage) else open_stage(path_or_stage)
    source = stage.GetRootLayer().identifier
    root = _find_skel_root(stage, root_path, source)
    cache = UsdSkel.Cache()
    skel_root = UsdSkel.Root(root)
    cache.Populate(skel_root, Usd.TraverseInstanceProxies())
    bindings = cache.ComputeSkelBindings(skel_root, Usd.TraverseInstanceProxies())
    if not bindings:
        raise InputError(source, f"{root.GetPath()}: no skinned mesh bound to a skeleton")
    binding = bindings[0]
    skel_prim = binding.GetSkeleton().GetPrim()
    skel = UsdSkel.Skeleton(skel_prim)
    tokens = [str(t) for t in skel.GetJointsAttr().Get() or []]
    topo = UsdSkel.Topology(tokens)
    ok, why = topo.Validate()
    if not tokens or not ok:
        raise InputError(source, f"{skel_prim.GetPath()}: invalid skeleton topology ({why})")
    binds = skel.GetBindTransformsAttr().Get()
    bind = np.stack([np.array(m).T for m in binds])
    if np.abs(bind[:, :3, :3] - np.eye(3)).max() > 1e-5:
        raise InputError(source, f"{skel_prim.GetPath()}: bind transforms must have identity rotations")
    names = tuple(t.split("/")[-1] for t in tokens)
    parents = np.array(topo.GetParentIndices(), dtype=np.int64)
    limb = paw = ()
    if LIMB_API in skel_prim.GetAppliedSchemas():
        limb = tuple(tokens.index(str(t)) for t in skel_prim.GetAttribute(ATTR_LIMB_JOINTS).Get() or [] if str(t) in tokens)
        paw = tuple(tokens.index(str(t)) for t in skel_prim.GetAttribute(ATTR_PAW_JOINTS).Get() or [] if str(t) in tokens)
    from pets_usd.core.species.quad import QUAD_LIMB_JOINTS, QUAD_NAMES, QUAD_PAW_JOINTS, QUAD_SYMMETRY

    symmetry = QUAD_SYMMETRY if names == QUAD_NAMES else ()
    if names == QUAD_NAMES and not limb:
        limb, paw = QUAD_LIMB_JOINTS, QUAD_PAW_JOINTS
    skeleton = Skeleton(names, parents, bind[:, :3, 3], symmetry, limb, paw)

    query = binding.GetSkinningTargets()[0]
    mesh = UsdGeom.Mesh(query.GetPrim())
    points = np.asarray(mesh.GetPointsAttr().Get(), dtype=np.float64)
    counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get(), dtype=np.int64)
    indices = np.asarray(mesh.GetFaceVertexIndicesAttr().Get(), dtype=np.int64)
    if len(points) == 0 or len(counts) == 0 or not np.isfinite(points).all():
        raise InputError(source, f"{mesh.GetPath()}: empty or non-finite mesh")
    faces = fan_triangulate(counts, indices)
    if faces.size and (faces.max() >= len(points) or faces.min() < 0):
        raise InputError(source, f"{mesh.GetPath()}: face indices out of range")
    xform = np.array(query.GetGeomBindTransform()).T
    points = points @ xform[:3, :3].T + xform[:3, 3]
    normals_attr = mesh.GetNormalsAttr().Get()
    normals = np.asarray(normals_attr, dtype=np.float32) if normals_attr is not None and len(normals_attr) == len(points) else vertex_normals(points, faces).astype(np.float32)
    st = UsdGeom.PrimvarsAPI(mesh).GetPrimvar("st")
    uvs = np.asarray(st.Get(), dtype=np.float32) if st and st.HasValue() and len(st.Get()) == len(points) else np.zeros((len(points), 2), np.float32)
    # a mesh without joint influences has no such primvars; Get() on a missing one raises RuntimeError
    ji_pv, jw_pv = query.GetJointIndicesPrimvar(), query.GetJointWeightsPrimvar()
    ji = ji_pv.Get() if ji_pv and ji_pv.HasValue() else None
    jw = jw_pv.Get() if jw_pv and jw_pv.HasValue() else None
    k = query.GetNumInfluencesPerComponent()
    if ji is None or jw is None or k < 1 or len(ji) != len(points) * k or len(jw) != len(ji):
        raise InputError(source, f"{mesh.GetPath()}: needs vertex-interpolated jointIndices/jointWeights")
    idx = np.asarray(ji, dtype=np.int32).reshape(-1, k)
    w = np.asarray(jw, dtype=np.float32).reshape(-1, k)
    mapper = query.GetJointMapper()
    if mapper is not None and not mapper.IsNull() and not mapper.IsIdentity():
        local_joints = [str(t) for t in query.GetJointOrder()]
        remap = np.array([tokens.index(t) for t in local_joints])
        idx = remap[idx].astype(np.int32)
    order = np.argsort(-w, axis=1, kind="stable")
    idx = np.take_along_axis(idx, order, 1)
    w = np.take_along_axis(w, order, 1)
    w = w / np.maximum(w.sum(1, keepdims=True), 1e-12)
    return CatTemplate(skeleton, points, faces.astype(np.int32), normals, uvs, idx, w.astype(np.float32))
