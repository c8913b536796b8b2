"""A corpus of bad input files, written by the tests themselves (nothing binary is committed)."""

from __future__ import annotations

import zipfile
from pathlib import Path

GOOD_MESH = """#usda 1.0
(
    defaultPrim = "World"
    metersPerUnit = 1
    upAxis = "Y"
)
def Xform "World"
{
    def Mesh "Floor"
    {
        int[] faceVertexCounts = [3, 3]
        int[] faceVertexIndices = [0, 1, 2, 0, 2, 3]
        point3f[] points = [(-2, 0, -2), (2, 0, -2), (2, 0, 2), (-2, 0, 2)]
    }
}
"""


def write_bad_stages(folder: Path) -> dict[str, Path]:
    """Bad USD inputs by name: what each is stands in its name."""
    folder.mkdir(parents=True, exist_ok=True)
    out: dict[str, Path] = {}

    def put(name: str, data: str | bytes) -> None:
        p = folder / name
        p.write_bytes(data.encode() if isinstance(data, str) else data)
        out[p.stem] = p

    put("good.usda", GOOD_MESH)  # the valid scene every broken one below differs from in one thing
    put("truncated.usda", GOOD_MESH[: len(GOOD_MESH) // 2])
    put("garbage.usda", "#usda 1.0\n(((( this is not usd ]]]")
    put("garbage.usdc", b"PXR-USDC" + bytes(range(256)) * 4)
    put("garbage.usdz", b"PK\x03\x04" + b"\x00garbage" * 50)
    with zipfile.ZipFile(folder / "nonusd.usdz", "w") as z:
        z.writestr("readme.txt", "no layer in here")
    out["nonusd"] = folder / "nonusd.usdz"
    put("empty.usda", '#usda 1.0\n(\n    defaultPrim = "World"\n    metersPerUnit = 1\n)\ndef Xform "World"\n{\n}\n')
    put("cycle_a.usda", '#usda 1.0\n(\n    defaultPrim = "A"\n    metersPerUnit = 1\n)\ndef Xform "A" (\n    references = @./cycle_b.usda@\n)\n{\n}\n')
    (folder / "cycle_b.usda").write_text('#usda 1.0\n(\n    defaultPrim = "B"\n)\ndef Xform "B" (\n    references = @./cycle_a.usda@\n)\n{\n}\n')
    put("missing_ref.usda", '#usda 1.0\n(\n    defaultPrim = "A"\n    metersPerUnit = 1\n)\ndef Xform "A" (\n    references = @./does_not_exist.usda@\n)\n{\n}\n')
    put("nan_points.usda", GOOD_MESH.replace("(-2, 0, -2)", "(nan, 0, -2)"))
    put("bad_indices.usda", GOOD_MESH.replace("[0, 1, 2, 0, 2, 3]", "[0, 1, 2, 0, 2, 99]"))
    put("bad_counts.usda", GOOD_MESH.replace("[3, 3]", "[3, 4]"))
    put("zero_area.usda", GOOD_MESH.replace("(2, 0, -2), (2, 0, 2), (-2, 0, 2)", "(-2, 0, -2), (-2, 0, -2), (-2, 0, -2)"))
    return out


def write_bad_pets(folder: Path, cat: Path) -> dict[str, Path]:
    """Broken pet assets, each the valid ``cat`` asset with one thing wrong (what stands in its name)."""
    import numpy as np
    from pxr import Gf, Usd, UsdGeom, UsdSkel, Vt

    folder.mkdir(parents=True, exist_ok=True)
    out: dict[str, Path] = {}
    text = Path(cat).read_text()

    def edited(name: str, edit) -> None:
        path = folder / f"{name}.usda"
        path.write_text(text)
        stage = Usd.Stage.Open(str(path))
        edit(stage)
        stage.GetRootLayer().Save()
        out[name] = path

    def body(stage) -> UsdGeom.Mesh:
        return UsdGeom.Mesh(stage.GetPrimAtPath("/Cat/Geom/Body"))

    def nan_point(stage) -> None:
        pts = np.array(body(stage).GetPointsAttr().Get(), dtype=np.float32)
        pts[7, 1] = np.nan
        body(stage).GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(pts))

    def index_out_of_range(stage) -> None:
        idx = np.array(body(stage).GetFaceVertexIndicesAttr().Get())
        idx[-1] = len(body(stage).GetPointsAttr().Get()) + 5
        body(stage).GetFaceVertexIndicesAttr().Set(idx.tolist())

    def no_weights(stage) -> None:
        for name in ("primvars:skel:jointIndices", "primvars:skel:jointWeights"):
            body(stage).GetPrim().RemoveProperty(name)

    def rotated_bind(stage) -> None:
        skel = UsdSkel.Skeleton(stage.GetPrimAtPath("/Cat/Skel"))
        binds = list(skel.GetBindTransformsAttr().Get())
        binds[3] = Gf.Matrix4d().SetRotate(Gf.Rotation(Gf.Vec3d(0, 1, 0), 30)) * binds[3]
        skel.GetBindTransformsAttr().Set(binds)

    edited("nan_points", nan_point)
    edited("bad_indices", index_out_of_range)
    edited("no_weights", no_weights)
    edited("rotated_bind", rotated_bind)
    (folder / "truncated.usda").write_text(text[: len(text) // 2])
    out["truncated"] = folder / "truncated.usda"
    return out


def write_bad_checkpoints(folder: Path) -> dict[str, Path]:
    """Corrupted checkpoints (folder-less stems: <name>.safetensors + <name>.json)."""
    import pickle

    folder.mkdir(parents=True, exist_ok=True)
    out = {}
    (folder / "pickled.safetensors").write_bytes(pickle.dumps({"weights": [1, 2, 3]}))
    (folder / "pickled.json").write_text("{}")
    out["pickled"] = folder / "pickled"
    (folder / "truncated.safetensors").write_bytes(b"\x10\x00\x00\x00\x00\x00\x00\x00{\"a\":")
    (folder / "truncated.json").write_text("{}")
    out["truncated"] = folder / "truncated"
    return out
