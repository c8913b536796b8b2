"""The automatic light rig for stages without UsdLux lights, outdoors and indoors.

Outdoors: a warm directional key from above the camera's left shoulder and a
cool constant sky fill. Indoors (see :mod:`pets_usd.render.enclosure`), where a
ceiling blocks both: soft area lights just under the ceiling over the room and a
soft fill panel on the camera side, facing the subject.

Every light is a :class:`RigLight`, which gives its Mitsuba dict
(:meth:`RigLight.mitsuba`) and the numbers another renderer needs (the
benchmark rebuilds the same rig in Blender Cycles from them).

Radiometry: the ceiling lights give an irradiance of about :data:`INTERIOR_IRRADIANCE`
on the floor under them (a white floor then reflects radiance 1); the fill gives
:data:`FILL_SHARE` of that at the subject.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pets_usd.render.enclosure import Enclosure, horizontal_basis

#: floor irradiance under the ceiling lights (W/m^2): pi, so a Lambertian floor of albedo a reflects radiance a
INTERIOR_IRRADIANCE = math.pi
#: the camera-side fill's irradiance at the subject, as a share of the ceiling lights'
FILL_SHARE = 0.35
#: gap between a ceiling light and the ceiling (metres)
CEILING_GAP_M = 0.03
#: ceiling lights cover at most this much of the room around the subject (metres from it)
LIT_RADIUS_M = 3.0


@dataclass
class RigLight:
    """One light of the automatic rig (world space, stage units).

    Attributes:
        name: scene key.
        kind: ``directional`` (``value`` = irradiance), ``constant`` (``value`` = radiance of
            the whole sky) or ``rect`` (``value`` = radiance of a one-sided area light).
        value: linear RGB [3].
        direction: ``directional``: the direction the light travels [3].
        centre, normal, axis: ``rect``: centre [3], emitting direction [3], the direction of
            its width [3].
        size: ``rect``: (width, height).
    """

    name: str
    kind: str
    value: np.ndarray
    direction: np.ndarray | None = None
    centre: np.ndarray | None = None
    normal: np.ndarray | None = None
    axis: np.ndarray | None = None
    size: tuple[float, float] = (1.0, 1.0)

    def frame(self) -> np.ndarray:
        """``rect``: column-vector [4, 4] whose columns are the width axis, height axis and normal
        (right-handed, unit length) and the centre."""
        n = np.asarray(self.normal, float) / np.linalg.norm(self.normal)
        u = np.asarray(self.axis, float) - np.dot(self.axis, n) * n
        u /= np.linalg.norm(u)
        m = np.eye(4)
        m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = u, np.cross(n, u), n, self.centre
        return m

    def mitsuba_to_world(self) -> np.ndarray:
        """``rect``: the transform of Mitsuba's ``rectangle`` ([-1, 1]^2 in XY, facing +Z)."""
        return self.frame() @ np.diag([self.size[0] / 2.0, self.size[1] / 2.0, 1.0, 1.0])

    def mitsuba(self, mi=None) -> dict:
        """The Mitsuba emitter (or emitting shape) dict."""
        rgb = {"type": "rgb", "value": [float(x) for x in self.value]}
        if self.kind == "directional":
            return {"type": "directional", "direction": [float(x) for x in self.direction], "irradiance": rgb}
        if self.kind == "constant":
            return {"type": "constant", "radiance": rgb}
        if self.kind == "rect":
            if mi is None:
                import mitsuba as mi
            return {"type": "rectangle", "to_world": mi.ScalarTransform4f(self.mitsuba_to_world().tolist()),
                    "emitter": {"type": "area", "radiance": rgb},
                    "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0, 0.0, 0.0]}}}
        raise ValueError(f"unknown rig light kind {self.kind!r}")


def _unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    return v / max(float(np.linalg.norm(v)), 1e-12)


def outdoor_rig(view_dir: np.ndarray, up: np.ndarray, strength: float = 1.0) -> list[RigLight]:
    """A warm directional key from up-left-behind the camera (shadows fall down-right) and a cool sky.

    Example:
        >>> [l.kind for l in outdoor_rig(np.array([0, 0, -1.0]), np.array([0, 1.0, 0]))]
        ['directional', 'constant']
    """
    view, up = _unit(view_dir), _unit(up)
    right = _unit(np.cross(view, up))
    d = _unit(-1.2 * up + 0.7 * right + 0.8 * view)
    return [
        RigLight("key", "directional", np.array([1.0, 0.95, 0.85]) * 2.6 * strength, direction=d),
        RigLight("fill", "constant", np.array([0.78, 0.85, 1.0]) * 0.45 * strength),
    ]


def fill_light(eye: np.ndarray, target: np.ndarray, up: np.ndarray, meters_per_unit: float = 1.0,
               strength: float = 1.0, behind: float | None = None) -> RigLight:
    """A soft panel just behind and above the camera, facing ``target``.

    Args:
        eye, target: camera position and the point it looks at [3].
        up: the stage's up axis.
        behind: how far behind the camera the panel may go (stage units; the free space
            there); None = 0.25 m.
    """
    up = _unit(up)
    m = 1.0 / meters_per_unit
    view = _unit(np.asarray(target, float) - eye)
    back = 0.25 * m if behind is None else max(0.0, min(0.25 * m, behind))
    centre = np.asarray(eye, float) - view * back + up * 0.1 * m
    side = 0.6 * m
    dist = max(float(np.linalg.norm(np.asarray(target, float) - centre)), 0.3 * m)
    # On-axis irradiance of a small Lambertian panel: E = L * A / d^2.
    radiance = FILL_SHARE * INTERIOR_IRRADIANCE * dist**2 / (side * side)
    axis = np.cross(view, up)
    if np.linalg.norm(axis) < 1e-8:
        axis = horizontal_basis(up)[0]
    return RigLight("fill", "rect", np.array([1.0, 0.97, 0.93]) * radiance * strength,
                    centre=centre, normal=_unit(np.asarray(target, float) - centre), axis=axis, size=(side, side))


def interior_rig(enclosure: Enclosure, ray_distance, subject: np.ndarray, eye: np.ndarray, target: np.ndarray,
                 up: np.ndarray, meters_per_unit: float = 1.0, strength: float = 1.0,
                 behind: float | None = None) -> list[RigLight]:
    """Area lights under the ceiling over the subject's part of the room, and a camera-side fill.

    The lit area is the room box the enclosure rays saw, clipped to :data:`LIT_RADIUS_M`
    around the subject; it is split into cells of at most 2.5 m (at most 2 x 2), with one
    light under the ceiling at the centre of each (its own ray up finds the ceiling there,
    so sloped ceilings work); a light whose ray up finds nothing is left out.

    Args:
        enclosure: from :func:`pets_usd.render.enclosure.detect_enclosure`.
        ray_distance: the static scene's ray function (see there).
        subject: the subject's centre [3]; eye, target: the camera.
        behind: free space behind the camera (stage units), for the fill.
    """
    up = _unit(up)
    m = 1.0 / meters_per_unit
    a, b = horizontal_basis(up)
    subject = np.asarray(subject, float)
    corners = np.array([enclosure.lo, enclosure.hi])
    ca, cb = corners @ a, corners @ b
    r = LIT_RADIUS_M * m
    sa, sb = subject @ a, subject @ b
    a0, a1 = max(ca.min(), sa - r), min(ca.max(), sa + r)
    b0, b1 = max(cb.min(), sb - r), min(cb.max(), sb + r)
    na = int(np.clip(math.ceil((a1 - a0) / (2.5 * m)), 1, 2))
    nb = int(np.clip(math.ceil((b1 - b0) / (2.5 * m)), 1, 2))
    cells = [(a0 + (i + 0.5) * (a1 - a0) / na, b0 + (j + 0.5) * (b1 - b0) / nb) for i in range(na) for j in range(nb)]
    side_a = float(np.clip(0.45 * (a1 - a0) / na, 0.3 * m, 1.2 * m))
    side_b = float(np.clip(0.45 * (b1 - b0) / nb, 0.3 * m, 1.2 * m))
    h = subject @ up
    starts = np.array([ua * a + ub * b + h * up for ua, ub in cells])
    t = np.asarray(ray_distance(starts, np.repeat(up[None], len(starts), 0)), float)
    lights: list[RigLight] = []
    keep = np.isfinite(t)
    if keep.any():
        heights = t[keep] - CEILING_GAP_M * m
        # Irradiance straight below a small panel: L * A / d^2, summed as if the panels were one.
        d2 = float(np.mean((heights + (h - enclosure.lo @ up)) ** 2))
        radiance = INTERIOR_IRRADIANCE * d2 / (side_a * side_b * int(keep.sum()))
        for k, (start, height) in enumerate(zip(starts[keep], heights)):
            lights.append(RigLight(f"ceiling_{k}", "rect", np.array([1.0, 0.96, 0.9]) * radiance * strength,
                                   centre=start + up * height, normal=-up, axis=a, size=(side_a, side_b)))
    lights.append(fill_light(eye, target, up, meters_per_unit, strength, behind))
    return lights
