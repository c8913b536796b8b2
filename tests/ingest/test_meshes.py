"""Mesh files -> static scene layers, on the project's real data and on written files."""

from __future__ import annotations

import numpy as np
import pytest

from pets_usd.cli.main import EXIT_INPUT  # bad input file or an existing output: exit 3
from pets_usd.core.errors import InputError
from pets_usd.ingest.meshes import import_mesh, load_mesh_file


def _errors(path):
    from pxr import Usd, UsdValidation

    stage = Usd.Stage.Open(str(path))
    ctx = UsdValidation.ValidationContext(UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    return [e.GetMessage() for e in ctx.Validate(stage) if e.GetType() == UsdValidation.ValidationErrorType.Error]


def _meshes(path):
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(path))
    return stage, [UsdGeom.Mesh(p) for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)]


def test_glb_materials_and_textures(shared_data, tmp_path):
    from pxr import UsdShade

    out = import_mesh(shared_data / "rooms" / "SheenChair.glb", tmp_path / "chair.usda")
    stage, meshes = _meshes(out)
    assert len(meshes) >= 3
    bound = [UsdShade.MaterialBindingAPI(m.GetPrim()).ComputeBoundMaterial()[0] for m in meshes]
    assert all(b.GetPrim().IsValid() for b in bound)
    textures = sorted((tmp_path / "chair_textures").glob("*.png"))
    assert textures, "the glTF's base colour textures are written beside the layer"
    assert _errors(out) == []


def test_ply_vertex_positions_kept_and_units(shared_data, tmp_path):
    import trimesh
    from pxr import UsdGeom

    src = shared_data / "rooms" / "van-gogh-room.mesh.ply"
    out = import_mesh(src, tmp_path / "room.usda", up="z", units="cm")
    stage, meshes = _meshes(out)
    assert UsdGeom.GetStageUpAxis(stage) == "Z" and UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(0.01)
    ref = trimesh.load(str(src), process=False)
    pts = np.array(meshes[0].GetPointsAttr().Get())
    assert pts.shape == ref.vertices.shape and np.allclose(pts, ref.vertices, atol=1e-5)
    assert _errors(out) == []


def test_vertex_colours_become_display_color(tmp_path):
    import trimesh
    from pxr import UsdGeom

    box = trimesh.creation.box()
    box.visual.vertex_colors = np.tile([255, 0, 0, 255], (len(box.vertices), 1))
    src = tmp_path / "red.ply"
    box.export(src)
    out = import_mesh(src, tmp_path / "red.usda")
    _, meshes = _meshes(out)
    colours = np.array(UsdGeom.PrimvarsAPI(meshes[0]).GetPrimvar("displayColor").Get())
    assert colours.shape == (len(box.vertices), 3) and np.allclose(colours, [1, 0, 0])
    assert _errors(out) == []


@pytest.mark.parametrize("suffix", [".obj", ".stl"])
def test_obj_and_stl(tmp_path, suffix):
    import trimesh

    mesh = trimesh.creation.icosphere(subdivisions=1)
    src = tmp_path / f"ball{suffix}"
    mesh.export(src)
    out = import_mesh(src, tmp_path / "ball.usda")
    _, meshes = _meshes(out)
    pts = np.array(meshes[0].GetPointsAttr().Get())
    assert np.allclose(np.linalg.norm(pts, axis=1), 1.0, atol=1e-5)
    assert _errors(out) == []


def test_refuses_overwrite_and_bad_files(tmp_path):
    from pets_usd.core.errors import OutputExistsError

    with pytest.raises(InputError, match="no such file"):
        load_mesh_file(tmp_path / "missing.obj")
    (tmp_path / "junk.glb").write_bytes(b"not a gltf")
    with pytest.raises(InputError) as info:
        import_mesh(tmp_path / "junk.glb", tmp_path / "junk.usda")
    assert str(info.value).startswith(str(tmp_path / "junk.glb"))
    assert not (tmp_path / "junk.usda").exists()
    (tmp_path / "x.fbx").write_text("x")
    with pytest.raises(InputError, match="unsupported"):
        load_mesh_file(tmp_path / "x.fbx")
    import trimesh

    trimesh.creation.box().export(tmp_path / "b.obj")
    (tmp_path / "b.usda").write_text("#usda 1.0\n")
    with pytest.raises(OutputExistsError):
        import_mesh(tmp_path / "b.obj", tmp_path / "b.usda")
    assert (tmp_path / "b.usda").read_text() == "#usda 1.0\n"


def test_cli_import_mesh(tmp_path, capsys):
    import trimesh

    from pets_usd.cli.main import main

    src = tmp_path / "box.stl"
    trimesh.creation.box().export(src)
    out = tmp_path / "box.usda"
    assert main(["import", "mesh", str(src), "-o", str(out), "--up", "z", "--units", "mm"]) == 0
    assert _errors(out) == []
    from pxr import UsdGeom

    from pets_usd.usd.scene import read_scene_geometry

    # the file's own numbers kept, the stated units and axis authored: a 1 x 1 x 1 box in mm, Z up
    stage, meshes = _meshes(out)
    assert UsdGeom.GetStageMetersPerUnit(stage) == pytest.approx(0.001, rel=1e-12)
    assert UsdGeom.GetStageUpAxis(stage) == "Z"
    points = np.concatenate([np.array(m.GetPointsAttr().Get()) for m in meshes])
    corners = np.unique(points.round(7), axis=0)  # STL repeats each corner per triangle
    np.testing.assert_allclose(corners, np.unique(trimesh.creation.box().vertices, axis=0), atol=1e-7)
    # read back in metres, Y up: a 1 mm cube whose Z-up top (+z) is canonical +y
    lo, hi = read_scene_geometry(out).bounds()
    np.testing.assert_allclose(hi - lo, [0.001] * 3, rtol=1e-6)
    np.testing.assert_allclose(hi, [0.0005] * 3, rtol=1e-6)
    assert main(["import", "mesh", str(tmp_path / "none.obj"), "-o", str(tmp_path / "n.usda")]) == EXIT_INPUT
    err = capsys.readouterr().err
    assert "none.obj: no such file" in err and "Traceback" not in err


def test_obj_with_mtl_texture(tmp_path):
    import trimesh
    from PIL import Image
    from pxr import Usd, UsdShade

    box = trimesh.creation.box()
    uv = np.random.default_rng(0).random((len(box.vertices), 2))
    image = Image.fromarray(np.tile(np.array([[[200, 30, 30]]], dtype=np.uint8), (8, 8, 1)))
    box.visual = trimesh.visual.TextureVisuals(uv=uv, image=image)
    src = tmp_path / "tex" / "box.obj"
    src.parent.mkdir()
    box.export(src)
    out = import_mesh(src, tmp_path / "box.usda")
    stage = Usd.Stage.Open(str(out))
    shaders = [UsdShade.Shader(p) for p in stage.Traverse() if p.IsA(UsdShade.Shader)]
    files = [s.GetInput("file").Get() for s in shaders if s.GetIdAttr().Get() == "UsdUVTexture"]
    assert files and (tmp_path / files[0].path).is_file()
    assert _errors(out) == []


def test_uv_mesh_without_a_material_gets_no_made_up_material(tmp_path):
    """A PLY with UVs and no texture (the Van Gogh room is one) must not bind trimesh's placeholder
    (a 2x2 sRGB 100 image x 0.4: albedo 0.05 everywhere)."""
    import trimesh

    from pets_usd.ingest.meshes import load_mesh_file

    box = trimesh.creation.box()
    uv = np.random.default_rng(0).random((len(box.vertices), 2))
    box.visual = trimesh.visual.TextureVisuals(uv=uv)
    path = tmp_path / "uv_only.ply"
    box.export(path)
    (mesh,) = load_mesh_file(path)
    assert mesh.uvs is not None and mesh.material is None
