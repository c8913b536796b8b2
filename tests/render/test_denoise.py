"""Denoising: Open Image Denoise with Mitsuba's albedo and normal AOVs brings a few samples closer to the truth;
EXR keeps the raw beauty and the AOVs."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Usd

from pets_usd.render import RenderSettings, render_stage
from pets_usd.render.colour import to_display
from pets_usd.render.exposure import key_exposure
from pets_usd.render.exr_layers import read_exr_layers
from pets_usd.render.outputs import read_image
from pets_usd.render.scene import SceneConfig, StageScene
from pets_usd.render.variant import activate_variant
from tests.render import stages
from tests.render.rooms import closed_room_cat_shot

pytest.importorskip("pyoidn", reason="pyoidn (the denoise extra) is not installed")


def _psnr(a: np.ndarray, b: np.ndarray) -> float:
    return float(10 * np.log10(1.0 / np.mean((a - b) ** 2)))


def test_denoised_4_spp_is_closer_to_256_spp_than_raw(tmp_path):
    from pets_usd.render.denoise import denoise

    path = stages.cube_on_plane_stage(tmp_path / "cube.usda")
    stage = Usd.Stage.Open(str(path))
    mi = activate_variant("auto")

    def layers(spp: int):
        scene = StageScene(stage, SceneConfig(64, 48, spp, aovs=True), [3.0], mi)
        scene.set_time(3.0)
        return scene.render_layers(seed=spp)

    truth = to_display(layers(256)["beauty"])
    raw = layers(4)
    noisy = _psnr(to_display(raw["beauty"]), truth)
    clean = _psnr(to_display(denoise(raw["beauty"], raw["albedo"], raw["normal"])), truth)
    # 3 dB is half the squared error: a modest bar (OIDN usually gains far more at 4 spp).
    assert clean > noisy + 3.0, (noisy, clean)
    assert raw["albedo"].shape == (48, 64, 3) and raw["normal"].shape == (48, 64, 3)
    hit = raw["albedo"].sum(axis=2) > 0  # geometry (the sky has neither albedo nor normal)
    assert hit.mean() > 0.1  # the cube and the floor fill about a fifth of this frame; an empty AOV gives 0
    lengths = np.linalg.norm(raw["normal"], axis=2)[hit]
    assert np.median(lengths) == pytest.approx(1.0, abs=0.05)  # unit shading normals, shortened a little where the pixel filter mixes faces


def test_denoised_8_spp_interior_is_far_closer_to_the_truth(tmp_path):
    """An interior lit only by bounced light, the common case: 8 spp denoised against 128 spp.

    The reference's own noise is 1/16 of raw 8 spp's squared error, so no image can score more
    than about 12 dB over raw here; OIDN on pixel-independent noise reaches most of that. 6 dB
    (a quarter of the squared error) fails when the pixel filter correlates the noise between
    pixels, which OIDN keeps as detail (about +1 dB).
    """
    from pets_usd.render.denoise import denoise

    shot, _ = closed_room_cat_shot(tmp_path / "shot")
    stage = Usd.Stage.Open(str(shot))
    mi = activate_variant("auto")

    def layers(spp: int):
        scene = StageScene(stage, SceneConfig(96, 64, spp, auto_camera=True, aovs=True), [3.0], mi)
        scene.set_time(3.0)
        return scene.render_layers(seed=spp)

    reference = layers(128)["beauty"]
    exposure = key_exposure(reference)
    truth = to_display(reference, exposure=exposure)
    raw = layers(8)
    noisy = _psnr(to_display(raw["beauty"], exposure=exposure), truth)
    clean = _psnr(to_display(denoise(raw["beauty"], raw["albedo"], raw["normal"]), exposure=exposure), truth)
    assert clean > noisy + 6.0, (noisy, clean)


def test_exr_keeps_raw_beauty_and_aovs_and_no_denoise_flag(tmp_path, capsys):
    from pets_usd.cli.main import main

    path = stages.cube_on_plane_stage(tmp_path / "cube.usda")
    res = render_stage(path, tmp_path / "on", RenderSettings(width=32, height=24, spp=4, frames=(2, 2),
                                                              formats=("exr", "png")))
    assert res.denoised
    parts = dict(read_exr_layers(res.exr[0]))
    assert list(parts) == ["beauty", "albedo", "normal"]
    raw = parts["beauty"]
    shown = read_image(res.png[0])[..., :3]
    # The PNG shows the denoised frame, the EXR the raw one: the raw one, displayed, differs from the PNG.
    assert np.abs(to_display(raw[..., :3], exposure=res.exposure) - shown).mean() > 1.0 / 255
    assert main(["render", str(path), "-o", str(tmp_path / "off"), "--frames", "2:2", "--res", "32x24", "--spp", "4",
                 "--format", "exr", "--no-denoise", "--quiet"]) == 0
    exr = next((tmp_path / "off" / "exr").iterdir())
    assert len(read_exr_layers(exr)) == 1  # the beauty alone
