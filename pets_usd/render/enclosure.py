"""Is the shot indoors? Rays from the camera and the subject against the static scene.

An origin is *enclosed* when its ray straight up hits geometry (a ceiling) within
reach and at least :data:`AROUND_FRACTION` of its horizontal rays hit geometry
(walls or furniture) within reach. The stage is treated as an interior when the
subject or the camera is enclosed: a ceiling over either blocks a sun and a sky.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: horizontal rays cast around every origin
AROUND_RAYS = 16
#: share of the horizontal rays that must hit for an origin to count as enclosed (a door or a
#: window may let a few out; 12 of 16 leaves room for two wide openings)
AROUND_FRACTION = 0.75
#: how far a ceiling or wall may be (metres) to enclose an origin
REACH_M = 25.0


@dataclass
class Enclosure:
    """What the rays found.

    Attributes:
        indoor: the subject or the camera is enclosed.
        enclosed: per origin, whether it is enclosed.
        above: per origin, distance to the geometry straight up (inf = none).
        around: per origin, share of horizontal rays that hit within reach.
        lo, hi: world box of the hit points around the first origin (the subject): its
            room's floor, walls and ceiling as far as the rays saw them.
    """

    indoor: bool
    enclosed: list[bool]
    above: list[float]
    around: list[float]
    lo: np.ndarray
    hi: np.ndarray


def horizontal_basis(up: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors spanning the plane perpendicular to ``up``."""
    up = np.asarray(up, float) / np.linalg.norm(up)
    a = np.cross(up, [1.0, 0.0, 0.0] if abs(up[0]) < 0.9 else [0.0, 0.0, 1.0])
    a /= np.linalg.norm(a)
    return a, np.cross(up, a)


def detect_enclosure(ray_distance, origins: np.ndarray, up: np.ndarray, meters_per_unit: float = 1.0) -> Enclosure:
    """Cast rays up, down and around every origin.

    Args:
        ray_distance: ``f(origins[N, 3], directions[N, 3]) -> t[N]`` against the static
            scene (inf where nothing is hit), or None (nothing to hit: outdoors).
        origins: [K, 3] world points (the subject's centre first, then the camera).
        up: the stage's up axis [3].
        meters_per_unit: stage units.

    Example:
        >>> e = detect_enclosure(None, np.zeros((1, 3)), np.array([0, 1.0, 0]))
        >>> e.indoor
        False
    """
    origins = np.atleast_2d(np.asarray(origins, float))
    up = np.asarray(up, float) / np.linalg.norm(up)
    reach = REACH_M / meters_per_unit
    if ray_distance is None:
        k = len(origins)
        return Enclosure(False, [False] * k, [math.inf] * k, [0.0] * k, origins[0].copy(), origins[0].copy())
    a, b = horizontal_basis(up)
    ang = 2.0 * np.pi * np.arange(AROUND_RAYS) / AROUND_RAYS
    around = np.cos(ang)[:, None] * a + np.sin(ang)[:, None] * b
    dirs = np.concatenate([up[None], -up[None], around])
    o = np.repeat(origins, len(dirs), axis=0)
    d = np.tile(dirs, (len(origins), 1))
    t = np.asarray(ray_distance(o, d), float).reshape(len(origins), len(dirs))
    hit = t <= reach
    above = [float(x) for x in t[:, 0]]
    share = [float(x) for x in hit[:, 2:].mean(axis=1)]
    enclosed = [bool(hit[i, 0] and share[i] >= AROUND_FRACTION) for i in range(len(origins))]
    pts = origins[0] + dirs[hit[0]] * t[0, hit[0]][:, None]
    pts = np.concatenate([origins[:1], pts]) if len(pts) else origins[:1]
    return Enclosure(any(enclosed), enclosed, above, share, pts.min(axis=0), pts.max(axis=0))
