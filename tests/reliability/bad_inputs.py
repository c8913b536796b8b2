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
