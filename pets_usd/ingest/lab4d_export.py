"""Reading a Lab4D export folder: its layout, its JSON and mesh files, every check on them.

Two layouts are read (see ../shared/REFERENCE.md):

``main`` (``export_%04d/``)
    ``{cate}.obj`` rest mesh, ``{cate}-%05d.obj`` per-frame meshes (camera space),
    ``{cate}-%05d-bone.obj`` bone drawings (camera space), ``{cate}-motion.json`` with lists
    ``field2cam`` [T][4][4], ``t_articulation`` [T][K][4][4], ``joint_so3`` [T][K][3];
    optional ``camera.json``.
``ppr`` / ``lab4dgs``
    ``fg-mesh.obj``, ``bg-mesh.obj``, ``fg/mesh/%05d.obj`` (object space), ``fg/bone/%05d.obj``
    (object space), ``fg/motion.json`` and ``bg/motion.json`` (lists in ppr, dicts keyed by
    frame id in lab4dgs), ``bg/field2world.json``, ``camera.json`` (``raw_size``,
    ``intrinsics`` N x 4 as fx fy cx cy, ``bg_scale``).

Every problem is one :class:`~pets_usd.core.errors.InputError` naming the file at fault,
raised before anything is converted or written. The conversion is :mod:`pets_usd.ingest.lab4d`.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pets_usd.core.axes import is_rigid
from pets_usd.core.errors import InputError

LAYOUT_MAIN = "main"
LAYOUT_PPR = "ppr"


@dataclass
class Lab4DExport:
    """What a Lab4D export folder holds, numbers as in the files (export units, their axes).

    Attributes:
        root: the export folder.
        layout: ``"main"`` or ``"ppr"``.
        frame_ids: Lab4D's frame ids [T].
        field2cam_fg: [T, 4, 4] object -> camera.
        t_articulation: [T, K, 4, 4] bone -> object.
        joint_so3: [T, K, 3] local axis-angle per joint.
        field2cam_bg: [T, 4, 4] scene -> camera, or None.
        field2world: [4, 4] scene -> world, or None.
        intrinsics: [T, 4] fx fy cx cy, or None.
        raw_size: (width, height) in pixels, or None.
        bg_scale: the world scale camera.json gives, or None.
        rest_mesh: path of the rest (canonical) mesh.
        bg_mesh: path of the background mesh, or None.
        frame_meshes: per-frame mesh paths (possibly empty).
        frame_meshes_space: ``"camera"`` (main) or ``"object"`` (ppr).
        bone_meshes: per-frame bone drawings (possibly empty), same space as frame meshes.
    """

    root: Path
    layout: str
    frame_ids: list[int]
    field2cam_fg: np.ndarray
    t_articulation: np.ndarray
    joint_so3: np.ndarray
    field2cam_bg: np.ndarray | None = None
    field2world: np.ndarray | None = None
    intrinsics: np.ndarray | None = None
    raw_size: tuple[int, int] | None = None
    bg_scale: float | None = None
    rest_mesh: Path | None = None
    bg_mesh: Path | None = None
    frame_meshes: list[Path] = field(default_factory=list)
    frame_meshes_space: str = "camera"
    bone_meshes: list[Path] = field(default_factory=list)

    @property
    def num_frames(self) -> int:
        return len(self.frame_ids)

    @property
    def num_joints(self) -> int:
        return int(self.joint_so3.shape[1])


def _load_json(path: Path):
    if not path.is_file():
        raise InputError(path, "no such file")
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(path, f"not valid JSON ({exc.__class__.__name__}: {str(exc).splitlines()[0]})") from None


def _per_frame(data: dict, key: str, path: Path, shape: tuple[int, ...] | None):
    """(frame ids or None, array [T, ...]) of a per-frame entry stored as a list or a dict."""
    if key not in data:
        raise InputError(path, f"no {key!r} entry")
    value = data[key]
    ids = None
    if isinstance(value, dict):
        try:
            items = sorted(((int(k), v) for k, v in value.items()), key=lambda kv: kv[0])
        except ValueError:
            raise InputError(path, f"{key!r} keys must be frame numbers") from None
        ids = [k for k, _ in items]
        value = [v for _, v in items]
    if not isinstance(value, list) or not value:
        raise InputError(path, f"{key!r} must be a non-empty list or dict of frames")
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (ValueError, TypeError):
        raise InputError(path, f"{key!r} holds ragged or non-numeric frames") from None
    if shape is not None and arr.shape[1:] != shape:
        raise InputError(path, f"{key!r} frames have shape {list(arr.shape[1:])}, expected {list(shape)}")
    if not np.isfinite(arr).all():
        bad = int(np.argwhere(~np.isfinite(arr.reshape(len(arr), -1)))[0, 0])
        raise InputError(path, f"{key!r} holds NaN or infinite values (frame {bad})")
    return ids, arr


def _check_rigid(arr: np.ndarray, path: Path, key: str) -> None:
    ok = is_rigid(arr)
    if not ok.all():
        bad = np.argwhere(~ok)[0]
        where = f"frame {bad[0]}" + (f", bone {bad[1]}" if len(bad) > 1 else "")
        raise InputError(path, f"{key!r} is not a rigid transform at {where}")


def _numbered(folder: Path, pattern: str) -> dict[int, Path]:
    rx = re.compile(pattern)
    out = {}
    if folder.is_dir():
        for p in folder.iterdir():
            m = rx.fullmatch(p.name)
            if m:
                out[int(m.group(1))] = p
    return dict(sorted(out.items()))


def detect_layout(folder: str | os.PathLike) -> str:
    """``"main"`` or ``"ppr"`` (also lab4dgs) for an export folder.

    Raises:
        InputError: the folder is missing or holds neither layout.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(folder, "no such folder")
    if (folder / "fg" / "motion.json").is_file():
        return LAYOUT_PPR
    if list(folder.glob("*-motion.json")):
        return LAYOUT_MAIN
    raise InputError(folder, "not a Lab4D export (neither fg/motion.json nor {cate}-motion.json)")


def _read_camera(folder: Path, exp: Lab4DExport) -> None:
    cam_path = folder / "camera.json"
    if not cam_path.is_file():
        return
    cam = _load_json(cam_path)
    if not isinstance(cam, dict):
        raise InputError(cam_path, "expected a JSON object")
    if "intrinsics" in cam:
        intr = np.asarray(cam["intrinsics"], dtype=np.float64)
        if intr.ndim == 1:
            intr = intr[None]
        if intr.ndim != 2 or intr.shape[1] != 4 or not np.isfinite(intr).all() or (intr[:, :2] <= 0).any():
            raise InputError(cam_path, "'intrinsics' must be N x 4 finite fx fy cx cy with positive focal lengths")
        if len(intr) == 1:
            intr = np.repeat(intr, exp.num_frames, 0)
        if len(intr) != exp.num_frames:
            raise InputError(cam_path, f"'intrinsics' has {len(intr)} frames, the motion has {exp.num_frames}")
        exp.intrinsics = intr
    if "raw_size" in cam:
        size = cam["raw_size"]
        if not (isinstance(size, list) and len(size) == 2 and all(isinstance(v, (int, float)) and v > 0 for v in size)):
            raise InputError(cam_path, "'raw_size' must be [width, height] in pixels")
        # Lab4D stores raw_size as (height, width) of the video frames.
        exp.raw_size = (int(size[1]), int(size[0]))
    if "bg_scale" in cam:
        s = cam["bg_scale"]
        if not (isinstance(s, (int, float)) and np.isfinite(s) and s > 0):
            raise InputError(cam_path, "'bg_scale' must be a positive number")
        exp.bg_scale = float(s)


def read_export(folder: str | os.PathLike) -> Lab4DExport:
    """Read and check a Lab4D export folder of either layout.

    Raises:
        InputError: a missing file, a malformed JSON entry, NaN or non-rigid matrices,
            mismatched frame counts, or a joint count other than the quad skeleton's.
    """
    folder = Path(folder)
    layout = detect_layout(folder)
    if layout == LAYOUT_MAIN:
        motions = sorted(folder.glob("*-motion.json"))
        if len(motions) > 1:
            raise InputError(folder, f"several *-motion.json files ({', '.join(p.name for p in motions)})")
        motion_path = motions[0]
        cate = motion_path.name[: -len("-motion.json")]
        data = _load_json(motion_path)
        rest = folder / f"{cate}.obj"
        bg_mesh = None
        frame_meshes = _numbered(folder, re.escape(cate) + r"-(\d+)\.obj")
        bone_meshes = _numbered(folder, re.escape(cate) + r"-(\d+)-bone\.obj")
        space = "camera"
    else:
        motion_path = folder / "fg" / "motion.json"
        data = _load_json(motion_path)
        rest = folder / "fg-mesh.obj"
        bg_mesh = folder / "bg-mesh.obj"
        if not bg_mesh.is_file():
            alt = folder / "bg" / "mesh" / "00000.obj"
            bg_mesh = alt if alt.is_file() else None
        frame_meshes = _numbered(folder / "fg" / "mesh", r"(\d+)\.obj")
        bone_meshes = _numbered(folder / "fg" / "bone", r"(\d+)\.obj")
        space = "object"
    if not isinstance(data, dict):
        raise InputError(motion_path, "expected a JSON object with field2cam, t_articulation, joint_so3")
    if not rest.is_file():
        raise InputError(rest, "no such file (the export's rest mesh)")
    ids_a, f2c = _per_frame(data, "field2cam", motion_path, (4, 4))
    ids_b, so3 = _per_frame(data, "joint_so3", motion_path, None)
    ids_c, tart = _per_frame(data, "t_articulation", motion_path, None)
    if so3.ndim != 3 or so3.shape[2] != 3:
        raise InputError(motion_path, f"'joint_so3' frames must be K x 3, got {list(so3.shape[1:])}")
    if tart.ndim != 4 or tart.shape[2:] != (4, 4):
        raise InputError(motion_path, f"'t_articulation' frames must be K x 4 x 4, got {list(tart.shape[1:])}")
    from pets_usd.core.species.quad import QUAD_NAMES

    k = len(QUAD_NAMES)
    if so3.shape[1] != k:
        raise InputError(motion_path, f"'joint_so3' has {so3.shape[1]} joints per frame; the quad skeleton has {k}")
    if tart.shape[1] != k:
        raise InputError(motion_path, f"'t_articulation' has {tart.shape[1]} bones per frame; the quad skeleton has {k}")
    counts = {"field2cam": len(f2c), "joint_so3": len(so3), "t_articulation": len(tart)}
    if len(set(counts.values())) != 1:
        raise InputError(motion_path, "mismatched frame counts: " + ", ".join(f"{n} {c}" for n, c in counts.items()))
    id_lists = [i for i in (ids_a, ids_b, ids_c) if i is not None]
    if id_lists and any(i != id_lists[0] for i in id_lists):
        raise InputError(motion_path, "field2cam, joint_so3 and t_articulation cover different frame ids")
    _check_rigid(f2c, motion_path, "field2cam")
    _check_rigid(tart, motion_path, "t_articulation")
    n = len(f2c)
    if id_lists:
        frame_ids = id_lists[0]
    elif len(frame_meshes) == n:
        frame_ids = list(frame_meshes)
    else:
        frame_ids = list(range(n))
    exp = Lab4DExport(folder, layout, frame_ids, f2c, tart, so3, rest_mesh=rest, bg_mesh=bg_mesh,
                      frame_meshes_space=space)
    for name, meshes in (("per-frame meshes", frame_meshes), ("bone files", bone_meshes)):
        if meshes and len(meshes) != n:
            raise InputError(folder, f"mismatched frame counts: {len(meshes)} {name}, {n} motion frames")
        if meshes and list(meshes) != frame_ids and len(meshes) == n and id_lists:
            raise InputError(folder, f"{name} are numbered differently from the motion's frame ids")
    exp.frame_meshes = list(frame_meshes.values())
    exp.bone_meshes = list(bone_meshes.values())
    if layout == LAYOUT_PPR:
        bg_path = folder / "bg" / "motion.json"
        if bg_path.is_file():
            bg = _load_json(bg_path)
            if not isinstance(bg, dict):
                raise InputError(bg_path, "expected a JSON object with field2cam")
            bg_ids, bg_f2c = _per_frame(bg, "field2cam", bg_path, (4, 4))
            if len(bg_f2c) != n:
                raise InputError(bg_path, f"mismatched frame counts: field2cam has {len(bg_f2c)} frames, fg/motion.json {n}")
            if bg_ids is not None and id_lists and bg_ids != frame_ids:
                raise InputError(bg_path, "field2cam covers different frame ids from fg/motion.json")
            _check_rigid(bg_f2c, bg_path, "field2cam")
            exp.field2cam_bg = bg_f2c
        w_path = folder / "bg" / "field2world.json"
        if w_path.is_file():
            w = np.asarray(_load_json(w_path), dtype=np.float64)
            if w.shape != (4, 4):
                raise InputError(w_path, f"expected a 4 x 4 matrix, got shape {list(w.shape)}")
            _check_rigid(w[None], w_path, "field2world")
            exp.field2world = w
    _read_camera(folder, exp)
    return exp


__all__ = ["LAYOUT_MAIN", "LAYOUT_PPR", "Lab4DExport", "detect_layout", "read_export"]
