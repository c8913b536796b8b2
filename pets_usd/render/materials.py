"""UsdPreviewSurface (and displayColor) -> Mitsuba BSDF dictionaries.

Mapping (REFERENCE.md): diffuseColor -> principled ``base_color``, roughness,
metallic, ior -> ``eta`` (ior <= 1 gives no specular lobe), clearcoat,
clearcoatRoughness -> ``clearcoat_gloss = 1 - r``, normal -> ``normalmap``,
opacity -> ``mask``, emissiveColor -> an ``area`` emitter on the shape.
Textures come through UsdUVTexture (file, wrapS, sourceColorSpace, scale, bias,
the output channel used); they are decoded with OpenImageIO, so every format
it reads works. Prims without a material use a Lambertian ``diffuse`` of their
displayColor (linear), with displayOpacity as a mask. Every surface is two-sided:
a preview should not show black back faces where winding is inconsistent.
"""

from __future__ import annotations

import logging
import warnings
from dataclasses import dataclass, field

import numpy as np
from pxr import Sdf, UsdShade

from pets_usd.core.errors import PetsError

log = logging.getLogger(__name__)

_CHANNELS = {"r": 0, "g": 1, "b": 2, "a": 3}
_WRAP = {"repeat": "repeat", "mirror": "mirror", "clamp": "clamp", "black": "clamp", "useMetadata": "repeat"}


@dataclass(frozen=True)
class TextureRef:
    """A UsdUVTexture output feeding a UsdPreviewSurface input."""

    path: str  # resolved file path
    output: str  # rgb, r, g, b, a
    wrap: str = "repeat"
    color_space: str = "auto"  # auto, sRGB, raw
    scale: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    bias: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)


@dataclass
class PreviewSurface:
    """The UsdPreviewSurface inputs the renderer uses (constants or textures)."""

    diffuse: tuple | TextureRef = (0.18, 0.18, 0.18)
    roughness: float | TextureRef = 0.5
    metallic: float | TextureRef = 0.0
    opacity: float | TextureRef = 1.0
    opacity_threshold: float = 0.0
    ior: float = 1.5
    clearcoat: float = 0.0
    clearcoat_roughness: float = 0.01
    emissive: tuple = (0.0, 0.0, 0.0)
    normal: TextureRef | None = None
    source: str = ""
    extras: dict = field(default_factory=dict)


def _shader_id(shader: UsdShade.Shader) -> str:
    value = shader.GetIdAttr().Get()
    return str(value) if value else ""


def _texture_ref(inp: UsdShade.Input) -> TextureRef | None:
    """Follow ``inp`` to a UsdUVTexture; None when not connected to one."""
    if not inp or not inp.HasConnectedSource():
        return None
    sources = inp.GetConnectedSources()[0]
    if not sources:
        return None
    src = sources[0]
    shader = UsdShade.Shader(src.source.GetPrim())
    if not shader or _shader_id(shader) != "UsdUVTexture":
        return None
    file_in = shader.GetInput("file")
    asset = file_in.Get() if file_in else None
    if not isinstance(asset, Sdf.AssetPath) or not (asset.resolvedPath or asset.path):
        return None
    path = asset.resolvedPath or asset.path

    def _get(name, default):
        i = shader.GetInput(name)
        v = i.Get() if i else None
        return default if v is None else v

    scale = tuple(float(x) for x in _get("scale", (1.0, 1.0, 1.0, 1.0)))
    bias = tuple(float(x) for x in _get("bias", (0.0, 0.0, 0.0, 0.0)))
    return TextureRef(
        path=path,
        output=str(src.sourceName),
        wrap=_WRAP.get(str(_get("wrapS", "useMetadata")), "repeat"),
        color_space=str(_get("sourceColorSpace", "auto")),
        scale=scale,
        bias=bias,
    )


def read_preview_surface(material: UsdShade.Material) -> PreviewSurface | None:
    """The material's UsdPreviewSurface inputs, or None when its surface is not one."""
    shader = material.ComputeSurfaceSource()[0]
    if not shader or _shader_id(shader) != "UsdPreviewSurface":
        return None
    ps = PreviewSurface(source=str(material.GetPath()))

    def value(name, default):
        inp = shader.GetInput(name)
        if not inp:
            return default
        tex = _texture_ref(inp)
        if tex is not None:
            return tex
        # Follow plain connections to a constant-valued interface input.
        attrs = inp.GetValueProducingAttributes()
        v = attrs[0].Get() if attrs else inp.Get()
        if v is None:
            return default
        return tuple(float(x) for x in v) if hasattr(v, "__len__") else float(v)

    ps.diffuse = value("diffuseColor", ps.diffuse)
    ps.roughness = value("roughness", ps.roughness)
    ps.metallic = value("metallic", ps.metallic)
    ps.opacity = value("opacity", ps.opacity)
    thr = value("opacityThreshold", 0.0)
    ps.opacity_threshold = thr if isinstance(thr, float) else 0.0
    for attr, name in (("ior", "ior"), ("clearcoat", "clearcoat"), ("clearcoat_roughness", "clearcoatRoughness")):
        v = value(name, getattr(ps, attr))
        if isinstance(v, float):
            setattr(ps, attr, v)
    em = value("emissiveColor", ps.emissive)
    ps.emissive = em if isinstance(em, tuple) else ps.emissive
    n = value("normal", None)
    ps.normal = n if isinstance(n, TextureRef) else None
    if value("useSpecularWorkflow", 0.0) not in (0, 0.0):
        warnings.warn(f"{material.GetPath()}: specular workflow approximated by the metallic workflow")
    return ps


def read_asset_image(path: str) -> np.ndarray:
    """Decode an image float32 [H, W, C] from a file or any resolved USD asset path.

    Files packaged in a ``.usdz`` (``/a/b.usdz[tex.png]``) are read through USD's
    asset resolver and decoded by OpenImageIO from a temporary copy.
    """
    import os
    import tempfile

    from pets_usd.render.outputs import read_image

    if os.path.isfile(path):
        return read_image(path)
    from pxr import Ar

    asset = Ar.GetResolver().OpenAsset(Ar.ResolvedPath(path))
    if asset is None:
        raise PetsError(f"{path}: texture file not found")
    data = bytes(asset.GetBuffer())
    inner = path.rsplit("[", 1)[-1].rstrip("]") if path.endswith("]") else os.path.basename(path)
    suffix = os.path.splitext(inner)[1] or ".png"
    with tempfile.TemporaryDirectory(prefix="pets_tex_") as tmp:
        file = os.path.join(tmp, f"texture{suffix}")
        with open(file, "wb") as fh:
            fh.write(data)
        return read_image(file)


class TextureCache:
    """Decoded textures as mi.Bitmap objects, shared between materials."""

    def __init__(self):
        self._images: dict[str, np.ndarray] = {}
        self._bitmaps: dict[tuple, object] = {}

    def image(self, path: str) -> np.ndarray:
        if path not in self._images:
            self._images[path] = read_asset_image(path)
        return self._images[path]

    def texture(self, mi, ref: TextureRef, role: str) -> dict:
        """A Mitsuba ``bitmap`` texture dict for ``ref`` used as ``role`` (color, float, normal)."""
        key = (ref, role)
        if key not in self._bitmaps:
            from pets_usd.render.colour import srgb_decode

            img = _rgba(self.image(ref.path))
            srgb = ref.color_space == "sRGB" or (ref.color_space == "auto" and not ref.path.lower().endswith((".exr", ".hdr")))
            rgb = img[..., :3]
            if role == "color" and srgb:
                rgb = srgb_decode(rgb)
            full = np.concatenate([rgb, img[..., 3:4]], axis=2) * np.asarray(ref.scale, np.float32) + np.asarray(ref.bias, np.float32)
            if ref.output in _CHANNELS:
                data = np.repeat(full[..., _CHANNELS[ref.output]][..., None], 3 if role != "float" else 1, axis=2)
            else:
                data = full[..., :3]
            if role == "normal":
                if ref.scale == (1.0, 1.0, 1.0, 1.0) and ref.bias == (0.0, 0.0, 0.0, 0.0):
                    data = img[..., :3]  # already [0, 1]-encoded (scale/bias left at defaults)
                else:
                    data = np.clip((data + 1.0) * 0.5, 0.0, 1.0)
            if role == "float":
                data = data[..., :1]
            bitmap = mi.Bitmap(np.ascontiguousarray(data, dtype=np.float32))
            self._bitmaps[key] = {"type": "bitmap", "bitmap": bitmap, "raw": True, "wrap_mode": ref.wrap, "filter_type": "bilinear"}
        return dict(self._bitmaps[key])


def _rgba(img: np.ndarray) -> np.ndarray:
    """Any channel count [H, W, C] -> RGBA [H, W, 4] (grey replicated, alpha 1 when absent)."""
    c = img.shape[2]
    one = np.ones_like(img[..., :1])
    if c == 1:
        return np.concatenate([img, img, img, one], axis=2)
    if c == 2:
        return np.concatenate([img[..., :1]] * 3 + [img[..., 1:2]], axis=2)
    if c == 3:
        return np.concatenate([img, one], axis=2)
    return img[..., :4]


def _rgb(value) -> dict:
    return {"type": "rgb", "value": [float(x) for x in value[:3]]}


def surface_bsdf(mi, surface: PreviewSurface | None, mesh, textures: TextureCache) -> dict:
    """The Mitsuba BSDF dict for a mesh part (``mesh`` is a :class:`~pets_usd.render.meshes.RenderMesh`)."""
    if surface is None:
        if mesh.colors is not None:
            refl = {"type": "mesh_attribute", "name": "vertex_color"}
        else:
            refl = _rgb(mesh.display_color)
        bsdf = {"type": "twosided", "inner": {"type": "diffuse", "reflectance": refl}}
        if mesh.display_opacity < 1.0:
            bsdf = {"type": "mask", "opacity": {"type": "rgb", "value": [mesh.display_opacity] * 3}, "bsdf": bsdf}
        return bsdf

    def param(value, role):
        if isinstance(value, TextureRef):
            fallback = _rgb((0.18, 0.18, 0.18)) if role == "color" else 0.5
            if mesh.uvs is None:
                warnings.warn(f"{mesh.path}: material {surface.source} uses textures but the mesh has no st; using grey")
                return fallback
            try:
                return textures.texture(mi, value, role)
            except PetsError as exc:
                warnings.warn(f"{surface.source}: texture not rendered ({exc}); using grey")
                return fallback
        return _rgb(value) if role == "color" else float(value)

    inner: dict = {
        "type": "principled",
        "base_color": param(surface.diffuse, "color"),
        "roughness": param(surface.roughness, "float"),
        "metallic": param(surface.metallic, "float"),
    }
    if surface.ior <= 1.0 + 1e-4:
        inner["specular"] = 0.0
    else:
        inner["eta"] = float(surface.ior)
    if surface.clearcoat > 0:
        inner["clearcoat"] = float(surface.clearcoat)
        inner["clearcoat_gloss"] = float(np.clip(1.0 - surface.clearcoat_roughness, 0.0, 1.0))
    bsdf: dict = inner
    if surface.normal is not None and mesh.uvs is not None:
        bsdf = {"type": "normalmap", "normalmap": textures.texture(mi, surface.normal, "normal"), "bsdf": bsdf}
    bsdf = {"type": "twosided", "inner": bsdf}
    opacity = surface.opacity
    if isinstance(opacity, TextureRef) and mesh.uvs is not None:
        tex = textures.texture(mi, opacity, "float")
        if surface.opacity_threshold > 0:
            arr = np.array(tex["bitmap"], copy=False)
            tex["bitmap"] = mi.Bitmap(np.ascontiguousarray((arr >= surface.opacity_threshold).astype(np.float32)))
        bsdf = {"type": "mask", "opacity": tex, "bsdf": bsdf}
    elif isinstance(opacity, float) and opacity < 1.0:
        o = 0.0 if opacity < surface.opacity_threshold else opacity
        bsdf = {"type": "mask", "opacity": {"type": "rgb", "value": [o] * 3}, "bsdf": bsdf}
    return bsdf


def emitter_for(surface: PreviewSurface | None) -> dict | None:
    """An ``area`` emitter dict when the surface has a non-black emissiveColor."""
    if surface is None or max(surface.emissive) <= 0:
        return None
    return {"type": "area", "radiance": _rgb(surface.emissive)}
