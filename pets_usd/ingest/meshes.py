"""Mesh files (OBJ, PLY, GLB/glTF, STL) -> a static USD scene layer.

Each geometry of the file becomes a ``UsdGeom.Mesh`` under ``/<prim>/Geom`` with its
node transform baked into the points; a file's materials become UsdPreviewSurface
materials under ``/<prim>/Looks`` (base colour, roughness, metallic, and a base
colour texture written as PNG beside the layer), vertex colours become
``primvars:displayColor`` (and ``displayOpacity``) read by a material through a
``UsdPrimvarReader_float3``.

The layer keeps the file's own numbers: its ``upAxis`` and ``metersPerUnit`` are the
``up`` / ``units`` the user states (glTF is Y-up metres by its specification), so
nothing is resampled; readers convert through :class:`pets_usd.usd.stage.StageFrame`.

Example:
    >>> import pathlib, tempfile
    >>> from pets_usd.ingest.meshes import import_mesh
    >>> from pets_usd.usd.validate import validate_layer
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "tile.obj").write_text("v 0 0 0\\nv 1 0 0\\nv 1 0 1\\nv 0 0 1\\nf 1 2 3 4\\n")
    >>> layer = import_mesh(d / "tile.obj", d / "tile.usda", up="y", units="cm")
    >>> layer.name, validate_layer(layer)
    ('tile.usda', [])
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pets_usd.core.errors import InputError

SUPPORTED_SUFFIXES = (".obj", ".ply", ".glb", ".gltf", ".stl")


@dataclass
class MaterialInfo:
    """A surface description independent of the file format.

    Attributes:
        name: material name from the file.
        diffuse: base colour RGB in [0, 1].
        opacity: 1 = opaque.
        roughness, metallic: PBR factors.
        texture: base colour image as uint8 array [H, W, 3|4], or None.
    """

    name: str
    diffuse: tuple[float, float, float] = (0.18, 0.18, 0.18)
    opacity: float = 1.0
    roughness: float = 0.6
    metallic: float = 0.0
    texture: np.ndarray | None = None


@dataclass
class ImportedMesh:
    """One triangle mesh in the file's axes and units.

    Attributes:
        name: geometry name (made a valid USD identifier on writing).
        points: float64 [V, 3].
        faces: int [F, 3].
        normals: float [V, 3] or None.
        uvs: float [V, 2] or None (vertex-interpolated ``st``).
        colors: float RGBA [V, 4] in [0, 1] or None (vertex colours).
        material: surface or None.
    """

    name: str
    points: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None = None
    uvs: np.ndarray | None = None
    colors: np.ndarray | None = None
    material: MaterialInfo | None = None
    extra: dict = field(default_factory=dict)


def _is_trimesh_placeholder(mat) -> bool:
    """Whether ``mat`` is the material trimesh makes up for a file that has UVs and none of its
    own (``trimesh.visual.material.empty_material``: its 2x2 sRGB 100 image; a PLY, for one,
    cannot name a material). Written out, it would darken the whole mesh to albedo 0.05."""
    from trimesh.visual.material import SimpleMaterial, color_image

    image = getattr(mat, "image", None)
    if not isinstance(mat, SimpleMaterial) or image is None:
        return False
    arr, placeholder = np.asarray(image), np.asarray(color_image())
    return arr.shape == placeholder.shape and bool((arr == placeholder).all())


def _material_from_trimesh(visual, name: str) -> MaterialInfo | None:
    mat = getattr(visual, "material", None)
    if mat is None or _is_trimesh_placeholder(mat):
        return None
    info = MaterialInfo(name=getattr(mat, "name", None) or name)
    image = None
    base = getattr(mat, "baseColorFactor", None)
    if base is not None:  # PBRMaterial (glTF)
        base = np.asarray(base, dtype=np.float64).ravel()
        base = base / 255.0 if base.max() > 1.0 else base
        info.diffuse = tuple(float(c) for c in base[:3])
        if base.size > 3:
            info.opacity = float(base[3])
        if getattr(mat, "roughnessFactor", None) is not None:
            info.roughness = float(mat.roughnessFactor)
        if getattr(mat, "metallicFactor", None) is not None:
            info.metallic = float(mat.metallicFactor)
        image = getattr(mat, "baseColorTexture", None)
    else:  # SimpleMaterial (OBJ/MTL)
        diffuse = getattr(mat, "diffuse", None)
        if diffuse is not None:
            d = np.asarray(diffuse, dtype=np.float64).ravel() / 255.0
            info.diffuse = tuple(float(c) for c in d[:3])
            if d.size > 3:
                info.opacity = float(d[3])
        image = getattr(mat, "image", None)
    if image is not None:
        arr = np.asarray(image.convert("RGBA") if hasattr(image, "convert") else image)
        if arr.ndim == 3 and arr.shape[2] == 4 and (arr[..., 3] == 255).all():
            arr = arr[..., :3]
        info.texture = np.ascontiguousarray(arr.astype(np.uint8))
    return info


def load_mesh_file(path: str | os.PathLike) -> list[ImportedMesh]:
    """Read every triangle mesh of an OBJ/PLY/GLB/glTF/STL file, node transforms baked.

    Raises:
        InputError: the file is missing, of an unknown type, unreadable or holds no triangles.

    Example:
        >>> import pathlib, tempfile
        >>> obj = pathlib.Path(tempfile.mkdtemp()) / "tile.obj"
        >>> _ = obj.write_text("v 0 0 0\\nv 1 0 0\\nv 1 0 1\\nv 0 0 1\\nf 1 2 3 4\\n")
        >>> meshes = load_mesh_file(obj)
        >>> meshes[0].points.shape, meshes[0].faces.tolist()   # the quad as two triangles
        ((4, 3), [[0, 1, 2], [2, 3, 0]])
    """
    import trimesh

    path = Path(path)
    if not path.is_file():
        raise InputError(path, "no such file")
    if path.suffix.lower() not in SUPPORTED_SUFFIXES:
        raise InputError(path, f"unsupported mesh type {path.suffix!r} (expected one of {', '.join(SUPPORTED_SUFFIXES)})")
    try:
        loaded = trimesh.load(str(path), force="scene", process=False, maintain_order=True)
    except Exception as exc:  # trimesh raises many types on malformed files
        raise InputError(path, f"cannot read mesh ({type(exc).__name__}: {exc})".splitlines()[0]) from None
    out: list[ImportedMesh] = []
    for node in loaded.graph.nodes_geometry:
        transform, geom_name = loaded.graph[node]
        geom = loaded.geometry[geom_name]
        if not isinstance(geom, trimesh.Trimesh) or len(geom.faces) == 0:
            continue
        points = np.asarray(geom.vertices, dtype=np.float64)
        transform = np.asarray(transform, dtype=np.float64)
        points = points @ transform[:3, :3].T + transform[:3, 3]
        if not np.isfinite(points).all():
            raise InputError(path, f"mesh {geom_name!r} has non-finite vertex positions")
        faces = np.asarray(geom.faces, dtype=np.int64)
        normals = None
        if "vertex_normals" in geom._cache or getattr(geom, "_vertex_normals_loaded", False):
            normals = np.asarray(geom.vertex_normals)
        else:
            normals = np.asarray(geom.vertex_normals)  # computed from faces when the file has none
        normal_m = np.linalg.inv(transform[:3, :3]).T
        normals = normals @ normal_m.T
        normals = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        uvs = colors = material = None
        visual = geom.visual
        kind = getattr(visual, "kind", None)
        if kind == "texture":
            uv = getattr(visual, "uv", None)
            if uv is not None and len(uv) == len(points):
                uvs = np.asarray(uv, dtype=np.float64)
            material = _material_from_trimesh(visual, geom_name)
        elif kind == "vertex":
            colors = np.asarray(visual.vertex_colors, dtype=np.float64) / 255.0
        elif kind == "face":
            # Per-face colours: USD takes them as uniform displayColor.
            material = None
            colors = None
            fc = np.asarray(visual.face_colors, dtype=np.float64) / 255.0
            out.append(ImportedMesh(str(geom_name), points, faces, normals, None, None, None, {"face_colors": fc}))
            continue
        out.append(ImportedMesh(str(geom_name), points, faces, normals, uvs, colors, material))
    if not out:
        raise InputError(path, "holds no triangle mesh")
    return out


_IDENT = re.compile(r"[^A-Za-z0-9_]")


def usd_identifier(name: str, taken: set[str]) -> str:
    """A valid, unused USD prim name made from ``name``.

    Example:
        >>> usd_identifier("9 lives.obj", set())
        '_9_lives_obj'
    """
    ident = _IDENT.sub("_", name) or "Mesh"
    if ident[0].isdigit():
        ident = "_" + ident
    base, i = ident, 1
    while ident in taken:
        ident = f"{base}_{i}"
        i += 1
    taken.add(ident)
    return ident


def _write_texture(image: np.ndarray, path: Path, force: bool) -> None:
    import imageio.v3 as iio

    from pets_usd.core.io import atomic_path

    with atomic_path(path, force) as tmp:
        iio.imwrite(tmp, image)


def _preview_material(stage, material_path: str):
    """Define a Material with a UsdPreviewSurface shader (and its Looks scope) -> (material, shader)."""
    from pxr import UsdGeom, UsdShade

    looks = material_path.rsplit("/", 1)[0]
    if not stage.GetPrimAtPath(looks):
        UsdGeom.Scope.Define(stage, looks)
    mat = UsdShade.Material.Define(stage, material_path)
    surf = UsdShade.Shader.Define(stage, f"{material_path}/PreviewSurface")
    surf.CreateIdAttr("UsdPreviewSurface")
    return mat, surf


def author_meshes(stage, root_path: str, meshes: list[ImportedMesh], texture_dir: Path | None = None,
                  texture_ref_dir: str = ".", force: bool = False) -> list[Path]:
    """Author ``meshes`` under ``root_path`` (``Geom`` and ``Looks`` children) on ``stage``.

    Args:
        stage: an open stage whose metadata the caller sets.
        root_path: an Xform prim path, e.g. ``/Scene``.
        meshes: what :func:`load_mesh_file` returned (points already in the stage's units).
        texture_dir: where base-colour textures are written (None: textures are dropped).
        texture_ref_dir: how the layer refers to ``texture_dir`` (relative asset path).
        force: overwrite existing texture files.

    Returns:
        The texture files written.
    """
    from pxr import Gf, Sdf, UsdGeom, UsdShade, Vt

    UsdGeom.Xform.Define(stage, root_path)
    UsdGeom.Scope.Define(stage, f"{root_path}/Geom")
    taken: set[str] = set()
    written: list[Path] = []
    for mesh in meshes:
        name = usd_identifier(mesh.name, taken)
        prim = UsdGeom.Mesh.Define(stage, f"{root_path}/Geom/{name}")
        pts = mesh.points.astype(np.float32)
        prim.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(pts))
        prim.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(mesh.faces), 3, dtype=np.int32)))
        prim.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(mesh.faces.astype(np.int32).ravel()))
        prim.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        prim.CreateOrientationAttr(UsdGeom.Tokens.rightHanded)
        prim.CreateExtentAttr([Gf.Vec3f(*map(float, pts.min(0))), Gf.Vec3f(*map(float, pts.max(0)))])
        if mesh.normals is not None:
            prim.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(mesh.normals.astype(np.float32)))
            prim.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
        pv_api = UsdGeom.PrimvarsAPI(prim)
        if mesh.uvs is not None:
            st = pv_api.CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex)
            st.Set(Vt.Vec2fArray.FromNumpy(mesh.uvs.astype(np.float32)))
        material_path = None
        if mesh.colors is not None or "face_colors" in mesh.extra:
            if mesh.colors is not None:
                rgba, interp = mesh.colors, UsdGeom.Tokens.vertex
            else:
                rgba, interp = mesh.extra["face_colors"], UsdGeom.Tokens.uniform
            dc = prim.CreateDisplayColorPrimvar(interp)
            dc.Set(Vt.Vec3fArray.FromNumpy(rgba[:, :3].astype(np.float32)))
            if rgba.shape[1] > 3 and (rgba[:, 3] < 1.0).any():
                op = prim.CreateDisplayOpacityPrimvar(interp)
                op.Set(Vt.FloatArray.FromNumpy(rgba[:, 3].astype(np.float32)))
            material_path = f"{root_path}/Looks/{name}_vertexColor"
            mat, surf = _preview_material(stage, material_path)
            reader = UsdShade.Shader.Define(stage, f"{material_path}/DisplayColor")
            reader.CreateIdAttr("UsdPrimvarReader_float3")
            reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set("displayColor")
            reader.CreateInput("fallback", Sdf.ValueTypeNames.Float3).Set(Gf.Vec3f(0.18, 0.18, 0.18))
            surf.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
                reader.ConnectableAPI(), "result", UsdShade.AttributeType.Output, Sdf.ValueTypeNames.Float3)
            surf.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(0.6)
            mat.CreateSurfaceOutput().ConnectToSource(surf.ConnectableAPI(), "surface")
        elif mesh.material is not None:
            info = mesh.material
            material_path = f"{root_path}/Looks/{usd_identifier(info.name, taken)}"
            mat, surf = _preview_material(stage, material_path)
            surf.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(float(info.roughness))
            surf.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(float(info.metallic))
            if info.opacity < 1.0:
                surf.CreateInput("opacity", Sdf.ValueTypeNames.Float).Set(float(info.opacity))
            if info.texture is not None and texture_dir is not None and mesh.uvs is not None:
                tex_name = f"{name}_baseColor.png"
                _write_texture(info.texture, texture_dir / tex_name, force)
                written.append(texture_dir / tex_name)
                st_reader = UsdShade.Shader.Define(stage, f"{material_path}/STReader")
                st_reader.CreateIdAttr("UsdPrimvarReader_float2")
                st_reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set("st")
                tex = UsdShade.Shader.Define(stage, f"{material_path}/BaseColorTexture")
                tex.CreateIdAttr("UsdUVTexture")
                tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(f"{texture_ref_dir}/{tex_name}")
                tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("sRGB")
                tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(
                    st_reader.ConnectableAPI(), "result", UsdShade.AttributeType.Output, Sdf.ValueTypeNames.Float2)
                tex.CreateInput("scale", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(*info.diffuse, 1.0))
                surf.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
                    tex.ConnectableAPI(), "rgb", UsdShade.AttributeType.Output, Sdf.ValueTypeNames.Float3)
            else:
                surf.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*info.diffuse))
            mat.CreateSurfaceOutput().ConnectToSource(surf.ConnectableAPI(), "surface")
        if material_path is not None:
            binding = UsdShade.MaterialBindingAPI.Apply(prim.GetPrim())
            binding.Bind(UsdShade.Material(stage.GetPrimAtPath(material_path)))
    return written


def write_scene_layer(meshes: list[ImportedMesh], path: str | os.PathLike, frame=None, prim_name: str = "Scene",
                      force: bool = False, comment: str | None = None) -> Path:
    """Write ``meshes`` as a static scene layer at ``path``.

    Args:
        meshes: geometry in the units/axes ``frame`` describes.
        path: output ``.usda``/``.usdc``; textures go to ``<stem>_textures/`` beside it.
        frame: :class:`pets_usd.usd.stage.StageFrame` of the numbers (default canonical).
        prim_name: the defaultPrim (an Xform, kind ``assembly``).
        force: overwrite existing files.

    Returns:
        ``path``. On failure no layer is left and written textures are removed.
    """
    from pxr import Kind, Usd

    from pets_usd.core.io import check_writable, rollback_on_error
    from pets_usd.usd.stage import CANONICAL, new_stage, save_stage, set_stage_metadata

    path = Path(path)
    check_writable(path, force)
    frame = frame or CANONICAL
    stage = new_stage()
    root = f"/{prim_name}"
    tex_dir = path.parent / f"{path.stem}_textures"
    with rollback_on_error([tex_dir]) as written:
        written.extend(author_meshes(stage, root, meshes, tex_dir, f"./{tex_dir.name}", force))
        Usd.ModelAPI(stage.GetPrimAtPath(root)).SetKind(Kind.Tokens.assembly)
        set_stage_metadata(stage, frame, default_prim=root, comment=comment)
        save_stage(stage, path, force)
    return path


def import_mesh(path: str | os.PathLike, out: str | os.PathLike, up: str = "y", units: str = "m",
                force: bool = False) -> Path:
    """Import a mesh file as a static scene layer (``pets-usd import mesh``).

    Args:
        path: OBJ / PLY / GLB / glTF / STL file.
        out: output layer.
        up: the file's up axis, ``"y"`` or ``"z"`` (authored as the layer's upAxis).
        units: the file's units (``m``, ``cm``, ``mm``, ``in``, ``ft``), authored as metersPerUnit.
        force: overwrite ``out``.

    Example: the module's (an OBJ written and imported, the layer validated).
    """
    from pets_usd.core.axes import unit_scale
    from pets_usd.core.config import StageUpAxis, Units, check_choice
    from pets_usd.usd.stage import StageFrame

    check_choice("up", up, StageUpAxis)
    check_choice("units", units, Units)
    meshes = load_mesh_file(path)
    frame = StageFrame(up.upper(), unit_scale(units))
    return write_scene_layer(meshes, out, frame, force=force, comment=f"Imported from {Path(path).name} by pets-usd")
