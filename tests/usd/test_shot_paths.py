"""Shot asset paths and packaging: a shot folder whose scene lies elsewhere moves; a .usdz bundles it all."""

from __future__ import annotations

import shutil
import zipfile

import pytest
from pxr import Sdf, Usd, UsdGeom

from pets_usd.cli.main import EXIT_INPUT, main
from pets_usd.core.errors import InputError
from pets_usd.core.species.quad import quad_skeleton
from pets_usd.core.species.template import template_from_mesh
from pets_usd.core.species.template_mesh import CatShapeConfig, build_cat_mesh
from pets_usd.usd.animation import read_animation, write_animation
from pets_usd.usd.asset import write_cat_asset
from pets_usd.usd.shot import package_shot, write_shot
from pets_usd.usd.stage import StageFrame, open_stage
from tests.foundation_helpers import random_motion

FRAME = StageFrame("Y", 1.0)


def _scene(path):
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.Cube.Define(stage, "/Room/Floor").AddScaleOp().Set((3.0, 0.01, 3.0))
    stage.SetDefaultPrim(stage.GetPrimAtPath("/Room"))
    UsdGeom.SetStageUpAxis(stage, "Y")
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.Save()
    return path


@pytest.fixture(scope="module")
def cat_template():
    skeleton = quad_skeleton()
    return template_from_mesh(skeleton, build_cat_mesh(skeleton, CatShapeConfig(voxel=0.025)))


def _shot_folder(root, template, mode="auto"):
    """A shot folder (cat, two motions, shot) whose scene lies in a library folder beside it."""
    scene = _scene((root / "library").mkdir(parents=True) or root / "library" / "room.usda")
    folder = root / "shots" / "sh010"
    folder.mkdir(parents=True)
    cat = write_cat_asset(template, folder / "cat.usda")
    anims = {f"sample_{i}": write_animation(random_motion(10, seed=i), folder / f"anim_shot_sample_{i}.usda",
                                            template.skeleton) for i in range(2)}
    shot = write_shot(folder / "shot.usda", scene, cat, anims, FRAME, 30.0, 0, 9, asset_paths=mode)
    return folder, shot


def test_moved_shot_folder_with_its_scene_elsewhere_validates(tmp_path, cat_template, usd_assert_valid):
    folder, shot = _shot_folder(tmp_path, cat_template)
    text = Sdf.Layer.FindOrOpen(str(shot)).ExportToString()
    assert "@./cat.usda@" in text and "@./anim_shot_sample_1.usda@" in text  # inside the folder: relative
    assert f"@{(tmp_path / 'library' / 'room.usda').resolve().as_posix()}@" in text  # elsewhere: absolute
    moved = tmp_path / "elsewhere" / "sh010"
    shutil.move(str(folder), str(moved))
    usd_assert_valid(moved / "shot.usda")
    stage = open_stage(moved / "shot.usda")  # composition errors (a missing layer) would raise
    assert stage.GetPrimAtPath("/Shot/Scene/Floor")
    vset = stage.GetPrimAtPath("/Shot/Cat").GetVariantSets().GetVariantSet("motion")
    for name in vset.GetVariantNames():
        vset.SetVariantSelection(name)
        assert read_animation(stage).num_frames == 10


def test_relative_paths_to_a_scene_elsewhere_break_when_the_folder_moves(tmp_path, cat_template):
    """Why ``auto`` writes the outside scene absolute: forced relative, the moved shot loses its scene."""
    folder, _ = _shot_folder(tmp_path, cat_template, mode="relative")
    moved = tmp_path / "elsewhere" / "deeper" / "sh010"
    shutil.move(str(folder), str(moved))
    with pytest.raises(InputError, match="composition error"):
        open_stage(moved / "shot.usda")


def test_package_bundles_every_variant_and_validates(tmp_path, cat_template, usd_assert_valid):
    _, shot = _shot_folder(tmp_path, cat_template)
    usdz = package_shot(shot, tmp_path / "sh010.usdz")
    names = zipfile.ZipFile(usdz).namelist()
    assert names[0] == "shot.usda"
    assert {"cat.usda", "anim_shot_sample_0.usda", "anim_shot_sample_1.usda"} <= set(names)
    assert any(n.endswith("room.usda") for n in names)
    usd_assert_valid(usdz)  # every UsdValidation validator, the usdUtils package validators included
    (tmp_path / "library" / "room.usda").unlink()  # the package no longer needs the files it bundled
    shutil.rmtree(tmp_path / "shots")
    stage = Usd.Stage.Open(str(usdz))
    assert not stage.GetCompositionErrors() and stage.GetPrimAtPath("/Shot/Scene/Floor")


def test_package_command_refuses_to_overwrite_and_names_bad_input(tmp_path, cat_template, capsys):
    _, shot = _shot_folder(tmp_path, cat_template)
    assert main(["package", str(shot), "-o", str(tmp_path / "a.usdz")]) == 0
    assert main(["package", str(shot), "-o", str(tmp_path / "a.usdz")]) == EXIT_INPUT
    assert main(["package", str(tmp_path / "none.usda"), "-o", str(tmp_path / "b.usdz")]) == EXIT_INPUT
    assert main(["package", str(shot), "-o", str(tmp_path / "c.zip")]) == EXIT_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and "already exists" in err[0] and "file not found" in err[1] and ".usdz" in err[2]
    assert not (tmp_path / "b.usdz").exists() and not (tmp_path / "c.zip").exists()
