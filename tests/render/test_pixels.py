"""Pixel tests on tiny real Mitsuba renders."""

from __future__ import annotations

import numpy as np
import pytest

from pets_usd.render import render_stage
from pets_usd.render.outputs import read_exr_metadata, read_image
from tests.render import stages


def test_object_at_plus_x_of_camera_lands_on_the_right(tmp_path, tiny):
    stage = stages.marker_stage(tmp_path / "marker.usda")
    res = render_stage(stage, tmp_path / "out", tiny(width=48, height=36, spp=8))
    img = read_image(res.png[0])
    red = img[..., 0] - img[..., 1]
    h, w = red.shape
    assert red[:, w // 2 :].sum() > 20 * max(red[:, : w // 2].sum(), 1e-3)
    # Vertically centred marker: equal amounts in the top and bottom halves (camera not upside down).
    top, bottom = red[: h // 2].sum(), red[h // 2 :].sum()
    assert abs(top - bottom) < 0.25 * (top + bottom)


@pytest.mark.parametrize("albedo,variant", [(0.5, "auto"), (0.2, "auto"), (0.5, "scalar_rgb")])
def test_flat_lit_plane_gives_the_expected_srgb_value(tmp_path, tiny, albedo, variant):
    """A Lambertian plane of albedo a under a unit white dome reflects radiance a: sRGB(a)."""
    stage = stages.flat_plane_stage(tmp_path / "plane.usda", albedo=albedo)
    res = render_stage(stage, tmp_path / "out", tiny(spp=16, formats=("png", "exr"), variant=variant))
    if variant != "auto":
        assert res.variant == variant
    png = read_image(res.png[0])[..., :3] * 255.0
    expected = 255.0 * (1.055 * albedo ** (1 / 2.4) - 0.055)
    assert abs(png.mean() - expected) < 1.5, (png.mean(), expected)
    exr = read_image(res.exr[0])
    assert abs(exr[..., :3].mean() - albedo) < 0.01
    assert exr[..., 3].min() == pytest.approx(1.0)


def test_exr_metadata_round_trip(tmp_path, tiny):
    path = stages.cube_on_plane_stage(tmp_path / "cube.usda")
    res = render_stage(path, tmp_path / "out", tiny(formats=("exr",), frames=(2, 3)))
    assert [p.name for p in res.exr] == ["cube.0002.exr", "cube.0003.exr"]
    meta = read_exr_metadata(res.exr[1])
    assert meta["pets_usd:stage"] == str(path.resolve())
    assert meta["pets_usd:timeCode"] == pytest.approx(3.0)
    assert meta["pets_usd:camera"] == "auto"
    assert meta["pets_usd:variant"] == res.variant
    assert meta["pets_usd:spp"] == 4
    img = read_image(res.exr[0])
    assert img.shape == (24, 32, 4)
    w2c = np.array(meta["worldToCamera"], dtype=float).reshape(4, 4)
    origin_in_camera = np.array([0.0, 0.0, 0.0, 1.0]) @ w2c
    assert origin_in_camera[2] < 0  # the framed scene is in front of the camera (USD cameras look down -Z)
    assert meta["pets_usd:fovX"] > 1


def mask_bbox(mask: np.ndarray) -> np.ndarray:
    """Pixel bounding box of a mask, (x0, x1, y0, y1) in pixel-edge coordinates (pixel i spans [i, i+1])."""
    ys, xs = np.nonzero(mask)
    assert len(xs), "nothing found in the image"
    return np.array([xs.min(), xs.max() + 1, ys.min(), ys.max() + 1], dtype=float)


def points_bbox(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.array([u.min(), u.max(), v.min(), v.max()])


def project_usd_camera(stage, camera: str, time: float, points: np.ndarray, width: int, height: int):
    """Pixel coordinates of world ``points`` through the USD camera's own GfFrustum (independent of the renderer)."""
    from pxr import Gf, Usd, UsdGeom

    frustum = UsdGeom.Camera(stage.GetPrimAtPath(camera)).GetCamera(Usd.TimeCode(time)).frustum
    vp = frustum.ComputeViewMatrix() * frustum.ComputeProjectionMatrix()
    ndc = np.array([vp.Transform(Gf.Vec3d(*map(float, p))) for p in points])
    return (ndc[:, 0] + 1) / 2 * width, (1 - ndc[:, 1]) / 2 * height


def project_exr_camera(meta: dict, points: np.ndarray, width: int, height: int):
    """Pixel coordinates of world ``points`` through the camera an EXR records (worldToCamera, row vectors,
    looking down -Z; fovX horizontal, degrees)."""
    w2c = np.array(meta["worldToCamera"], dtype=float).reshape(4, 4)
    pc = np.c_[points, np.ones(len(points))] @ w2c
    assert (pc[:, 2] < 0).all(), "points behind the camera"
    f = (width / 2) / np.tan(np.radians(meta["pets_usd:fovX"]) / 2)
    return width / 2 + f * pc[:, 0] / -pc[:, 2], height / 2 - f * pc[:, 1] / -pc[:, 2]


# Where an object's silhouette may sit from its projected outline: each bbox edge is quantised to a
# whole pixel (up to 0.5 px) and an anti-aliased edge pixel counts once it is about half covered (up
# to 0.5 px more), so 1.5 px leaves 0.5 px for path-tracing noise at the threshold. Every motion
# below moves the object by 3.5 px or more per frame, so a neighbouring frame fails.
EDGE_PX = 1.5
# The bent strip's raised end is seen nearly edge-on: a sliver under 2 px wide whose last corner
# pixel is less than half covered, so that one edge may fall up to 1 px further short. Its
# silhouette moves 7 px or more in some edge from one frame to the next.
SLIVER_EDGE_PX = EDGE_PX + 1.0


def test_moving_cube_lands_where_the_camera_projects_it_at_each_frame(tmp_path, tiny):
    """The box slides 0.3 m along +X per frame (frames 1..5); at every frame its red silhouette covers
    the box's projected corners, so a wrong time code (off by one) or a mirrored motion fails."""
    from pxr import Gf, Usd, UsdGeom

    path = stages.cube_on_plane_stage(tmp_path / "cube.usda")
    stage = Usd.Stage.Open(str(path))
    stages.add_camera(stage, "/World/Cam", (0, 2.0, 4.0), (0, 0.5, 0))
    stage.GetRootLayer().Save()
    w, h = 96, 72  # the camera's 36 x 27 mm aperture: 4:3
    res = render_stage(path, tmp_path / "out", tiny(width=w, height=h, spp=8, frames=(1, 5)))
    assert res.camera == "/World/Cam" and res.times == [1.0, 2.0, 3.0, 4.0, 5.0]
    box = UsdGeom.Cube(stage.GetPrimAtPath("/World/Box"))
    centres = []
    for t, png in zip(res.times, res.png):
        img = read_image(png)[..., :3]
        red = img[..., 0] - img[..., 1] > 0.15  # the box's lit faces read 0.4-0.57; the grey floor 0
        xf = box.ComputeLocalToWorldTransform(Usd.TimeCode(t))
        corners = np.array([xf.Transform(Gf.Vec3d(x, y, z)) for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
        expected = points_bbox(*project_usd_camera(stage, "/World/Cam", t, corners, w, h))
        seen = mask_bbox(red)
        assert np.abs(seen - expected).max() < EDGE_PX, (t, seen, expected)
        centres.append(seen[:2].mean())
    assert np.all(np.diff(centres) > 3.5)  # +X in the world is to the right in this camera, every frame


def test_fixed_seed_renders_identical_bytes(tmp_path, tiny):
    path = stages.cube_on_plane_stage(tmp_path / "cube.usda")
    r1 = render_stage(path, tmp_path / "a", tiny(frames=(2, 2)))
    r2 = render_stage(path, tmp_path / "b", tiny(frames=(2, 2)))
    assert r1.png[0].read_bytes() == r2.png[0].read_bytes()


def test_skinned_strip_lands_where_usdskel_puts_it_at_each_frame(tmp_path, tiny):
    """The strip bends 90 degrees up over frames 0..2: its blue silhouette at each frame covers UsdSkel's
    skinned points at that frame, projected through the camera the EXR records."""
    from pxr import Usd

    from tests.foundation_helpers import usd_skinned_world_points

    path = stages.skinned_strip_stage(tmp_path / "strip.usda")
    w, h = 96, 72
    res = render_stage(path, tmp_path / "out", tiny(width=w, height=h, spp=8, formats=("png", "exr")))
    assert len(res.png) == 3
    stage = Usd.Stage.Open(str(path))
    tops = []
    for t, png, exr in zip(res.times, res.png, res.exr):
        img = read_image(png)[..., :3]
        blue = img[..., 2] - img[..., 0] > 0.15  # the strip reads 0.3-0.5; its blue bounce light on the floor 0.1 at most
        u, v = project_exr_camera(read_exr_metadata(exr), usd_skinned_world_points(stage, "/World/Strip", t), w, h)
        seen, expected = mask_bbox(blue), points_bbox(u, v)
        assert np.abs(seen - expected).max() < SLIVER_EDGE_PX, (t, seen, expected)
        tops.append(seen[2])
    assert tops[0] - tops[2] > 3.5  # the bent tip rises in the image


def test_z_up_stage_with_default_lights(tmp_path, tiny):
    """A Z-up stage without lights or camera: auto camera + default rig see the floor and the red box."""
    path = stages.cube_on_plane_stage(tmp_path / "zup.usda", up="Z")
    res = render_stage(path, tmp_path / "out", tiny(width=64, height=48, spp=8, frames=(3, 3)))
    img = read_image(res.png[0])
    redness = img[..., 0] - img[..., 2]
    assert (redness > 0.25).sum() >= 4  # the box
    assert img.mean() > 0.2  # lit, not black


def test_gif_and_mp4_have_the_requested_frame_count(tmp_path, tiny):
    from pets_usd.render.outputs import count_gif_frames, count_mp4_frames

    path = stages.cube_on_plane_stage(tmp_path / "cube.usda")
    res = render_stage(path, tmp_path / "out", tiny(formats=("gif", "mp4"), frames=(1, 4), contact_sheet=True))
    assert count_gif_frames(res.gif) == 4
    assert count_mp4_frames(res.mp4) == 4
    assert res.png == [] and res.exr == []
    sheet = read_image(res.contact_sheet)
    assert sheet.shape[0] > 2 * 24 and sheet.shape[1] > 2 * 32  # a 2x2 grid


def test_refuses_to_overwrite_without_force(tmp_path, tiny):
    from pets_usd.core.errors import OutputExistsError

    path = stages.cube_on_plane_stage(tmp_path / "cube.usda")
    render_stage(path, tmp_path / "out", tiny(frames=(1, 1)))
    before = (tmp_path / "out" / "png" / "cube.0001.png").read_bytes()
    with pytest.raises(OutputExistsError):
        render_stage(path, tmp_path / "out", tiny(frames=(1, 1), spp=8))
    assert (tmp_path / "out" / "png" / "cube.0001.png").read_bytes() == before
    render_stage(path, tmp_path / "out", tiny(frames=(1, 1), spp=8, force=True))
    assert (tmp_path / "out" / "png" / "cube.0001.png").read_bytes() != before


def test_variant_auto_prefers_llvm_and_falls_back_to_scalar_with_a_warning(monkeypatch):
    from pets_usd.render import variant as v

    if v.find_libllvm19() is not None:
        assert v.resolve_variant("auto") == "llvm_ad_rgb"
    monkeypatch.setattr(v, "find_libllvm19", lambda: None)
    with pytest.warns(RuntimeWarning, match="libLLVM 19 not found"):
        assert v.resolve_variant("auto") == "scalar_rgb"
    with pytest.raises(ValueError, match="unknown Mitsuba variant"):
        v.resolve_variant("cuda_ad_rgb")


def test_scalar_and_llvm_agree_on_a_textured_card(tmp_path, tiny):
    from pets_usd.render.variant import find_libllvm19

    if find_libllvm19() is None:
        import os
        import shutil

        if os.environ.get("CI") and shutil.which("apt-get"):  # make install puts it there: its absence is a failure
            pytest.fail("CI is set and apt-get exists, but libLLVM 19 is missing: llvm_ad_rgb would not be tested")
        pytest.skip("libLLVM 19 not installed: llvm_ad_rgb unavailable")
    path = stages.textured_card_stage(tmp_path / "card.usda")
    a = read_image(render_stage(path, tmp_path / "s", tiny(spp=16, variant="scalar_rgb")).png[0])
    b = read_image(render_stage(path, tmp_path / "l", tiny(spp=16, variant="llvm_ad_rgb")).png[0])
    assert np.abs(a.mean(axis=(0, 1)) - b.mean(axis=(0, 1))).max() < 0.02


def test_in_memory_stage_and_empty_stage(tmp_path, tiny):
    from pxr import Usd, UsdGeom, UsdLux

    stage = Usd.Stage.CreateInMemory()
    UsdGeom.Sphere.Define(stage, "/Ball")
    UsdLux.DomeLight.Define(stage, "/Sky")
    res = render_stage(stage, tmp_path / "mem", tiny())
    assert [p.name for p in res.png] == ["render.0000.png"]
    img = read_image(res.png[0])
    assert np.abs(img[12, 16] - img[0, 0]).mean() > 0.2  # the grey ball sits in the middle, before the white sky
    empty = Usd.Stage.CreateInMemory()
    with pytest.warns(UserWarning, match="no renderable geometry"):
        render_stage(empty, tmp_path / "empty", tiny())
