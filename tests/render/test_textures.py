"""Procedural texture presets and their UsdPreviewSurface binding."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Sdf, Usd, UsdShade

from pets_usd.core.errors import OutputExistsError, PetsError
from pets_usd.render import PRESETS, ProceduralTexturer, Texturer, TextureMaps, TextureRequest, apply_texture_preset
from pets_usd.render.outputs import read_image
from pets_usd.usd.validate import validate_layer
from tests.render import stages


@pytest.mark.parametrize("preset", PRESETS)
def test_presets_are_deterministic_images(preset):
    tex = ProceduralTexturer()
    a = tex.texture(TextureRequest(preset, resolution=64))
    b = tex.texture(TextureRequest(preset, resolution=64))
    c = tex.texture(TextureRequest(preset, resolution=64, seed=3))
    assert a.diffuse.shape == (64, 64, 3) and a.diffuse.dtype == np.float32
    assert 0.0 <= a.diffuse.min() and a.diffuse.max() <= 1.0
    assert np.array_equal(a.diffuse, b.diffuse)
    assert preset in ("black", "white") or a.diffuse.std() > 0.02  # a pattern, not a flat colour
    assert not np.array_equal(a.diffuse, c.diffuse)


def test_presets_look_like_their_names():
    t = ProceduralTexturer()
    mean = {p: t.texture(TextureRequest(p, resolution=64)).diffuse.mean(axis=(0, 1)) for p in PRESETS}
    assert mean["black"].max() < 0.15 and mean["white"].min() > 0.8
    assert mean["orange_tabby"][0] > mean["orange_tabby"][2] + 0.2  # orange: red >> blue
    assert abs(mean["grey_tabby"][0] - mean["grey_tabby"][2]) < 0.05  # grey: neutral
    # Tabby stripes are bands across v (they wrap around the body): on the flank (u ~ 0.35) the
    # brightness swings along v; a white coat's does not.
    for preset, lo, hi in (("orange_tabby", 0.05, 1.0), ("grey_tabby", 0.05, 1.0), ("white", 0.0, 0.02)):
        d = t.texture(TextureRequest(preset, resolution=128)).diffuse.mean(axis=2)
        assert lo < d[:, 42:48].mean(axis=1).std() < hi, preset


def test_apply_to_mesh_creates_bound_material_with_relative_path(tmp_path, tiny):
    from pets_usd.render import render_stage

    path = stages.flat_plane_stage(tmp_path / "plane.usda")
    stage = Usd.Stage.Open(str(path))
    mat_path = apply_texture_preset(stage, "/World/Plane", "tile", tmp_path / "tex", resolution=32)
    stage.GetRootLayer().Save()
    assert mat_path == Sdf.Path("/World/Looks/tile")
    bound = UsdShade.MaterialBindingAPI(stage.GetPrimAtPath("/World/Plane")).ComputeBoundMaterial()[0]
    assert bound.GetPath() == mat_path
    tex = UsdShade.Shader(stage.GetPrimAtPath("/World/Looks/tile/DiffuseTexture"))
    assert tex.GetInput("file").Get().path == "./tex/tile.png"
    assert validate_layer(path) == []
    img = read_image(render_stage(path, tmp_path / "out", tiny(width=64, height=48, spp=8)).png[0])
    # Grout lines make the tiled floor non-uniform, unlike the flat grey plane.
    assert img.std() > 0.03
    # Applying the same preset again keeps the identical file; a different image needs force.
    apply_texture_preset(stage, "/World/Plane", "tile", tmp_path / "tex", resolution=32)
    with pytest.raises(OutputExistsError):
        apply_texture_preset(stage, "/World/Plane", "tile", tmp_path / "tex", resolution=32, seed=0, texturer=_Flat())
    apply_texture_preset(stage, "/World/Plane", "tile", tmp_path / "tex", resolution=32, texturer=_Flat(), force=True)


class _Flat:
    """A custom texturer: the interface a diffusion texturer implements."""

    def texture(self, request: TextureRequest) -> TextureMaps:
        assert request.uvs is not None and request.points is not None  # geometry reaches the texturer
        return TextureMaps(np.full((request.resolution, request.resolution, 3), 0.25, np.float32), roughness=np.full((request.resolution,) * 2, 0.5, np.float32))


def test_custom_texturer_plugs_in(tmp_path):
    assert isinstance(ProceduralTexturer(), Texturer) and isinstance(_Flat(), Texturer)
    path = stages.flat_plane_stage(tmp_path / "plane.usda")
    stage = Usd.Stage.Open(str(path))
    apply_texture_preset(stage, "/World/Plane", "a sunlit oak floor", tmp_path / "tex", resolution=8, texturer=_Flat())
    stage.GetRootLayer().Save()
    assert validate_layer(path) == []
    assert (tmp_path / "tex" / "a_sunlit_oak_floor_roughness.png").is_file()


def test_unknown_preset_and_bad_target(tmp_path):
    path = stages.flat_plane_stage(tmp_path / "plane.usda")
    stage = Usd.Stage.Open(str(path))
    with pytest.raises(PetsError, match="unknown texture preset"):
        apply_texture_preset(stage, "/World/Plane", "zebra", tmp_path / "tex")
    with pytest.raises(PetsError, match="no prim at /World/Nope"):
        apply_texture_preset(stage, "/World/Nope", "tile", tmp_path / "tex")
    with pytest.raises(PetsError, match="neither a Material nor a Mesh"):
        apply_texture_preset(stage, "/World/Dome", "tile", tmp_path / "tex")


def test_coat_back_and_belly_follow_the_template_uvs():
    """Sample the coat at the real template's UVs: the spine is the dark, striped part, the belly pale."""
    from pets_usd.core.species.template import default_cat

    cat = default_cat()
    p, uv = cat.points, cat.uvs
    body = np.abs(p[:, 2] - np.median(p[:, 2])) < 0.06
    spine = body & (p[:, 1] > np.percentile(p[body, 1], 95))
    belly = body & (p[:, 1] < np.percentile(p[body, 1], 25)) & (np.abs(p[:, 0]) < 0.02)
    res = 256
    img = ProceduralTexturer().texture(TextureRequest("orange_tabby", resolution=res)).diffuse
    col = np.clip((uv[:, 0] * res).astype(int), 0, res - 1)
    row = np.clip(((1 - uv[:, 1]) * res).astype(int), 0, res - 1)  # row 0 is t = 1
    lum = img[row, col].mean(axis=1)
    assert lum[spine].mean() < lum[belly].mean() - 0.15
