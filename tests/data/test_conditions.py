"""build_conditions reuses per-scene precomputation across clips; its conditions stay bit-identical to the
per-crop functions (crop_near, sample_background, distance_to_scene) for the same generator."""

from __future__ import annotations

import numpy as np
import pytest

from pets_usd.core.geometry.se3 import transform_points
from pets_usd.core.species.template import default_cat
from pets_usd.data.conditions import (
    ConditionConfig,
    body_centre,
    build_conditions,
    crop_near,
    distance_to_scene,
    sample_background,
    sample_surface,
)
from pets_usd.usd.scene import SceneMesh


def _box(lo, hi):
    v = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], float)
    quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    return SceneMesh(v, np.array([t for q in quads for t in ([q[0], q[1], q[2]], [q[0], q[2], q[3]])]))


def _grid_floor(n, size=6.0):
    g = np.linspace(-size / 2, size / 2, n + 1)
    gx, gz = np.meshgrid(g, g)
    pts = np.stack([gx.ravel(), np.zeros(gx.size), gz.ravel()], 1)
    i = np.arange(gx.size).reshape(n + 1, n + 1)
    a, b, c, d = i[:-1, :-1].ravel(), i[:-1, 1:].ravel(), i[1:, 1:].ravel(), i[1:, :-1].ravel()
    return SceneMesh(pts, np.concatenate([np.stack([a, c, b], 1), np.stack([a, d, c], 1)]))


SCENES = {
    "boxes": SceneMesh.concat([_box((-4, -0.1, -4), (4, 0, 4)), _box((0.5, 0, -0.4), (1.3, 0.7, 0.4)),
                               _box((-2, 0, 1), (-1, 0.45, 2.5))]),
    "dense": SceneMesh.concat([_grid_floor(120), _box((0.5, 0, -0.4), (1.3, 0.7, 0.4))]),
}


def _reference(scene, pose, template, cfg, rng):
    """p_bg (world) and d_fg as the per-crop functions give them."""
    pts, faces = crop_near(scene, pose[:3, 3], cfg.radius)
    s = float(template.skeleton.body_scale) if cfg.body_units else 1.0
    world_bg = sample_background(pts, faces, pose[:3, 3], cfg, s, rng)
    d_fg = distance_to_scene(pts, faces, transform_points(pose, body_centre(template)[None]))
    return world_bg, d_fg


@pytest.mark.parametrize("name", sorted(SCENES))
def test_conditions_are_bit_identical_to_the_per_crop_functions(name):
    scene, template = SCENES[name], default_cat()
    rng = np.random.default_rng(4)
    configs = [ConditionConfig(n_bg=512), ConditionConfig(n_bg=256, near_share=0.6),
               ConditionConfig(n_bg=128, radius=0.05, near_share=0.3)]  # a crop that can be empty
    for cfg in configs:
        for k in range(6):
            pose = np.eye(4)
            yaw = rng.uniform(-np.pi, np.pi)
            pose[:3, :3] = [[np.cos(yaw), 0, np.sin(yaw)], [0, 1, 0], [-np.sin(yaw), 0, np.cos(yaw)]]
            pose[:3, 3] = [rng.uniform(-3.5, 3.5), rng.choice([0.0, 0.45, 0.7, 1.5]), rng.uniform(-3.5, 3.5)]
            got = build_conditions(scene, pose, template, cfg, np.random.default_rng([k, 1]))
            world_bg, d_fg = _reference(scene, pose, template, cfg, np.random.default_rng([k, 1]))
            frame = got["start_frame"]
            np.testing.assert_array_equal(_local(frame, world_bg), got["p_bg"])
            assert got["d_fg"].tobytes() == d_fg.astype(np.float32).reshape(1).tobytes()


def _local(frame, world):
    from pets_usd.core.geometry.se3 import invert_rigid

    return transform_points(invert_rigid(frame), world).astype(np.float32)


def test_surface_samples_draw_as_generator_choice_does():
    scene = SCENES["dense"]
    tri = scene.points[scene.faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    a, b = np.random.default_rng(9), np.random.default_rng(9)
    got = sample_surface(scene.points, scene.faces, 500, a)
    pick = b.choice(len(tri), size=500, p=area / area.sum())
    u, v = b.random(500), b.random(500)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    t = tri[pick]
    np.testing.assert_array_equal(got, t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0]))
    assert a.random() == b.random()


def test_a_scene_is_freed_after_its_conditions():
    """The per-scene precomputation lives as long as the scene, not longer: training's augmentation
    moves the scene of every window it reads (a new SceneMesh each time), and a prep that held its scene
    kept all of them (a 1280-clip corpus: 21.8 GB resident before the 2 x 7997 training reads were done,
    0.85 GB with the prep's reference weak)."""
    import gc
    import weakref

    from pets_usd.usd import scene_cache

    dense = SCENES["dense"]
    scene = SceneMesh(dense.points + 0.25, dense.faces.copy())  # a moved copy, as the augmentation makes
    alive, before = weakref.ref(scene), len(scene_cache._MEMOS)
    pose = np.eye(4)
    pose[:3, 3] = [1.0, 0.0, 1.0]
    for k in range(2):  # the second call reuses the scene's prep (and its face grid)
        build_conditions(scene, pose, default_cat(), ConditionConfig(n_bg=256), np.random.default_rng(k))
    del scene
    gc.collect()
    assert alive() is None
    assert len(scene_cache._MEMOS) == before
