"""Texturing: procedural presets behind a :class:`Texturer` interface.

The paper textures meshes with diffusion models (Text2Tex, SceneTex); no such
weights are reachable here, so the project ships procedural presets, chosen by
name. A texturer turns a :class:`TextureRequest` (preset or prompt, plus the
mesh and its UVs, for texturers that look at geometry) into
:class:`TextureMaps`; :func:`apply_texture_preset` writes the maps as PNG files
and binds them as UsdPreviewSurface textures through UsdUVTexture. A diffusion
texturer plugs in by implementing :class:`Texturer` and passing it as
``texturer=``.

Coat presets follow the cat template's cylindrical UVs (``u`` around the body
axis, ``v`` from tail tip to nose; as ``cylindrical_uvs`` computes them, ``u = 0``
and ``1`` meet along the spine and ``u = 0.5`` runs under the belly): tabby
stripes are bands across ``v`` that wrap around the body, the back is darker
and the belly and legs lighter. Every pattern is periodic in ``u`` and ``v``, so
the seam along the spine does not show. Surface presets tile (wrap ``repeat``).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Protocol, runtime_checkable

import numpy as np
from pxr import Sdf, Usd, UsdGeom, UsdShade

from pets_usd.core.easing import smoothstep
from pets_usd.core.errors import OutputExistsError, PetsError

COAT_PRESETS = ("orange_tabby", "black", "white", "calico", "grey_tabby")
SURFACE_PRESETS = ("wood", "fabric", "carpet", "tile")
PRESETS = COAT_PRESETS + SURFACE_PRESETS


@dataclass(frozen=True)
class TextureRequest:
    """What a texturer is asked for.

    Attributes:
        preset: a preset name (procedural) or a text prompt (diffusion texturers).
        resolution: square texture size in pixels.
        seed: randomness of the pattern (same seed, same bytes).
        points: mesh points [V, 3] or None.
        faces: triangles [F, 3] or None.
        uvs: USD ``st`` per point [V, 2] or None.
    """

    preset: str
    resolution: int = 512
    seed: int = 0
    points: np.ndarray | None = None
    faces: np.ndarray | None = None
    uvs: np.ndarray | None = None


@dataclass
class TextureMaps:
    """A texturer's answer.

    Attributes:
        diffuse: display-referred sRGB colour in [0, 1], float32 [H, W, 3]; row 0
            is the top of the image (USD ``t = 1``).
        roughness: a constant, or float32 [H, W] in [0, 1].
    """

    diffuse: np.ndarray
    roughness: float | np.ndarray = 0.7


@runtime_checkable
class Texturer(Protocol):
    """Anything that textures a mesh: procedural presets today, a diffusion model tomorrow."""

    def texture(self, request: TextureRequest) -> TextureMaps: ...


# ---------------------------------------------------------------------------- noise
def _noise(res: int, rng: np.random.Generator, cutoff: float, aspect: tuple[float, float] = (1.0, 1.0)) -> np.ndarray:
    """Tileable smooth noise [res, res] in [0, 1]: white noise low-passed in Fourier space.

    ``cutoff`` is the feature frequency in cycles per texture.
    """
    white = rng.standard_normal((res, res))
    fy = np.fft.fftfreq(res)[:, None] * res / aspect[0]
    fx = np.fft.fftfreq(res)[None, :] * res / aspect[1]
    k = np.sqrt(fx**2 + fy**2)
    field = np.real(np.fft.ifft2(np.fft.fft2(white) * np.exp(-((k / max(cutoff, 1e-3)) ** 2))))
    lo, hi = np.percentile(field, 0.5), np.percentile(field, 99.5)
    return np.clip((field - lo) / max(hi - lo, 1e-12), 0.0, 1.0)


def _fbm(res, rng, base: float, octaves: int = 4) -> np.ndarray:
    total, amp, norm = np.zeros((res, res)), 1.0, 0.0
    for o in range(octaves):
        total += amp * _noise(res, rng, base * 2**o)
        norm += amp
        amp *= 0.5
    return total / norm


def _grid(res: int):
    """(u, v) [res, res] at texel centres; row 0 is v = 1 (image top)."""
    c = (np.arange(res) + 0.5) / res
    u, v = np.meshgrid(c, c[::-1])
    return u, v


def _mix(a, b, t):
    t = np.asarray(t)[..., None]
    return np.asarray(a) * (1 - t) + np.asarray(b) * t


def _smoothstep(e0, e1, x):
    return smoothstep(np.clip((x - e0) / (e1 - e0), 0.0, 1.0))


def back_weight(u: np.ndarray) -> np.ndarray:
    """1 along the spine (u = 0 or 1), 0 under the belly (u = 0.5): the template's cylindrical UVs."""
    return np.cos(2 * np.pi * u) * 0.5 + 0.5


def _coat(res, rng, base, dark, belly, stripes: bool, stripe_count=14.0):
    u, v = _grid(res)
    fur = _fbm(res, rng, 48.0, 3)
    back = back_weight(u)
    col = _mix(belly, base, _smoothstep(0.15, 0.55, back))
    if stripes:
        warp = (_noise(res, rng, 3.0) - 0.5) * 0.12 + 0.04 * np.sin(2 * np.pi * u * 2)
        band = 0.5 + 0.5 * np.sin(2 * np.pi * stripe_count * (v + warp))
        amount = _smoothstep(0.55, 0.8, band) * _smoothstep(0.05, 0.45, back)
        col = _mix(col, dark, amount * 0.9)
        col = _mix(col, dark, _smoothstep(0.88, 0.98, back) * 0.6)  # dorsal stripe
    col = col * (0.88 + 0.24 * fur[..., None])
    return np.clip(col, 0.0, 1.0)


def _calico(res, rng):
    u, v = _grid(res)
    white = np.array([0.93, 0.91, 0.86])
    col = _coat(res, rng, white, white, white, stripes=False)
    patches_a = _noise(res, rng, 5.0)
    patches_b = _noise(res, rng, 5.0)
    back = back_weight(u)
    orange = _smoothstep(0.55, 0.6, patches_a) * _smoothstep(0.2, 0.5, back)
    black = _smoothstep(0.6, 0.65, patches_b) * _smoothstep(0.25, 0.5, back)
    col = _mix(col, np.array([0.86, 0.52, 0.2]), orange)
    col = _mix(col, np.array([0.09, 0.08, 0.07]), black)
    return col


def _wood(res, rng):
    u, v = _grid(res)
    planks = 6
    plank = np.floor(u * planks)
    offs = rng.random(planks)
    grain = _noise(res, rng, 6.0) * 0.6
    rings = 0.5 + 0.5 * np.sin(2 * np.pi * (v * 3 + offs[plank.astype(int)] * 7 + grain * 2.5) * 4)
    light, dark = np.array([0.66, 0.45, 0.26]), np.array([0.42, 0.26, 0.13])
    col = _mix(light, dark, rings * 0.7 + 0.3 * _fbm(res, rng, 64.0, 2))
    tone = (0.85 + 0.3 * offs[plank.astype(int)])[..., None]
    seam = _smoothstep(0.0, 0.01, np.abs(u * planks - np.round(u * planks)))
    return np.clip(col * tone * (0.6 + 0.4 * seam[..., None]), 0, 1)


def _fabric(res, rng):
    u, v = _grid(res)
    f = 64
    warp = 0.5 + 0.5 * np.sin(2 * np.pi * f * u)
    weft = 0.5 + 0.5 * np.sin(2 * np.pi * f * v)
    over = (np.floor(u * f * 2) + np.floor(v * f * 2)) % 2
    weave = np.where(over > 0, warp, weft)
    base = np.array([0.32, 0.40, 0.55])
    col = base * (0.75 + 0.35 * weave[..., None]) * (0.9 + 0.2 * _noise(res, rng, 12.0)[..., None])
    return np.clip(col, 0, 1)


def _carpet(res, rng):
    pile = _fbm(res, rng, 128.0, 2)
    mottle = _noise(res, rng, 8.0)
    col = _mix(np.array([0.55, 0.47, 0.38]), np.array([0.68, 0.6, 0.5]), mottle)
    return np.clip(col * (0.8 + 0.35 * pile[..., None]), 0, 1)


def _tile(res, rng):
    u, v = _grid(res)
    n = 4
    gu, gv = u * n, v * n
    grout = np.minimum(np.abs(gu - np.round(gu)), np.abs(gv - np.round(gv)))
    mask = _smoothstep(0.015, 0.03, grout)
    ids = (np.floor(gu) + n * np.floor(gv)).astype(int) % (n * n)
    tint = 0.92 + 0.1 * rng.random(n * n)
    tilecol = np.array([0.86, 0.85, 0.8]) * tint[ids][..., None] * (0.96 + 0.06 * _noise(res, rng, 20.0)[..., None])
    col = _mix(np.array([0.45, 0.44, 0.41]), tilecol, mask)
    return np.clip(col, 0, 1)


_RECIPES: dict[str, tuple[Callable, float]] = {
    "orange_tabby": (lambda r, g: _coat(r, g, [0.86, 0.52, 0.22], [0.5, 0.24, 0.07], [0.95, 0.85, 0.68], True), 0.75),
    "grey_tabby": (lambda r, g: _coat(r, g, [0.58, 0.57, 0.55], [0.18, 0.18, 0.19], [0.86, 0.84, 0.8], True), 0.75),
    "black": (lambda r, g: _coat(r, g, [0.07, 0.065, 0.06], [0.04, 0.04, 0.04], [0.12, 0.11, 0.1], False), 0.6),
    "white": (lambda r, g: _coat(r, g, [0.94, 0.93, 0.9], [0.9, 0.88, 0.85], [0.97, 0.96, 0.93], False), 0.8),
    "calico": (_calico, 0.75),
    "wood": (_wood, 0.55),
    "fabric": (_fabric, 0.9),
    "carpet": (_carpet, 0.95),
    "tile": (_tile, 0.3),
}


class ProceduralTexturer:
    """The built-in texturer: deterministic numpy patterns, one per preset name.

    Example:
        >>> maps = ProceduralTexturer().texture(TextureRequest("tile", resolution=32))
        >>> maps.diffuse.shape, float(maps.roughness)
        ((32, 32, 3), 0.3)
    """

    def texture(self, request: TextureRequest) -> TextureMaps:
        if request.preset not in _RECIPES:
            raise PetsError(f"unknown texture preset {request.preset!r} (choose from {', '.join(PRESETS)})")
        fn, roughness = _RECIPES[request.preset]
        digest = hashlib.sha256(f"{request.preset}:{request.seed}".encode()).digest()
        rng = np.random.default_rng(int.from_bytes(digest[:8], "little"))
        img = np.asarray(fn(int(request.resolution), rng), dtype=np.float32)
        return TextureMaps(diffuse=np.clip(img, 0.0, 1.0), roughness=roughness)


# ---------------------------------------------------------------------------- binding
def _target_prim(stage: Usd.Stage, target) -> Usd.Prim:
    if isinstance(target, Usd.Prim):
        prim = target
    elif hasattr(target, "GetPrim"):
        prim = target.GetPrim()
    else:
        prim = stage.GetPrimAtPath(str(target))
    if not prim or not prim.IsValid():
        raise PetsError(f"{stage.GetRootLayer().identifier}: no prim at {target}")
    return prim


def _surface_shader(material: UsdShade.Material) -> UsdShade.Shader:
    shader = material.ComputeSurfaceSource()[0]
    if shader and shader.GetIdAttr().Get() == "UsdPreviewSurface":
        return shader
    shader = UsdShade.Shader.Define(material.GetPrim().GetStage(), material.GetPath().AppendChild("PreviewSurface"))
    shader.CreateIdAttr("UsdPreviewSurface")
    material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    return shader


def _write_png_once(path: Path, display: np.ndarray, force: bool) -> Path:
    """Write a PNG; an existing identical file is kept, a different one needs ``force``."""
    from pets_usd.render.outputs import write_png

    data = np.round(np.clip(display, 0, 1) * 255).astype(np.uint8)
    tmpdir = Path(tempfile.mkdtemp(prefix=".pets_tex_", dir=path.parent))
    try:
        tmp = write_png(tmpdir / path.name, data)
        if path.exists():
            if path.read_bytes() == tmp.read_bytes():
                return path
            if not force:
                raise OutputExistsError(path)
        os.replace(tmp, path)
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)
    return path


def _asset_path(file: Path, stage: Usd.Stage) -> str:
    layer = stage.GetEditTarget().GetLayer()
    if layer.anonymous or not layer.realPath:
        return file.resolve().as_posix()
    from pets_usd.usd.stage import relative_asset_path

    return relative_asset_path(file, layer.realPath)


def apply_texture_preset(
    stage: Usd.Stage,
    material_path_or_mesh,
    preset: str,
    out_dir: str | os.PathLike,
    resolution: int = 512,
    seed: int = 0,
    texturer: Texturer | None = None,
    st_name: str = "st",
    force: bool = False,
) -> Sdf.Path:
    """Texture a material (or a mesh) with a preset, bound as UsdPreviewSurface textures.

    The diffuse map is written as ``out_dir/<preset>.png`` (``<preset>_<seed>.png``
    for a non-zero seed); its asset path is written relative to the current edit
    target's layer (absolute for an anonymous layer). Given a mesh, a material
    ``<mesh parent>/Looks/<preset>`` is created and bound to it; given a
    material, its UsdPreviewSurface's diffuseColor is connected to the texture.

    Args:
        stage: the stage to edit (the edit target receives the opinions).
        material_path_or_mesh: a Material or Mesh path, prim or schema object.
        preset: one of :data:`PRESETS` (or a prompt for a custom ``texturer``).
        out_dir: folder for the texture files.
        resolution: square texture size.
        seed: pattern seed.
        texturer: defaults to :class:`ProceduralTexturer`.
        st_name: the mesh's texture-coordinate primvar.
        force: replace an existing, different texture file.

    Returns:
        the material's path.

    Example:
        >>> # apply_texture_preset(stage, "/Cat/Looks/Coat", "orange_tabby", "textures")
    """
    texturer = texturer or ProceduralTexturer()
    prim = _target_prim(stage, material_path_or_mesh)
    request_kw: dict = {}
    if prim.IsA(UsdShade.Material):
        material = UsdShade.Material(prim)
    elif prim.IsA(UsdGeom.Mesh):
        mesh = UsdGeom.Mesh(prim)
        pts, idx = mesh.GetPointsAttr().Get(), mesh.GetFaceVertexIndicesAttr().Get()
        st = UsdGeom.PrimvarsAPI(prim).GetPrimvar(st_name)
        request_kw = {
            "points": np.asarray(pts) if pts else None,
            "faces": np.asarray(idx).reshape(-1, 3) if idx and len(idx) % 3 == 0 else None,
            "uvs": np.asarray(st.ComputeFlattened()) if st and st.HasValue() else None,
        }
        looks = prim.GetParent().GetPath().AppendChild("Looks")
        if not stage.GetPrimAtPath(looks):
            UsdGeom.Scope.Define(stage, looks)
        material = UsdShade.Material.Define(stage, looks.AppendChild(preset if Sdf.Path.IsValidIdentifier(preset) else "Texture"))
        UsdShade.MaterialBindingAPI.Apply(prim).Bind(material)
    else:
        raise PetsError(f"{stage.GetRootLayer().identifier}: {prim.GetPath()} is neither a Material nor a Mesh")

    maps = texturer.texture(TextureRequest(preset, int(resolution), int(seed), **request_kw))
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in preset) or "texture"
    if seed:
        stem = f"{stem}_{seed}"
    diffuse_file = _write_png_once(out_dir / f"{stem}.png", maps.diffuse, force)

    shader = _surface_shader(material)
    base = material.GetPath()
    reader = UsdShade.Shader.Define(stage, base.AppendChild("TexCoordReader"))
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set(st_name)
    reader.CreateOutput("result", Sdf.ValueTypeNames.Float2)
    tex = UsdShade.Shader.Define(stage, base.AppendChild("DiffuseTexture"))
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath(_asset_path(diffuse_file, stage)))
    tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("sRGB")
    tex.CreateInput("wrapS", Sdf.ValueTypeNames.Token).Set("repeat")
    tex.CreateInput("wrapT", Sdf.ValueTypeNames.Token).Set("repeat")
    tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(reader.ConnectableAPI(), "result")
    tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(tex.ConnectableAPI(), "rgb")
    if np.ndim(maps.roughness) == 0:
        shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(float(maps.roughness))
    else:
        rough_file = _write_png_once(out_dir / f"{stem}_roughness.png", np.repeat(np.asarray(maps.roughness)[..., None], 3, axis=2), force)
        rtex = UsdShade.Shader.Define(stage, base.AppendChild("RoughnessTexture"))
        rtex.CreateIdAttr("UsdUVTexture")
        rtex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath(_asset_path(rough_file, stage)))
        rtex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("raw")
        rtex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(reader.ConnectableAPI(), "result")
        rtex.CreateOutput("r", Sdf.ValueTypeNames.Float)
        shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).ConnectToSource(rtex.ConnectableAPI(), "r")
    return material.GetPath()
