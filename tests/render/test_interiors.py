"""Interiors: a closed room with a ceiling and no lights renders lit, with the cat visible where it moves."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Usd, UsdGeom

from pets_usd.render import RenderSettings, render_stage
from pets_usd.render.exposure import luminance
from pets_usd.render.outputs import read_exr_metadata, read_image
from tests.render.rooms import cat_shot_in, closed_room_cat_shot
from tests.render.test_pixels import project_exr_camera

W, H = 96, 72
#: the cat's half length (m): the template is 0.45 m nose to rump
CAT_HALF_M = 0.2


def _root_world(stage: Usd.Stage, t: float) -> np.ndarray:
    m = np.array(UsdGeom.Xformable(stage.GetPrimAtPath("/Shot/Cat")).ComputeLocalToWorldTransform(Usd.TimeCode(t)))
    return m[3, :3]


def _window(meta: dict, centre: np.ndarray) -> np.ndarray:
    """Pixels within the cat's projected half length of the projected root [H, W] bool."""
    u, v = project_exr_camera(meta, np.array([centre]), W, H)
    w2c = np.array(meta["worldToCamera"], float).reshape(4, 4)
    depth = -(np.r_[centre, 1.0] @ w2c)[2]
    f = (W / 2) / np.tan(np.radians(meta["pets_usd:fovX"]) / 2)
    r = f * CAT_HALF_M / depth
    yy, xx = np.mgrid[0:H, 0:W] + 0.5
    return (xx - u[0]) ** 2 + (yy - v[0]) ** 2 <= r * r


@pytest.fixture(scope="module")
def room_render(tmp_path_factory):
    folder = tmp_path_factory.mktemp("interior")
    shot, _ = closed_room_cat_shot(folder / "shot")
    res = render_stage(shot, folder / "out", RenderSettings(width=W, height=H, spp=8, frames=(0, 7), step=7,
                                                            auto_camera=True, formats=("png", "exr")))
    return shot, res


def test_closed_room_without_lights_is_lit(room_render):
    """Before the interior rig such a room rendered a mean pixel of 5e-6 (the sun and sky are outside)."""
    _, res = room_render
    assert res.lighting == "interior"
    raw = read_image(res.exr[0])[..., :3]
    # The ceiling lights give the floor an irradiance of about pi, so a floor of albedo a reflects about a;
    # the synthetic rooms' floors and walls have albedos of 0.45 to 0.85, less on walls further from the
    # lights: a raw mean of a tenth of the darkest albedo is still 10^4 times the old black frame.
    assert raw.mean() > 0.045, raw.mean()
    png = read_image(res.png[0])[..., :3]
    # Displayed: the exposure brings the log-average to middle grey (sRGB 0.46). Contrast: the 2nd to 98th
    # percentile spread of luminance; the black frame had none, and the cat's coat alone (more than 2% of
    # the frame) reads 0.1 or more above or below the floor.
    y = luminance(png)
    assert 0.25 < png.mean() < 0.75, png.mean()
    spread = np.percentile(y, 98) - np.percentile(y, 2)
    assert spread > 0.1, spread


def assert_cat_moves(shot, res) -> None:
    """Frames 0 and 7 differ around the cat's projected root (where it was and where it went) far more
    than elsewhere (sampling noise and the denoiser only)."""
    stage = Usd.Stage.Open(str(shot))
    first, last = (read_image(p)[..., :3] for p in res.png)
    diff = np.abs(last - first).mean(axis=2)
    meta = [read_exr_metadata(p) for p in res.exr]
    near = _window(meta[0], _root_world(stage, res.times[0])) | _window(meta[1], _root_world(stage, res.times[1]))
    assert near.sum() >= 20, "the cat's root projects to almost nothing: camera too far"
    assert 0 < near.mean() < 0.5
    # A cat pixel (orange coat, 0.5-0.7) left for the floor (0.3-0.5) changes by 0.1 or more; the moving
    # cat covers at least a third of its windows, so 0.03 there; the rest changes by noise only (< 0.01).
    assert diff[near].mean() > 3.0 * diff[~near].mean(), (diff[near].mean(), diff[~near].mean())
    assert diff[near].mean() > 0.03


def test_the_cat_is_visible_where_it_moves(room_render):
    shot, res = room_render
    assert_cat_moves(shot, res)


def test_real_furnished_room_is_lit(shared_data, tmp_path):
    """The Van Gogh bedroom (a real interior: sloped ceiling, no lights), imported with ``pets-usd import mesh``."""
    from pets_usd.cli.main import main

    room = tmp_path / "room.usda"
    ply = shared_data / "rooms" / "van-gogh-room.mesh.ply"
    assert main(["import", "mesh", str(ply), "-o", str(room), "--up", "z", "--units", "m"]) == 0
    shot, _ = cat_shot_in(room, tmp_path / "shot")
    res = render_stage(shot, tmp_path / "out", RenderSettings(width=W, height=H, spp=8, frames=(0, 7), step=7,
                                                              auto_camera=True, formats=("png", "exr")))
    assert res.lighting == "interior"
    # The PLY holds no colour or texture (normals and uvs only); the importer binds no material (trimesh's
    # placeholder is dropped), so the room renders at the default albedo 0.18 (0.051 with the placeholder):
    # under the ceiling lights' irradiance of about pi a raw mean of a fifth of the placeholder's albedo is
    # still 2000 times the old black frame.
    raw = read_image(res.exr[0])[..., :3]
    assert raw.mean() > 0.01, raw.mean()
    y = luminance(read_image(res.png[0])[..., :3])
    assert np.percentile(y, 98) - np.percentile(y, 2) > 0.1
    assert_cat_moves(shot, res)
