"""Skinned meshes: posed through UsdSkel, the real cat asset, and the real USD-WG assets."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from pxr import Usd, UsdGeom, UsdSkel

from pets_usd.render import render_stage
from pets_usd.render.meshes import collect_meshes
from pets_usd.render.outputs import read_exr_metadata, read_image
from pets_usd.usd.validate import validate_layer
from tests.render import stages


def _posed(path, time):
    stage = Usd.Stage.Open(str(path))
    (mesh,) = [m for m in collect_meshes(stage, 0.0) if m.path.endswith("/Strip/Geom")]
    return mesh.poser.points(time)


def test_skinned_points_match_usdskel_bake_in_world_space(tmp_path):
    """The renderer's posed points equal UsdSkel.BakeSkinning's (then the mesh's world transform),
    with an animated SkelRoot transform on top."""
    path = stages.skinned_strip_stage(tmp_path / "strip.usda", offset=(0.5, 0.0, 0.25))
    baked_path = tmp_path / "baked.usda"
    shutil.copy(path, baked_path)
    baked = Usd.Stage.Open(str(baked_path))
    assert UsdSkel.BakeSkinning(baked.Traverse())
    mesh = UsdGeom.Mesh(baked.GetPrimAtPath("/World/Strip/Geom"))
    for t in (0.0, 1.0, 2.0):
        local = np.asarray(mesh.GetPointsAttr().Get(t), dtype=np.float64)
        m = np.array(mesh.ComputeLocalToWorldTransform(t))
        expected = local @ m[:3, :3] + m[3, :3]
        np.testing.assert_allclose(_posed(path, t), expected, atol=1e-5)


def test_skinning_method_is_honoured(tmp_path):
    lbs = stages.skinned_strip_stage(tmp_path / "lbs.usda", method="classicLinear")
    dqs = stages.skinned_strip_stage(tmp_path / "dqs.usda", method="dualQuaternion")
    np.testing.assert_allclose(_posed(lbs, 0.0), _posed(dqs, 0.0), atol=1e-6)
    assert np.abs(_posed(lbs, 2.0) - _posed(dqs, 2.0)).max() > 0.01


@pytest.fixture(scope="module")
def cat_shot(tmp_path_factory):
    from tests.render.cat_shot import write_cat_shot

    return write_cat_shot(tmp_path_factory.mktemp("cat"), num_frames=6)


def test_cat_lands_where_usdskel_puts_it_at_each_frame(cat_shot, tmp_path, tiny):
    """The cat walks 0.4 m along +Z over frames 0..5 (about 3.6 px a frame in this view): at frames 0
    and 5 its silhouette covers UsdSkel's skinned points of that frame, projected through the camera
    the EXR records, so an off-by-one time code or a mirrored walk fails."""
    from tests.foundation_helpers import usd_skinned_world_points
    from tests.render.test_pixels import EDGE_PX, mask_bbox, points_bbox, project_exr_camera

    w, h = 96, 72
    res = render_stage(cat_shot, tmp_path / "out", tiny(width=w, height=h, spp=8, frames=(0, 5), step=5, auto_camera=True,
                                                        formats=("png", "exr")))
    assert res.times == [0.0, 5.0] and res.camera == "auto"
    stage = Usd.Stage.Open(str(cat_shot))
    boxes = []
    for t, png, exr in zip(res.times, res.png, res.exr):
        img = read_image(png)[..., :3]
        background = np.median(img.reshape(-1, 3), axis=0)
        cat = np.abs(img - background).max(axis=2) > 0.1
        u, v = project_exr_camera(read_exr_metadata(exr), usd_skinned_world_points(stage, "/Shot/Cat", t), w, h)
        seen, expected = mask_bbox(cat), points_bbox(u, v)
        assert np.abs(seen - expected).max() < EDGE_PX, (t, seen, expected)
        boxes.append(seen)
    assert np.abs(boxes[1] - boxes[0]).max() > 3 * EDGE_PX  # it really moved in the image


def test_cat_texture_preset_binds_and_renders(cat_shot, tmp_path, tiny):
    from pets_usd.render import apply_texture_preset

    folder = tmp_path / "asset"
    shutil.copytree(cat_shot.parent, folder)
    asset = folder / "cat.usda"
    stage = Usd.Stage.Open(str(asset))
    mat = apply_texture_preset(stage, "/Cat/Looks/Coat", "orange_tabby", folder / "textures", resolution=64)
    stage.GetRootLayer().Save()
    assert validate_layer(asset) == []
    text = asset.read_text()
    assert "@./textures/orange_tabby.png@" in text
    assert (folder / "textures" / "orange_tabby.png").is_file()
    plain = read_image(render_stage(cat_shot, tmp_path / "plain", tiny(width=48, height=36, frames=(0, 0))).png[0])
    textured = read_image(render_stage(folder / "shot.usda", tmp_path / "tex", tiny(width=48, height=36, frames=(0, 0))).png[0])
    assert np.abs(plain - textured).mean() > 0.002
    assert str(mat) == "/Cat/Looks/Coat"


@pytest.mark.parametrize("name", ["RiggedSimple.usdz", "RiggedFigure.usdz"])
def test_real_usd_wg_assets_render_where_usdskel_puts_them(shared_data, tmp_path, tiny, name):
    from tests.foundation_helpers import usd_skinned_world_points
    from tests.render.test_pixels import EDGE_PX, mask_bbox, points_bbox, project_exr_camera

    from tests.conftest import need_shared

    path = shared_data / "usd-wg" / name
    need_shared(path, name)
    stage = Usd.Stage.Open(str(path))
    (root,) = [p.GetPath().pathString for p in stage.Traverse() if p.IsA(UsdSkel.Root)][:1]
    first = stage.GetStartTimeCode()
    mid = float(round((first + stage.GetEndTimeCode()) / 2))  # RiggedSimple bends out and back: its last frame is its first
    w, h = 96, 72
    res = render_stage(path, tmp_path / "out", tiny(width=w, height=h, frames=(first, mid), step=mid - first, auto_camera=True,
                                                    formats=("png", "exr")))
    boxes = []
    for t, png, exr in zip(res.times, res.png, res.exr):
        img = read_image(png)[..., :3]
        background = np.median(img.reshape(-1, 3), axis=0)
        seen = mask_bbox(np.abs(img - background).max(axis=2) > 0.05)
        expected = points_bbox(*project_exr_camera(read_exr_metadata(exr), usd_skinned_world_points(stage, root, t), w, h))
        assert np.abs(seen - expected).max() < EDGE_PX, (t, seen, expected)
        boxes.append(seen)
    assert np.abs(boxes[1] - boxes[0]).max() > 3 * EDGE_PX  # the animation moves the mesh in the image


def test_shot_motion_variant_selection(cat_shot, tmp_path, tiny):
    from pets_usd.core.errors import InputError

    res = render_stage(cat_shot, tmp_path / "walk", tiny(frames=(0, 0), variant_selections={"motion": "walk"}))
    assert len(res.png) == 1
    with pytest.raises(InputError, match="no variant 'run'"):
        render_stage(cat_shot, tmp_path / "run", tiny(frames=(0, 0), variant_selections={"motion": "run"}))


def test_coat_presets_colour_the_cat(cat_shot, tmp_path, tiny):
    """Session-layer textures through RenderSettings.textures: an orange tabby is redder than a black cat."""
    means = {}
    for preset in ("orange_tabby", "black"):
        res = render_stage(cat_shot, tmp_path / preset, tiny(width=64, height=48, spp=4, frames=(0, 0),
                                                           auto_camera=True, textures={"/Shot/Cat/Looks/Coat": preset}))
        img = read_image(res.png[0])[..., :3]
        background = np.median(img.reshape(-1, 3), axis=0)
        cat = np.abs(img - background).max(axis=2) > 0.15
        assert cat.sum() > 20, preset
        means[preset] = np.median(img[cat], axis=0)  # the median ignores edge pixels mixed with the background
        assert (tmp_path / preset / "textures" / f"{preset}.png").is_file()
    assert means["orange_tabby"][0] - means["orange_tabby"][2] > 0.15
    assert means["black"].mean() < 0.6 * means["orange_tabby"].mean()


def test_scene_is_built_once_and_updated_in_place(tmp_path):
    from pets_usd.render.scene import SceneConfig, StageScene
    from pets_usd.render.variant import activate_variant

    path = stages.skinned_strip_stage(tmp_path / "strip.usda")
    mi = activate_variant("auto")
    scene = StageScene(Usd.Stage.Open(str(path)), SceneConfig(16, 12, 1), [0.0, 1.0, 2.0], mi)
    assert [m.path for m in scene.dynamic] == ["/World/Strip/Geom"]  # the static floor is not touched per frame
    key = f"{scene.param_prefix[scene.dynamic[0].name]}.vertex_positions"
    built = scene.scene
    before = np.array(scene.params[key])
    scene.set_time(2.0)
    assert scene.scene is built
    after = np.array(scene.params[key])
    assert np.abs(after - before).max() > 0.5
    np.testing.assert_allclose(after.reshape(-1, 3), scene.dynamic[0].world_positions(2.0), atol=1e-5)


def test_moving_meshes_in_their_own_shape_group_render_the_same(tmp_path, monkeypatch):
    """The moving meshes sit in a shape group of their own (Embree rebuilds every BVH on each update,
    a group's at medium quality, cheaper than the top level's): the frames are those of the flat scene."""
    import pets_usd.render.scene as scene_module
    from pets_usd.render.scene import DYNAMIC_GROUP, STATIC_GROUP, SceneConfig, StageScene
    from pets_usd.render.variant import activate_variant

    path = stages.skinned_strip_stage(tmp_path / "strip.usda")
    mi = activate_variant("auto")
    stage = Usd.Stage.Open(str(path))
    images = {}
    for grouped in (True, False):
        monkeypatch.setattr(scene_module, "_GROUP_DYNAMIC", grouped)
        scene = StageScene(stage, SceneConfig(24, 16, 4), [0.0, 1.0, 2.0], mi)
        name = scene.dynamic[0].name
        assert scene.param_prefix[name] == (f"{DYNAMIC_GROUP}.{name}" if grouped else name)
        assert all(scene.param_prefix[m.name].startswith(STATIC_GROUP + ".") for m in scene.meshes if m not in scene.dynamic)
        scene.set_time(2.0)
        images[grouped] = scene.render(seed=3)
    np.testing.assert_allclose(images[True], images[False], atol=1e-4)
