"""Materials, textures, GeomSubsets, lights and variant selections, checked on tiny renders."""

from __future__ import annotations

import numpy as np
import pytest

from pets_usd.core.errors import InputError
from pets_usd.render import render_stage
from pets_usd.render.outputs import read_image
from pets_usd.usd.validate import validate_layer
from tests.render import stages


def _quadrant_means(img):
    h, w = img.shape[:2]
    # Sample the centres of the card's quadrants (the card fills the middle of the frame).
    ys, xs = (int(h * 0.36), int(h * 0.64)), (int(w * 0.42), int(w * 0.58))
    return {(r, c): img[ys[r] - 1 : ys[r] + 2, xs[c] - 1 : xs[c] + 2, :3].mean(axis=(0, 1)) for r in (0, 1) for c in (0, 1)}


def test_uv_texture_orientation(tmp_path, tiny):
    """USD st (0,0) is the image's bottom-left: the quadrant texture appears upright, not mirrored."""
    path = stages.textured_card_stage(tmp_path / "card.usda")
    assert validate_layer(path) == []
    img = read_image(render_stage(path, tmp_path / "out", tiny(width=64, height=48, spp=8)).png[0])
    q = _quadrant_means(img)
    assert np.argmax(q[0, 0]) == 0 and q[0, 0][0] > 0.5  # top-left red
    assert np.argmax(q[0, 1]) == 1 and q[0, 1][1] > 0.5  # top-right green
    assert np.argmax(q[1, 0]) == 2 and q[1, 0][2] > 0.5  # bottom-left blue
    assert q[1, 1].min() > 0.5  # bottom-right white


def test_geom_subsets_get_their_own_materials(tmp_path, tiny):
    path = stages.subset_card_stage(tmp_path / "subsets.usda")
    assert validate_layer(path) == []
    img = read_image(render_stage(path, tmp_path / "out", tiny(width=64, height=48, spp=8)).png[0])
    h, w = img.shape[:2]
    left, right = img[h // 2, int(w * 0.35), :3], img[h // 2, int(w * 0.65), :3]
    assert left[0] > 2 * left[1] and right[1] > 2 * right[0]


@pytest.mark.parametrize("kind", ["rect", "disk", "sphere", "distant"])
def test_usdlux_lights_light_the_floor(tmp_path, tiny, kind):
    down = read_image(render_stage(stages.light_stage(tmp_path / "down.usda", kind), tmp_path / "a", tiny(spp=8)).png[0])
    assert np.median(down) > 0.1, kind
    if kind in ("rect", "disk", "distant"):  # one-sided emitters turned away light nothing below them
        up = read_image(render_stage(stages.light_stage(tmp_path / "up.usda", kind, facing_down=False), tmp_path / "b", tiny(spp=8)).png[0])
        assert np.median(up) < 0.25 * np.median(down), kind  # (the camera sees the emitting face itself)


def test_variant_set_selection_changes_the_render_not_the_file(tmp_path, tiny):
    path = stages.variant_stage(tmp_path / "v.usda")
    before = path.read_bytes()
    red = read_image(render_stage(path, tmp_path / "r", tiny(variant_selections={"look": "red"})).png[0])
    blue = read_image(render_stage(path, tmp_path / "b", tiny(variant_selections={"look": "blue"})).png[0])
    c = (12, 16)
    assert red[c][0] > 3 * red[c][2] and blue[c][2] > 3 * blue[c][0]
    assert path.read_bytes() == before
    with pytest.raises(InputError, match="no variant 'green'"):
        render_stage(path, tmp_path / "g", tiny(variant_selections={"look": "green"}))
    with pytest.raises(InputError, match="no prim has a variant set named 'nope'"):
        render_stage(path, tmp_path / "n", tiny(variant_selections={"nope": "x"}))


def _centre(img):
    h, w = img.shape[:2]
    return img[h // 2 - 2 : h // 2 + 2, w // 2 - 2 : w // 2 + 2, :3].mean(axis=(0, 1))


def test_opacity_zero_shows_what_is_behind(tmp_path, tiny):
    path = stages.surface_inputs_stage(tmp_path / "o.usda", "opacity")
    assert validate_layer(path) == []
    c = _centre(read_image(render_stage(path, tmp_path / "out", tiny(spp=8)).png[0]))
    assert c[0] > 0.5 and c[1] < 0.35  # the red card behind, not the white one in front


def test_emissive_color_becomes_an_area_emitter(tmp_path, tiny):
    path = stages.surface_inputs_stage(tmp_path / "e.usda", "emissive")
    img = read_image(render_stage(path, tmp_path / "out", tiny(spp=8)).png[0])
    c = _centre(img)
    assert c[0] > 0.95 and c[1] < 0.05
    assert img[0, 0, :3].max() < 0.05  # nothing else is lit


def test_normal_map_tilts_the_shading(tmp_path, tiny):
    flat = _centre(read_image(render_stage(stages.surface_inputs_stage(tmp_path / "f.usda", "flat"), tmp_path / "a", tiny(spp=8)).png[0]))
    path = stages.surface_inputs_stage(tmp_path / "n.usda", "normal")
    assert validate_layer(path) == []
    tilted = _centre(read_image(render_stage(path, tmp_path / "b", tiny(spp=8)).png[0]))
    assert flat.mean() > 0.3
    assert tilted.mean() < 0.85 * flat.mean()  # cos 60 = 0.5 in linear light


@pytest.mark.filterwarnings("ignore:.*no renderable geometry")
@pytest.mark.parametrize("look,colour", [((1, 0, 0), 0), ((-1, 0, 0), 1), ((0, 0, 1), 1), ((0, 1, 0), 2)])
def test_dome_texture_follows_the_openexr_latlong_convention(tmp_path, tiny, look, colour):
    path = stages.dome_texture_stage(tmp_path / "dome.usda", look)
    img = read_image(render_stage(path, tmp_path / "out", tiny(spp=4)).png[0])
    assert int(np.argmax(_centre(img))) == colour


@pytest.mark.filterwarnings("ignore:.*no renderable geometry")
def test_dome_light_1_pole_follows_a_z_up_stage(tmp_path, tiny):
    path = stages.dome_texture_stage(tmp_path / "dome.usda", (0, 0, 1), up_axis="Z", schema="DomeLight_1")
    img = read_image(render_stage(path, tmp_path / "out", tiny(spp=4)).png[0])
    assert int(np.argmax(_centre(img))) == 2  # looking up +Z sees the pole (blue)


def test_missing_texture_file_warns_and_renders_grey(tmp_path, tiny):
    path = stages.textured_card_stage(tmp_path / "card.usda")
    (tmp_path / "quadrants.png").unlink()
    with pytest.warns(UserWarning, match="texture not rendered"):
        img = read_image(render_stage(path, tmp_path / "out", tiny()).png[0])
    c = _centre(img)
    assert np.ptp(c) < 0.05 and 0.2 < c.mean() < 0.7


def test_animated_light_moves_and_brightens(tmp_path, tiny):
    path = stages.animated_light_stage(tmp_path / "anim.usda")
    a, b = (read_image(p)[..., :3] for p in render_stage(path, tmp_path / "out", tiny(spp=8)).png)
    w = a.shape[1]
    # Light over the left (-X) half at frame 0 and over the right half at frame 1 (camera: +X is image right).
    assert a[:, : w // 2].mean() > a[:, w // 2 :].mean() * 1.3
    assert b[:, w // 2 :].mean() > b[:, : w // 2].mean() * 1.3
    assert b.mean() > a.mean() * 1.1


def test_textures_packaged_in_usdz(tmp_path, tiny):
    from pxr import UsdUtils

    layer = stages.textured_card_stage(tmp_path / "card.usda")
    usdz = tmp_path / "card.usdz"
    assert UsdUtils.CreateNewUsdzPackage(str(layer), str(usdz))
    (tmp_path / "quadrants.png").unlink()  # only the packaged copy remains
    img = read_image(render_stage(usdz, tmp_path / "out", tiny(width=64, height=48, spp=8)).png[0])
    q = _quadrant_means(img)
    assert np.argmax(q[0, 0]) == 0 and np.argmax(q[0, 1]) == 1 and np.argmax(q[1, 0]) == 2
