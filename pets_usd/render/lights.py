"""UsdLux lights -> Mitsuba emitters, and the default light rig.

Radiance of every light = ``color * intensity * 2^exposure`` (times the
blackbody colour when ``enableColorTemperature``); ``normalize`` divides area
lights by their world-space area. Conventions:

- DomeLight -> ``envmap`` (latlong texture file, through OpenImageIO; Mitsuba's
  mapping equals USD's OpenEXR convention, and DomeLight_1's ``poleAxis`` is
  honoured) or ``constant``.
- DistantLight -> ``directional`` along the light's -Z; its intensity is taken
  as the irradiance on a perpendicular surface (``angle`` ignored), as real-time
  viewers do.
- RectLight / DiskLight -> an emitting ``rectangle`` / ``disk`` shape facing
  the light's -Z (one-sided, like UsdLux).
- SphereLight -> an emitting ``sphere``, or a ``point`` emitter of equal power
  for ``treatAsPoint`` / radius 0.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from pxr import Sdf, Usd, UsdGeom, UsdLux

from pets_usd.render.meshes import TRAVERSAL, gf_to_numpy, xform_varies

_LIGHT_TYPES = ("DomeLight", "DomeLight_1", "DistantLight", "RectLight", "DiskLight", "SphereLight")


def _get(prim: Usd.Prim, name: str, default, time):
    attr = prim.GetAttribute(name)
    if not attr or not attr.HasValue():
        return default
    v = attr.Get(Usd.TimeCode(time))
    return default if v is None else v


def light_radiance(prim: Usd.Prim, time: float) -> np.ndarray:
    """Linear RGB emission [3] of a UsdLux light (before normalisation)."""
    color = np.asarray(_get(prim, "inputs:color", (1.0, 1.0, 1.0), time), dtype=np.float64)
    intensity = float(_get(prim, "inputs:intensity", 1.0, time))
    exposure = float(_get(prim, "inputs:exposure", 0.0, time))
    rgb = color * intensity * (2.0**exposure)
    if bool(_get(prim, "inputs:enableColorTemperature", False, time)):
        kelvin = float(_get(prim, "inputs:colorTemperature", 6500.0, time))
        rgb = rgb * np.asarray(UsdLux.BlackbodyTemperatureAsRgb(kelvin), dtype=np.float64)
    return rgb


def _rgb(v) -> dict:
    return {"type": "rgb", "value": [float(x) for x in v]}


@dataclass
class LightSet:
    """Emitters (name -> dict), the light prims they came from, and which of them animate.

    Attributes:
        emitters: Mitsuba dicts by scene key.
        sources: light prim paths, in order.
        animated: scene key -> light prim path, for lights whose transform or inputs are time-sampled.
    """

    emitters: dict
    sources: list[str]
    animated: dict = field(default_factory=dict)


def is_light(prim: Usd.Prim) -> bool:
    return prim.GetTypeName() in _LIGHT_TYPES or (prim.HasAPI(UsdLux.LightAPI) and prim.GetTypeName() != "")


def _rotation_col(m_row: np.ndarray) -> np.ndarray:
    """Column-vector 4x4 with only the (scale-free) rotation and the translation of a row-vector USD matrix."""
    rot = m_row[:3, :3] / np.linalg.norm(m_row[:3, :3], axis=1, keepdims=True)
    out = np.eye(4)
    out[:3, :3] = rot.T
    out[:3, 3] = m_row[3, :3]
    return out


# Mitsuba's emitters and emitting shapes face their local +Z; UsdLux lights emit along -Z:
# turn 180 degrees about Y (a proper rotation) in the light's local frame.
_FLIP = np.diag([-1.0, 1.0, -1.0, 1.0])


def light_dict(stage: Usd.Stage, prim: Usd.Prim, time: float) -> dict | None:
    """The Mitsuba emitter (or emitting shape) dict of one UsdLux light at ``time``; None if unsupported."""
    import mitsuba as mi

    tname = prim.GetTypeName()
    m = gf_to_numpy(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode(time)))
    L = light_radiance(prim, time)
    normalize = bool(_get(prim, "inputs:normalize", False, time))
    sx, sy, _ = (float(np.linalg.norm(m[i, :3])) for i in range(3))
    if tname.startswith("DomeLight"):
        asset = _get(prim, "inputs:texture:file", None, time)
        path = asset.resolvedPath if isinstance(asset, Sdf.AssetPath) else None
        if not path:
            return {"type": "constant", "radiance": _rgb(L)}
        from pets_usd.render.materials import read_asset_image

        img = read_asset_image(path)[..., :3] * L.astype(np.float32)
        col = _rotation_col(m)
        col[:3, 3] = 0.0
        # Mitsuba's envmap and USD's latlong dome agree (OpenEXR convention: +Y pole, image
        # centre towards +Z, u = 0.25 towards +X). DomeLight_1 turns the pole to the stage's
        # up axis (poleAxis "scene") or to +Z, before the dome's own transform.
        pole = str(_get(prim, "poleAxis", "scene", time))
        if tname == "DomeLight_1" and (pole == "Z" or (pole == "scene" and UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z)):
            col = col @ np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])
        return {"type": "envmap", "bitmap": mi.Bitmap(np.ascontiguousarray(img, np.float32)),
                "to_world": mi.ScalarTransform4f(col.tolist())}
    if tname == "DistantLight":
        col = _rotation_col(m) @ _FLIP
        col[:3, 3] = 0.0
        return {"type": "directional", "to_world": mi.ScalarTransform4f(col.tolist()), "irradiance": _rgb(L)}
    if tname in ("RectLight", "DiskLight"):
        if tname == "RectLight":
            w = float(_get(prim, "inputs:width", 1.0, time))
            h = float(_get(prim, "inputs:height", 1.0, time))
            area, shape, scale = w * h * sx * sy, "rectangle", (w / 2.0, h / 2.0, 1.0)
        else:
            r = float(_get(prim, "inputs:radius", 0.5, time))
            area, shape, scale = math.pi * r * r * sx * sy, "disk", (r, r, 1.0)
        if normalize and area > 0:
            L = L / area
        col = m.T @ _FLIP @ np.diag(list(scale) + [1.0])
        return {"type": shape, "to_world": mi.ScalarTransform4f(col.tolist()),
                "emitter": {"type": "area", "radiance": _rgb(L)},
                "bsdf": {"type": "diffuse", "reflectance": _rgb((0.0, 0.0, 0.0))}}
    if tname == "SphereLight":
        r = float(_get(prim, "inputs:radius", 0.5, time)) * sx
        centre = m[3, :3]
        if r <= 0 or bool(_get(prim, "inputs:treatAsPoint", False, time)):
            power_scale = 1.0 if normalize or r <= 0 else math.pi * r * r
            return {"type": "point", "position": centre.tolist(), "intensity": _rgb(L * power_scale)}
        if normalize:
            L = L / (4.0 * math.pi * r * r)
        col = np.diag([r, r, r, 1.0])
        col[:3, 3] = centre
        return {"type": "sphere", "to_world": mi.ScalarTransform4f(col.tolist()),
                "emitter": {"type": "area", "radiance": _rgb(L)},
                "bsdf": {"type": "diffuse", "reflectance": _rgb((0.0, 0.0, 0.0))}}
    return None


def light_updates(light: dict) -> dict:
    """The ``mi.traverse`` parameters (suffix -> value) that carry a light dict's animated state."""
    kind = light["type"]
    if kind == "constant":
        return {"radiance.value": light["radiance"]["value"]}
    if kind == "envmap":
        return {"to_world": light["to_world"]}
    if kind == "directional":
        return {"to_world": light["to_world"], "irradiance.value": light["irradiance"]["value"]}
    if kind == "point":
        return {"position": light["position"], "intensity.value": light["intensity"]["value"]}
    return {"to_world": light["to_world"], "emitter.radiance.value": light["emitter"]["radiance"]["value"]}


def light_varies(prim: Usd.Prim) -> bool:
    """Whether a light's transform or any of its inputs is time-sampled."""
    return xform_varies(prim) or any(a.GetName().startswith("inputs:") and a.ValueMightBeTimeVarying() for a in prim.GetAttributes())


def stage_lights(stage: Usd.Stage, time: float) -> LightSet:
    """Every visible UsdLux light on the stage as Mitsuba emitter/shape dicts."""
    emitters: dict = {}
    sources: list[str] = []
    animated: dict = {}
    for prim in stage.Traverse(TRAVERSAL):
        if not is_light(prim):
            continue
        if UsdGeom.Imageable(prim) and UsdGeom.Imageable(prim).ComputeVisibility(Usd.TimeCode(time)) == UsdGeom.Tokens.invisible:
            continue
        light = light_dict(stage, prim, time)
        if light is None:
            warnings.warn(f"{prim.GetPath()}: {prim.GetTypeName()} lights are not rendered")
            continue
        key = f"light_{len(emitters)}"
        emitters[key] = light
        sources.append(str(prim.GetPath()))
        if light_varies(prim):
            animated[key] = str(prim.GetPath())
    return LightSet(emitters, sources, animated)


def default_rig(view_dir: np.ndarray, up: np.ndarray, strength: float = 1.0) -> dict:
    """A soft key/fill rig for stages without lights.

    A warm directional key from above the camera's left shoulder (shadows fall
    down-right and stay visible on floors) and a cool sky-like constant fill.

    Args:
        view_dir: camera viewing direction [3] (world).
        up: the stage's up axis [3].
    """
    view = np.asarray(view_dir, float) / max(np.linalg.norm(view_dir), 1e-12)
    up = np.asarray(up, float) / max(np.linalg.norm(up), 1e-12)
    right = np.cross(view, up)
    right = right / max(np.linalg.norm(right), 1e-12)
    # Light travels from up-left-behind the camera towards the scene.
    d = -1.2 * up + 0.7 * right + 0.8 * view
    d = d / np.linalg.norm(d)
    return {
        "key": {"type": "directional", "direction": d.tolist(), "irradiance": _rgb(np.array([1.0, 0.95, 0.85]) * 2.6 * strength)},
        "fill": {"type": "constant", "radiance": _rgb(np.array([0.78, 0.85, 1.0]) * 0.45 * strength)},
    }
