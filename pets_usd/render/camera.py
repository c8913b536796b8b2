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
        clearance_m: the camera keeps at least this far (metres) from walls and
            ceilings in front of which it is moved (inside a room's free space).
        follow: a camera that follows the subject frame by frame (see
            :func:`follow_path`) instead of one fixed view of its whole path.
        subject_height: ``follow``: the share of the frame height the subject's
            own height should fill.
        follow_window: ``follow``: frames averaged to smooth the camera's motion.
    """

    fov_x: float = 40.0
    azimuth: float = 45.0
    elevation: float = 22.0
    margin: float = 1.15
    min_radius_m: float = 0.3
    clearance_m: float = 0.2
    follow: bool = False
    subject_height: float = 0.3
    follow_window: int = 15


def _candidates(cfg: FramingConfig) -> list[tuple[float, float]]:
    """(azimuth, elevation) views in order of preference."""
    a = cfg.azimuth
    return [(az, el) for el in (cfg.elevation, cfg.elevation + 18.0, cfg.elevation + 36.0)
            for az in (a, -a, 180 - a, a - 180, 0.0, 90.0, -90.0, 180.0)]


def _horizontal_front(front: np.ndarray, up: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(unit up, unit front in the horizontal plane, left = up x front)."""
    up = np.asarray(up, float) / np.linalg.norm(up)
    front = np.asarray(front, float) - np.dot(front, up) * up
    if np.linalg.norm(front) < 1e-8:
        front = np.cross(up, np.roll(up, 1))
    front = front / np.linalg.norm(front)
    return up, front, np.cross(up, front)


def _seen(ray_distance, eyes: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Share of ``pts`` [K, 3] each eye [E, 3] sees without static geometry in the way [E]."""
    o = np.repeat(eyes, len(pts), axis=0)
    v = np.tile(pts, (len(eyes), 1)) - o
    length = np.linalg.norm(v, axis=1)
    t = np.asarray(ray_distance(o, v / np.maximum(length, 1e-12)[:, None]), float)
    return (t >= length * 0.995).reshape(len(eyes), len(pts)).mean(axis=1)


def _free_distance(ray_distance, origins: np.ndarray, dirs: np.ndarray, start: float, clearance: float) -> np.ndarray:
    """How far from ``origins`` along ``dirs`` a camera may go: the first static surface past ``start``, less
    ``clearance`` (and never more than 90% of the way to it); inf when nothing is hit."""
    free = np.asarray(ray_distance(origins + dirs * start, dirs), float) + start
    return np.minimum(free * 0.9, free - clearance)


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
    up, front, left = _horizontal_front(front, up)
    tan_x = math.tan(math.radians(cfg.fov_x) / 2.0) / cfg.margin
    tan_y = tan_x / max(aspect, 1e-6)
    # The box to keep in view: the path's box, widened to the context size in every axis.
    half = np.maximum((hi - lo) / 2.0, cfg.min_radius_m / meters_per_unit)
    corners = centre + half * np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    # Aim a little below the centre of the path so that the floor under it shows.
    target = centre - up * float(np.abs(half @ np.abs(up))) * 0.1
    dirs = np.array([_direction(front, left, up, az, el) for az, el in _candidates(cfg)])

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
        free = _free_distance(ray_distance, np.repeat(target[None], len(dirs), 0), dirs, radius * 0.5,
                              cfg.clearance_m / meters_per_unit)
        dists = np.minimum(distance, np.maximum(free, radius * 0.25))
    eyes = target + dirs * dists[:, None]
    best = 0
    if ray_distance is not None and subject_points is not None and len(subject_points):
        seen = _seen(ray_distance, eyes, np.asarray(subject_points, float))
        # Prefer seeing the subject; then a camera that did not have to move in; then the order.
        score = seen - 0.15 * (1.0 - dists / distance)
        best = int(np.argmax(score >= score.max() - 1e-9))
    eye, dist = eyes[best], float(dists[best])
    far = (dist + radius) * 20.0
    return CameraPose(look_at(eye, target, up), cfg.fov_x, near=max(dist * 1e-3, 1e-4), far=far, source="auto")


def _moving_average(x: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average along axis 0 (edges padded with the end values)."""
    k = max(1, int(window)) | 1
    if k == 1 or len(x) < 2:
        return np.asarray(x, float).copy()
    pad = k // 2
    xp = np.concatenate([np.repeat(x[:1], pad, 0), x, np.repeat(x[-1:], pad, 0)])
    c = np.cumsum(np.concatenate([np.zeros((1,) + xp.shape[1:]), xp]), axis=0)
    return (c[k:] - c[:-k]) / k


def _moving_min(x: np.ndarray, window: int) -> np.ndarray:
    pad = max(1, int(window)) // 2
    xp = np.concatenate([np.repeat(x[:1], pad), x, np.repeat(x[-1:], pad)])
    return np.array([xp[i : i + 2 * pad + 1].min() for i in range(len(x))])


def follow_path(
    centres: np.ndarray,
    subject_size: float,
    subject_height: float,
    front: np.ndarray,
    up: np.ndarray,
    aspect: float,
    meters_per_unit: float = 1.0,
    config: FramingConfig | None = None,
    ray_distance=None,
    subject_points: list[np.ndarray] | None = None,
) -> list[CameraPose]:
    """One camera per frame that follows the subject from one fixed side.

    The camera looks at the subject's (smoothed) centre from a distance at which the
    subject's height fills :attr:`FramingConfig.subject_height` of the frame (and the
    whole subject fits). Its direction is one of :func:`frame_path`'s candidate views,
    the one that sees most of the subject over the shot without static geometry in the
    way; per frame it moves in front of walls and under ceilings (keeping
    :attr:`FramingConfig.clearance_m`), smoothed so that it never jumps.

    Args:
        centres: the subject's centre per frame [T, 3] (world).
        subject_size: radius of the subject's bounding sphere (stage units).
        subject_height: its extent along ``up`` (stage units).
        front, up, aspect, meters_per_unit, config, ray_distance: as :func:`frame_path`.
        subject_points: per frame, world points on the subject (for the visibility score).

    Example:
        >>> c = np.c_[np.linspace(0, 2, 5), np.full(5, 0.2), np.zeros(5)]
        >>> cams = follow_path(c, 0.3, 0.3, np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), 16 / 9)
        >>> len(cams), bool(cams[-1].position[0] > cams[0].position[0])
        (5, True)
    """
    cfg = config or FramingConfig()
    up, front, left = _horizontal_front(front, up)
    centres = np.asarray(centres, float)
    tan_x = math.tan(math.radians(cfg.fov_x) / 2.0)
    tan_y = tan_x / max(aspect, 1e-6)
    r = max(float(subject_size), 1e-6)
    # Height share f at distance d: subject_height / (2 d tan_y) = f; and the sphere must fit.
    d_height = float(subject_height) / (2.0 * max(cfg.subject_height, 1e-3) * tan_y)
    d_fit = r * cfg.margin / min(tan_x, tan_y) + r
    dist = max(d_height, d_fit)
    smooth = _moving_average(centres, cfg.follow_window)
    targets = smooth - up * 0.1 * float(subject_height)
    dirs = np.array([_direction(front, left, up, az, el) for az, el in _candidates(cfg)])
    clearance = cfg.clearance_m / meters_per_unit
    floor = r * 1.2  # never inside the subject
    best = 0
    if ray_distance is not None:
        sample = np.unique(np.linspace(0, len(centres) - 1, min(len(centres), 8)).round().astype(int))
        scores = []
        for d in dirs:
            o = targets[sample]
            free = _free_distance(ray_distance, o, np.repeat(d[None], len(o), 0), r, clearance)
            dk = np.clip(free, floor, dist)
            eyes = o + d * dk[:, None]
            if subject_points is not None:
                seen = np.mean([_seen(ray_distance, eyes[i : i + 1], subject_points[k])[0]
                                for i, k in enumerate(sample) if len(subject_points[k])] or [1.0])
            else:
                seen = 1.0
            scores.append(seen - 0.15 * float(np.mean(1.0 - dk / dist)))
        scores = np.array(scores)
        best = int(np.argmax(scores >= scores.max() - 1e-9))
    d = dirs[best]
    if ray_distance is not None:
        free = _free_distance(ray_distance, targets, np.repeat(d[None], len(targets), 0), r, clearance)
        dists = _moving_average(_moving_min(np.clip(free, floor, dist), cfg.follow_window), cfg.follow_window)
    else:
        dists = np.full(len(targets), dist)
    out = []
    for target, dt in zip(targets, dists):
        eye = target + d * dt
        out.append(CameraPose(look_at(eye, target, up), cfg.fov_x, near=max(dt * 1e-3, 1e-4),
                              far=(dt + r) * 40.0, source="auto"))
    return out
