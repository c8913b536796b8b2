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

from pets_usd.geometry.rotations import yaw_matrix, yaw_of
from pets_usd.geometry.se3 import invert_rigid, make_rigid, transform_points
from pets_usd.species.template import CatTemplate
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
    """Triangles (points, faces) with a corner within ``radius`` (horizontally) of ``centre`` [3]."""
    d = np.linalg.norm((scene.points - centre)[:, [0, 2]], axis=1) < radius
    keep = d[scene.faces].any(1)
    if not keep.any():
        return scene.points, scene.faces
    return scene.points, scene.faces[keep]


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
    """Exact distance [N] from query points [N, 3] to the triangles."""
    import trimesh

    mesh = trimesh.Trimesh(points, faces, process=False)
    _, dist, _ = trimesh.proximity.closest_point(mesh, np.atleast_2d(query))
    return dist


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
