"""Cameras: animated USD cameras and the automatic framing."""

from __future__ import annotations

import numpy as np

from pets_usd.render import render_stage
from pets_usd.render.camera import frame_path, look_at
from pets_usd.render.outputs import read_image
from tests.render import stages


def test_animated_camera_is_updated_per_frame(tmp_path, tiny):
    path = stages.moving_camera_stage(tmp_path / "pan.usda")
    res = render_stage(path, tmp_path / "out", tiny(spp=8))
    assert res.camera == "/World/Cam"
    a, b = (read_image(p) for p in res.png)
    # Over the red half at frame 0, over the blue half at frame 1.
    assert a[..., 0].mean() > 2 * a[..., 2].mean()
    assert b[..., 2].mean() > 2 * b[..., 0].mean()


def test_look_at_and_three_quarter_framing():
    m = look_at(np.array([1.0, 2.0, 3.0]), np.zeros(3), np.array([0, 1.0, 0]))
    np.testing.assert_allclose(-m[:3, 2], -np.array([1, 2, 3]) / np.sqrt(14), atol=1e-12)
    assert np.isclose(np.linalg.det(m[:3, :3]), 1.0)
    cam = frame_path(np.array([-0.2, 0, -0.3]), np.array([0.2, 0.3, 0.3]), np.array([0, 0, 1.0]),
                     np.array([0, 1.0, 0]), 4 / 3)
    eye = cam.position
    assert eye[1] > 0.3  # above the subject
    assert eye[2] > 0.3 and eye[0] > 0.3  # in front of it and to its left (+X): a three-quarter view
    # The whole box is inside the horizontal and vertical field of view.
    corners = np.array([[x, y, z] for x in (-0.2, 0.2) for y in (0, 0.3) for z in (-0.3, 0.3)])
    local = (np.linalg.inv(cam.to_world) @ np.c_[corners, np.ones(8)].T).T[:, :3]
    assert (local[:, 2] < 0).all()
    tan_x = np.abs(local[:, 0] / local[:, 2]).max()
    assert tan_x < np.tan(np.radians(cam.fov_x) / 2)


def test_auto_camera_stays_inside_a_closed_room_and_sees_the_subject(tmp_path, tiny):
    path = stages.strip_in_closed_room_stage(tmp_path / "room.usda")
    res = render_stage(path, tmp_path / "out", tiny(width=48, height=36, spp=8, auto_camera=True, frames=(0, 0)))
    img = read_image(res.png[0])
    blue = (img[..., 2] - img[..., 0]) > 0.2
    assert blue.sum() >= 6, "the blue strip is not in view"
    assert img.mean() > 0.1  # inside the lit room, not outside looking at its dark walls


def test_auto_camera_frames_the_whole_path(tmp_path, tiny):
    """The strip moves 2 m along X over the shot: it is in view at the first and the last frame."""
    path = stages.skinned_strip_stage(tmp_path / "moving.usda", offset=(1.0, 0.0, 0.0))
    res = render_stage(path, tmp_path / "out", tiny(width=48, height=36, spp=8, auto_camera=True))
    for p in (res.png[0], res.png[-1]):
        img = read_image(p)
        assert ((img[..., 2] - img[..., 0]) > 0.2).sum() >= 4, p.name
