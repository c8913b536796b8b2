"""The model's conditions from a scene and a start pose: P_bg, P_limb, D_fg and the start frame.

One implementation shared by the dataset (training) and the generator
(inference), so the model sees the same thing in both.

The *start frame* is gravity-aligned: origin at the start root position,
rotated by the start heading (yaw about +Y) only. P_bg and the root poses G_t
are expressed in it, which makes the model invariant to where and which way a
clip starts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pets_usd.core.geometry.rotations import yaw_matrix, yaw_of
from pets_usd.core.geometry.se3 import invert_rigid, make_rigid, transform_points
from pets_usd.core.species.template import CatTemplate
from pets_usd.usd.scene import SceneMesh


@dataclass(frozen=True)
class ConditionConfig:
    """How conditions are sampled.

    Attributes:
        n_bg: background points sampled area-weighted from the scene.
        n_limb: limb vertices of the pet's rest mesh.
        radius: background triangles within this horizontal distance (metres) of the start are sampled.
    """

    n_bg: int = 2048
    n_limb: int = 256
    radius: float = 3.0


def start_frame(start_pose: np.ndarray) -> np.ndarray:
    """Gravity-aligned frame [4, 4] at the start: the start position, rotated by its yaw only."""
    return make_rigid(yaw_matrix(np.asarray(yaw_of(start_pose[:3, :3]))), start_pose[:3, 3])


def sample_surface(points: np.ndarray, faces: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """Area-weighted uniform samples [count, 3] on triangles."""
    tri = points[faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    total = area.sum()
    if not total > 0:
        raise ValueError("scene triangles have no area")
    pick = rng.choice(len(tri), size=count, p=area / total)
    u, v = rng.random(count), rng.random(count)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    t = tri[pick]
    return t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])


def crop_near(scene: SceneMesh, centre: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Triangles (points, faces), compacted, with a corner within ``radius`` (horizontally) of ``centre`` [3].

    Falls back to the whole scene when nothing is that near.
    """
    delta = scene.points[:, [0, 2]] - centre[[0, 2]]
    near = np.einsum("ij,ij->i", delta, delta) < radius * radius
    keep = near[scene.faces].any(1)
    faces = scene.faces[keep] if keep.any() else scene.faces
    used, inverse = np.unique(faces.ravel(), return_inverse=True)
    return scene.points[used], inverse.reshape(-1, 3)


def body_centre(template: CatTemplate) -> np.ndarray:
    """The rest mesh's centre [3] (bounding-box middle), canonical cat frame."""
    return 0.5 * (template.points.min(0) + template.points.max(0))


def limb_points(template: CatTemplate, count: int) -> np.ndarray:
    """``count`` limb vertices [count, 3] of the rest mesh, evenly spread over the limb vertex list."""
    ids = template.limb_vertex_ids()
    if len(ids) == 0:
        raise ValueError("the template has no limb vertices")
    pick = ids[np.linspace(0, len(ids) - 1, count).round().astype(int)]
    return template.points[pick]


def distance_to_scene(points: np.ndarray, faces: np.ndarray, query: np.ndarray) -> np.ndarray:
    """Exact distance [N] from query points [N, 3] to the nearest triangle (Ericson's closest point)."""
    a, b, c = (points[faces[:, k]] for k in range(3))
    out = []
    for p in np.atleast_2d(query):
        ab, ac, ap = b - a, c - a, p - a
        d1, d2 = (ab * ap).sum(1), (ac * ap).sum(1)
        bp = p - b
        d3, d4 = (ab * bp).sum(1), (ac * bp).sum(1)
        cp = p - c
        d5, d6 = (ab * cp).sum(1), (ac * cp).sum(1)
        vc = d1 * d4 - d3 * d2
        vb = d5 * d2 - d1 * d6
        va = d3 * d6 - d5 * d4
        denom = va + vb + vc
        denom = np.where(np.abs(denom) < 1e-30, 1e-30, denom)
        v, w = vb / denom, vc / denom
        closest = a + ab * v[:, None] + ac * w[:, None]  # interior
        with np.errstate(divide="ignore", invalid="ignore"):
            cases = [
                ((d1 <= 0) & (d2 <= 0), a),
                ((d3 >= 0) & (d4 <= d3), b),
                ((d6 >= 0) & (d5 <= d6), c),
                ((vc <= 0) & (d1 >= 0) & (d3 <= 0), a + ab * np.nan_to_num(d1 / (d1 - d3))[:, None]),
                ((vb <= 0) & (d2 >= 0) & (d6 <= 0), a + ac * np.nan_to_num(d2 / (d2 - d6))[:, None]),
                ((va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0),
                 b + (c - b) * np.nan_to_num((d4 - d3) / ((d4 - d3) + (d5 - d6)))[:, None]),
            ]
        for mask, point in reversed(cases):
            closest = np.where(mask[:, None], point, closest)
        out.append(np.sqrt(((closest - p) ** 2).sum(1).min()))
    return np.array(out)


def build_conditions(scene: SceneMesh, start_pose: np.ndarray, template: CatTemplate,
                     config: ConditionConfig = ConditionConfig(), rng: np.random.Generator | None = None) -> dict:
    """Conditions of one clip (numpy float32, except ``start_frame`` float64).

    Returns:
        dict with ``p_bg`` [n_bg, 3] (start frame), ``p_limb`` [n_limb, 3] (cat frame),
        ``d_fg`` [1], ``start_frame`` [4, 4] (world) and ``g0`` [4, 4] (start pose in the start frame).
    """
    rng = rng or np.random.default_rng(0)
    frame = start_frame(start_pose)
    pts, faces = crop_near(scene, start_pose[:3, 3], config.radius)
    world_bg = sample_surface(pts, faces, config.n_bg, rng)
    inv = invert_rigid(frame)
    centre_world = transform_points(start_pose, body_centre(template)[None])
    d_fg = distance_to_scene(pts, faces, centre_world)
    return {
        "p_bg": transform_points(inv, world_bg).astype(np.float32),
        "p_limb": limb_points(template, config.n_limb).astype(np.float32),
        "d_fg": d_fg.astype(np.float32).reshape(1),
        "start_frame": frame,
        "g0": (inv @ start_pose).astype(np.float32),
    }
