"""The follow camera: the cat stays in the frame, at least 15% of its height, with the walls behind the camera."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Usd

from pets_usd.render.camera import FramingConfig
from pets_usd.render.scene import SceneConfig, StageScene
from pets_usd.render.variant import activate_variant
from tests.render.rooms import closed_room_cat_shot

W, H = 640, 360
#: the demo's promise: the cat fills at least this share of the frame height
MIN_HEIGHT_SHARE = 0.15


def _project(cam, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixel u, v and depth of world points through a CameraPose (USD camera: looks down -Z)."""
    local = (np.linalg.inv(cam.to_world) @ np.c_[pts, np.ones(len(pts))].T).T[:, :3]
    depth = -local[:, 2]
    f = (W / 2) / np.tan(np.radians(cam.fov_x) / 2)
    return W / 2 + f * local[:, 0] / depth, H / 2 - f * local[:, 1] / depth, depth


@pytest.fixture(scope="module")
def follow_scene(tmp_path_factory):
    shot, _ = closed_room_cat_shot(tmp_path_factory.mktemp("follow"), num_frames=24)
    stage = Usd.Stage.Open(str(shot))
    times = [float(t) for t in range(24)]
    scene = StageScene(stage, SceneConfig(W, H, 1, auto_camera=True, framing=FramingConfig(follow=True)), times,
                       activate_variant("auto"))
    return scene, times


def test_follow_camera_keeps_the_cat_big_and_in_frame(follow_scene):
    scene, times = follow_scene
    cat = next(m for m in scene.meshes if m.path.startswith("/Shot/Cat"))
    positions = []
    for t in times:
        cam = scene.camera_at(t)
        positions.append(cam.position)
        u, v, depth = _project(cam, cat.poser.points(t))
        assert (depth > 0).all(), t
        assert u.min() >= 0 and u.max() <= W and v.min() >= 0 and v.max() <= H, (t, u.min(), u.max(), v.min(), v.max())
        assert (v.max() - v.min()) / H >= MIN_HEIGHT_SHARE, (t, (v.max() - v.min()) / H)
    # It follows: the camera moves with the cat (the cat walks 0.8 m), and smoothly (no frame-to-frame jump
    # larger than a tenth of the walk).
    steps = np.linalg.norm(np.diff(positions, axis=0), axis=1)
    assert np.linalg.norm(positions[-1] - positions[0]) > 0.4
    assert steps.max() < 0.08, steps.max()


def test_follow_camera_stays_inside_the_room(follow_scene):
    """Inside the room's free space at every frame: from the eye, rays up and all around hit the room (the eye
    is under the ceiling and between the walls), none closer than half the clearance, and nothing static
    stands between the eye and the cat."""
    from pets_usd.render.enclosure import detect_enclosure

    scene, times = follow_scene
    assert scene.indoor
    clearance = FramingConfig().clearance_m
    dirs = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, -1]], float)
    cat = next(m for m in scene.meshes if m.path.startswith("/Shot/Cat"))
    for t in times:
        eye = scene.camera_at(t).position
        assert detect_enclosure(scene.ray_distance, eye[None], scene.up).enclosed == [True], t
        assert scene.ray_distance(np.repeat(eye[None], len(dirs), 0), dirs).min() > 0.5 * clearance, t
        pts = cat.poser.points(t)
        centre = (pts.min(0) + pts.max(0)) / 2
        gap = np.linalg.norm(centre - eye)
        assert scene.ray_distance(eye[None], ((centre - eye) / gap)[None])[0] >= gap, t
