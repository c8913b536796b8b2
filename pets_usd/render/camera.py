"""Cameras: UsdGeom.Camera -> Mitsuba perspective sensor, and automatic framing.

USD cameras look down -Z with +X right; Mitsuba's sensors look down +Z with +X
to the left, so ``to_world = usd_camera_to_world @ Scale(-1, 1, -1)`` (column
vectors). Scale and shear in the USD transform are removed (Mitsuba sensors need
a rigid transform). The field of view is USD's horizontal one (``fov_axis='x'``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pxr import Gf, Usd, UsdGeom

from pets_usd.core.errors import PetsError
from pets_usd.render.meshes import TRAVERSAL, gf_to_numpy


@dataclass
class CameraPose:
    """A pinhole camera in world space (stage units).

    Attributes:
        to_world: column-vector rigid transform [4, 4] of the USD camera (looks down its -Z).
        fov_x: horizontal field of view, degrees.
        near, far: clipping distances (stage units).
        source: the USD camera path, or ``"auto"``.
    """

    to_world: np.ndarray
    fov_x: float = 40.0
    near: float = 0.01
    far: float = 1e4
    source: str = "auto"

    @property
    def position(self) -> np.ndarray:
        return self.to_world[:3, 3]

    @property
    def forward(self) -> np.ndarray:
        return -self.to_world[:3, 2]

    def mitsuba_matrix(self) -> list[list[float]]:
        """The sensor's ``to_world`` as nested lists (column-vector convention)."""
        return (self.to_world @ np.diag([-1.0, 1.0, -1.0, 1.0])).tolist()


def _rigid(col: np.ndarray) -> np.ndarray:
    """Orthonormalise the rotation part of a column-vector 4x4 (keeps handedness of a proper rotation)."""
    out = np.eye(4)
    u, _, vt = np.linalg.svd(col[:3, :3])
    r = u @ vt
    if np.linalg.det(r) < 0:
        u[:, -1] *= -1
        r = u @ vt
    out[:3, :3] = r
    out[:3, 3] = col[:3, 3]
    return out


def usd_camera(stage: Usd.Stage, path: str, time: float) -> CameraPose:
    """The pose and lens of the UsdGeom.Camera at ``path`` at ``time``."""
    prim = stage.GetPrimAtPath(path)
    if not prim or not prim.IsA(UsdGeom.Camera):
        raise PetsError(f"{stage.GetRootLayer().identifier}: no UsdGeom.Camera at {path}")
    gf: Gf.Camera = UsdGeom.Camera(prim).GetCamera(Usd.TimeCode(time))
    if gf.projection == Gf.Camera.Orthographic:
        import warnings

        warnings.warn(f"{path}: orthographic camera rendered as a perspective one of the same horizontal field of view")
    col = gf_to_numpy(gf.transform).T
    clip = gf.clippingRange
    return CameraPose(_rigid(col), float(gf.GetFieldOfView(Gf.Camera.FOVHorizontal)), float(clip.min), float(clip.max), path)


def stage_cameras(stage: Usd.Stage) -> list[str]:
    """Paths of every camera on the stage, in traversal order."""
    return [str(p.GetPath()) for p in stage.Traverse(TRAVERSAL) if p.IsA(UsdGeom.Camera)]


def camera_varies(stage: Usd.Stage, path: str) -> bool:
    """Whether the camera's transform or lens might change over time."""
    prim = stage.GetPrimAtPath(path)
    p = prim
    while p and not p.IsPseudoRoot():
        x = UsdGeom.Xformable(p)
        if x and x.TransformMightBeTimeVarying():
            return True
        p = p.GetParent()
    cam = UsdGeom.Camera(prim)
    return any(a.ValueMightBeTimeVarying() for a in (cam.GetFocalLengthAttr(), cam.GetHorizontalApertureAttr()))


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Column-vector camera-to-world [4, 4] of a USD-style camera (looks down -Z) at ``target``.

    Example:
        >>> m = look_at(np.array([0, 0, 5.0]), np.zeros(3), np.array([0, 1.0, 0]))
        >>> (-m[:3, 2]).round(6).tolist()
        [0.0, 0.0, -1.0]
    """
    f = np.asarray(target, float) - np.asarray(eye, float)
    f = f / max(np.linalg.norm(f), 1e-12)
    up = np.asarray(up, float)
    r = np.cross(f, up)
    if np.linalg.norm(r) < 1e-8:
        r = np.cross(f, np.roll(up, 1))
    r = r / np.linalg.norm(r)
    u = np.cross(r, f)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = r, u, -f, eye
    return m


@dataclass
class FramingConfig:
    """How :func:`frame_path` places the automatic camera.

    Attributes:
        fov_x: horizontal field of view, degrees.
        azimuth: degrees from the subject's front towards its left (45 = three-quarter view).
        elevation: degrees above the horizon.
        margin: extra room around the subject's whole path (1 = tight).
        min_radius_m: the framed box reaches at least this far (metres) from its
            centre along every axis, so a subject that barely moves still shows
            its surroundings.
    """

    fov_x: float = 40.0
    azimuth: float = 45.0
    elevation: float = 22.0
    margin: float = 1.15
    min_radius_m: float = 0.3


def _direction(front, left, up, az_deg: float, el_deg: float) -> np.ndarray:
    az, el = math.radians(az_deg), math.radians(el_deg)
    d = math.cos(el) * (math.cos(az) * front + math.sin(az) * left) + math.sin(el) * up
    return d / np.linalg.norm(d)


def frame_path(
    bounds_min: np.ndarray,
    bounds_max: np.ndarray,
    front: np.ndarray,
    up: np.ndarray,
    aspect: float,
    meters_per_unit: float = 1.0,
    config: FramingConfig | None = None,
    ray_distance=None,
    subject_points: np.ndarray | None = None,
) -> CameraPose:
    """A three-quarter-view camera that sees the whole box ``[bounds_min, bounds_max]``.

    Candidate views are tried in order of preference (the configured azimuth on
    either side, then the back three-quarters, front, sides, back; at the
    configured elevation, then higher ones). With ``ray_distance`` (the scene
    without the subject), a camera that would sit behind a wall is moved in
    front of it, and the view that sees the most of ``subject_points`` without
    furniture in the way wins (earlier candidates win ties).

    Args:
        bounds_min, bounds_max: world box of the subject over all frames [3].
        front: the subject's facing direction [3] (world).
        up: the stage's up axis [3].
        aspect: image width / height.
        meters_per_unit: stage units, for :attr:`FramingConfig.min_radius_m`.
        ray_distance: optional ``f(origins[N, 3], directions[N, 3]) -> t[N]``,
            the distance to the nearest static surface along each ray (inf = none).
        subject_points: world points [K, 3] on the subject along its path.

    Example:
        >>> cam = frame_path(np.zeros(3) - 1, np.zeros(3) + 1, np.array([0, 0, 1.0]), np.array([0, 1.0, 0]), 4 / 3)
        >>> bool(np.dot(cam.forward, [0, 0, 1.0]) < 0)  # looks back at the front of the subject
        True
    """
    cfg = config or FramingConfig()
    lo, hi = np.asarray(bounds_min, float), np.asarray(bounds_max, float)
    centre = (lo + hi) / 2.0
    radius = max(float(np.linalg.norm(hi - lo)) / 2.0, cfg.min_radius_m / meters_per_unit, 1e-6) * cfg.margin
    up = np.asarray(up, float) / np.linalg.norm(up)
    front = np.asarray(front, float) - np.dot(front, up) * up
    if np.linalg.norm(front) < 1e-8:
        front = np.cross(up, np.roll(up, 1))
    front = front / np.linalg.norm(front)
    left = np.cross(up, front)
    tan_x = math.tan(math.radians(cfg.fov_x) / 2.0) / cfg.margin
    tan_y = tan_x / max(aspect, 1e-6)
    # The box to keep in view: the path's box, widened to the context size in every axis.
    half = np.maximum((hi - lo) / 2.0, cfg.min_radius_m / meters_per_unit)
    corners = centre + half * np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    # Aim a little below the centre of the path so that the floor under it shows.
    target = centre - up * float(np.abs(half @ np.abs(up))) * 0.1
    a = cfg.azimuth
    candidates = [(az, el) for el in (cfg.elevation, cfg.elevation + 18.0, cfg.elevation + 36.0)
                  for az in (a, -a, 180 - a, a - 180, 0.0, 90.0, -90.0, 180.0)]
    dirs = np.array([_direction(front, left, up, az, el) for az, el in candidates])

    def fit_distance(d: np.ndarray) -> float:
        """Least distance along ``d`` from ``target`` at which every corner is inside the (margined) view."""
        fwd = -d
        right = np.cross(fwd, up)
        right /= np.linalg.norm(right)
        cam_up = np.cross(right, fwd)
        rel = corners - target
        depth = rel @ d  # towards the camera
        need = np.maximum(np.abs(rel @ right) / tan_x, np.abs(rel @ cam_up) / tan_y) + depth
        return float(need.max())

    dists = np.array([fit_distance(d) for d in dirs])
    distance = dists.copy()
    if ray_distance is not None:
        # Start the wall test at the edge of the subject's sphere, so the subject's own furniture
        # does not count as a wall.
        free = np.asarray(ray_distance(target + dirs * radius * 0.5, dirs), float) + radius * 0.5
        dists = np.minimum(distance, np.maximum(free * 0.9, radius * 0.25))
    eyes = target + dirs * dists[:, None]
    best = 0
    if ray_distance is not None and subject_points is not None and len(subject_points):
        pts = np.asarray(subject_points, float)
        o = np.repeat(eyes, len(pts), axis=0)
        v = np.tile(pts, (len(eyes), 1)) - o
        length = np.linalg.norm(v, axis=1)
        t = np.asarray(ray_distance(o, v / np.maximum(length, 1e-12)[:, None]), float)
        seen = (t >= length * 0.995).reshape(len(eyes), len(pts)).mean(axis=1)
        # Prefer seeing the subject; then a camera that did not have to move in; then the order.
        score = seen - 0.15 * (1.0 - dists / distance)
        best = int(np.argmax(score >= score.max() - 1e-9))
    eye, dist = eyes[best], float(dists[best])
    far = (dist + radius) * 20.0
    return CameraPose(look_at(eye, target, up), cfg.fov_x, near=max(dist * 1e-3, 1e-4), far=far, source="auto")
