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
from dataclasses import dataclass

import numpy as np
from pxr import Sdf, Usd, UsdGeom, UsdLux

from pets_usd.render.meshes import TRAVERSAL, gf_to_numpy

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


def _to_world_col(m_row: np.ndarray, scale=(1.0, 1.0, 1.0)) -> list[list[float]]:
    """Row-vector USD matrix -> column-vector nested list for mi.ScalarTransform4f, with a local pre-scale."""
    col = m_row.T @ np.diag(list(scale) + [1.0])
    return col.tolist()


def _rgb(v) -> dict:
    return {"type": "rgb", "value": [float(x) for x in v]}


@dataclass
class LightSet:
    """Emitters (name -> dict) and the light prims they came from."""

    emitters: dict
    sources: list[str]


def is_light(prim: Usd.Prim) -> bool:
    return prim.GetTypeName() in _LIGHT_TYPES or (prim.HasAPI(UsdLux.LightAPI) and prim.GetTypeName() != "")


def stage_lights(stage: Usd.Stage, time: float, textures=None) -> LightSet:
    """Every visible UsdLux light on the stage as Mitsuba emitter/shape dicts."""
    import mitsuba as mi

    emitters: dict = {}
    sources: list[str] = []
    for prim in stage.Traverse(TRAVERSAL):
        tname = prim.GetTypeName()
        if not is_light(prim):
            continue
        if UsdGeom.Imageable(prim) and UsdGeom.Imageable(prim).ComputeVisibility(Usd.TimeCode(time)) == UsdGeom.Tokens.invisible:
            continue
        m = gf_to_numpy(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode(time)))
        L = light_radiance(prim, time)
        normalize = bool(_get(prim, "inputs:normalize", False, time))
        key = f"light_{len(emitters)}"
        sx, sy, sz = (float(np.linalg.norm(m[i, :3])) for i in range(3))
        if tname.startswith("DomeLight"):
            asset = _get(prim, "inputs:texture:file", None, time)
            path = asset.resolvedPath if isinstance(asset, Sdf.AssetPath) else None
            if path:
                from pets_usd.render.outputs import read_image

                img = read_image(path)[..., :3] * L.astype(np.float32)
                rot = m[:3, :3] / np.array([[sx], [sy], [sz]])
                # Mitsuba's envmap and USD's latlong dome agree (OpenEXR convention: +Y pole,
                # image centre towards +Z, u = 0.25 towards +X). DomeLight_1 turns the pole to
                # the stage's up axis (poleAxis "scene") or to +Z.
                pole = str(_get(prim, "poleAxis", "scene", time))
                if tname == "DomeLight_1" and (pole == "Z" or (pole == "scene" and UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z)):
                    rot = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]]) @ rot  # +Y -> +Z, before the dome's xform
                mrow = np.eye(4)
                mrow[:3, :3] = rot
                emitters[key] = {"type": "envmap", "bitmap": mi.Bitmap(np.ascontiguousarray(img, np.float32)),
                                 "to_world": mi.ScalarTransform4f(_to_world_col(mrow))}
            else:
                emitters[key] = {"type": "constant", "radiance": _rgb(L)}
        elif tname == "DistantLight":
            d = -m[2, :3]
            d = d / max(np.linalg.norm(d), 1e-12)
            emitters[key] = {"type": "directional", "direction": d.tolist(), "irradiance": _rgb(L)}
        elif tname in ("RectLight", "DiskLight"):
            if tname == "RectLight":
                w = float(_get(prim, "inputs:width", 1.0, time))
                h = float(_get(prim, "inputs:height", 1.0, time))
                area = w * h * sx * sy
                shape = {"type": "rectangle"}
                scale = (w / 2.0, h / 2.0, 1.0)
            else:
                r = float(_get(prim, "inputs:radius", 0.5, time))
                area = math.pi * r * r * sx * sy
                shape = {"type": "disk"}
                scale = (r, r, 1.0)
            if normalize and area > 0:
                L = L / area
            # Mitsuba's shapes face +Z; UsdLux area lights emit along -Z: turn 180 degrees about Y.
            flip = np.diag([-1.0, 1.0, -1.0, 1.0])
            col = m.T @ flip @ np.diag(list(scale) + [1.0])
            shape["to_world"] = mi.ScalarTransform4f(col.tolist())
            shape["emitter"] = {"type": "area", "radiance": _rgb(L)}
            shape["bsdf"] = {"type": "diffuse", "reflectance": _rgb((0.0, 0.0, 0.0))}
            emitters[key] = shape
        elif tname == "SphereLight":
            r = float(_get(prim, "inputs:radius", 0.5, time)) * sx
            centre = m[3, :3]
            if r <= 0 or bool(_get(prim, "inputs:treatAsPoint", False, time)):
                power_scale = 1.0 if normalize or r <= 0 else math.pi * r * r
                emitters[key] = {"type": "point", "position": centre.tolist(), "intensity": _rgb(L * power_scale)}
            else:
                if normalize:
                    L = L / (4.0 * math.pi * r * r)
                emitters[key] = {"type": "sphere", "center": centre.tolist(), "radius": r,
                                 "emitter": {"type": "area", "radiance": _rgb(L)},
                                 "bsdf": {"type": "diffuse", "reflectance": _rgb((0.0, 0.0, 0.0))}}
        else:
            warnings.warn(f"{prim.GetPath()}: {tname} lights are not rendered")
            continue
        sources.append(str(prim.GetPath()))
    return LightSet(emitters, sources)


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
