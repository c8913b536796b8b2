"""Lab4D exports -> a cat asset, its animation, the scene, a camera and a shot.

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

Decisions where Lab4D is silent or the export does not say:

- Axes. The foreground object space is Lab4D's OpenCV-style one: its GL rest skeleton
  (+y up, head +z, left +x) with y and z negated, so y down and head towards -z. The
  real ``cat-pikachu-mesh.obj`` is so (its legs point to +y, its tail to +z), whatever
  its README says. ``object_axes="gl"`` reads an export whose object space is already
  GL (the canonical frame's axes). ``field2cam`` maps into OpenCV cameras;
  the scene (background field) and ``field2world``'s world are OpenCV-like too
  (``world_axes="gl"`` if a world is already y-up); OpenCV -> USD is ``diag(1, -1, -1)``.
- Scale. The export's unit is not metric. Metres per export unit ``s``: ``world_scale``
  when given (the ``--world-scale`` flag, else ``camera.json``'s ``bg_scale``), otherwise
  the rest skeleton's nose-to-tail-base length is made ``body_length`` (0.45 m, a cat).
- Canonical placement. The asset is the export's object space scaled by ``s`` and shifted
  (as the template is) so the lowest paw joint sits at paw height above y = 0; the root
  path absorbs the shift, so world positions are exactly the export's.
- Rest skeleton. Recovered from the export, not assumed: ``t_articulation`` gives each
  bone's posed rotation (which must equal the chain of ``exp(joint_so3)``) and its centre
  (midpoint of the joint and the mean of its children; a leaf's centre is its joint);
  the rest offsets follow by linear least squares over all frames.
- Root. ``object_to_scene = inv(field2cam_bg) @ field2cam_fg`` (then ``field2world``) with
  a background; without one the world is the (assumed static) camera.
- Skin weights. From the Gaussian bones the bone files draw when they hold one ellipsoid per
  joint (fitted exactly, moved to the rest pose through ``t_articulation``); otherwise (no
  bone files, or Lab4D's skeleton drawing of spheres and links) from the recovered skeleton.
- Time. Frame ``i`` of the export is time code ``i`` at ``fps`` (30 unless given); Lab4D's
  absolute frame ids are kept in the animation layer's customLayerData.
"""

from __future__ import annotations

import json
import logging
import os
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from pets_usd.core.axes import CV_TO_GL, is_rigid
from pets_usd.core.config import Skinning, check_choice, check_positive, check_range
from pets_usd.core.errors import InputError
from pets_usd.core.species.quad import CAT_BODY_LENGTH

log = logging.getLogger(__name__)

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


# ----------------------------------------------------------------------------- reading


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


# ------------------------------------------------------------------------ rest skeleton


def bone_centre_matrix(parents: np.ndarray) -> np.ndarray:
    """[J, J] matrix taking joint positions to Lab4D bone centres.

    A bone's centre is the midpoint of its joint and the mean of the joint's children;
    a leaf's centre is its joint.
    """
    j = len(parents)
    m = np.zeros((j, j))
    for i in range(j):
        kids = [c for c in range(j) if parents[c] == i]
        if kids:
            m[i, i] = 0.5
            m[i, kids] += 0.5 / len(kids)
        else:
            m[i, i] = 1.0
    return m


def articulation_rotations(so3: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """Global rotations [T, J, 3, 3] of the chain of ``exp(joint_so3)`` (independent of rest)."""
    from pets_usd.core.kinematics.skinning import forward_kinematics

    return forward_kinematics(np.zeros((len(parents), 3)), parents, so3)[..., :3, :3]


def recover_rest_joints(t_articulation: np.ndarray, joint_so3: np.ndarray, parents: np.ndarray,
                        source: str = "<export>", rotation_tol_deg: float = 0.5) -> tuple[np.ndarray, float]:
    """Rest joint positions [J, 3] (object units) from posed bone transforms and joint rotations.

    Joint ``i`` sits at ``p_i(t) = p_parent(t) + R_parent(t) l_i`` (roots: ``p_i = l_i``) with
    unknown rest offsets ``l``; the bone centres ``c(t) = M p(t)`` are linear in ``l``, so
    ``l`` is the least-squares solution over all frames.

    Returns:
        (rest positions [J, 3], RMS residual of the bone centres in object units).

    Raises:
        InputError: the bone rotations disagree with ``joint_so3``.
    """
    t, j = joint_so3.shape[:2]
    rot = articulation_rotations(joint_so3, parents)  # [T, J, 3, 3]
    diff = np.einsum("tjab,tjac->tjbc", rot, t_articulation[..., :3, :3])
    angle = np.degrees(np.arccos(np.clip((np.trace(diff, axis1=-2, axis2=-1) - 1) / 2, -1, 1)))
    if angle.max() > rotation_tol_deg:
        f, b = np.unravel_index(int(angle.argmax()), angle.shape)
        raise InputError(source, f"t_articulation rotation of bone {b} at frame {f} is {angle.max():.2f} degrees "
                                 "from the chain of joint_so3 (inconsistent export)")
    # p(t) = A(t) l, A block [J*3, J*3]
    a = np.zeros((t, j, 3, j, 3))
    for i in range(j):
        p = parents[i]
        if p >= 0:
            a[:, i] = a[:, p]
            a[:, i, :, i, :] = rot[:, p]
        else:
            a[:, i, :, i, :] = np.eye(3)
    m = bone_centre_matrix(parents)
    c_mat = np.einsum("ik,tkalb->tialb", m, a).reshape(t * j * 3, j * 3)
    rhs = t_articulation[..., :3, 3].reshape(t * j * 3)
    sol, *_ = np.linalg.lstsq(c_mat, rhs, rcond=None)
    resid = float(np.sqrt(np.mean((c_mat @ sol - rhs) ** 2)))
    local = sol.reshape(j, 3)
    rest = np.zeros((j, 3))
    for i in range(j):
        rest[i] = local[i] + (rest[parents[i]] if parents[i] >= 0 else 0)
    return rest, resid


# ------------------------------------------------------------------------ bone ellipsoids


def _components(vertices: np.ndarray, faces: np.ndarray) -> list[np.ndarray]:
    """Vertex index arrays of the connected components, ordered by their first vertex."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = len(vertices)
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    _, labels = connected_components(g, directed=False)
    comps: dict[int, list[int]] = {}
    for v, lab in enumerate(labels):
        comps.setdefault(int(lab), []).append(v)
    return sorted((np.array(c) for c in comps.values()), key=lambda c: int(c[0]))


def fit_ellipsoid(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centre [3], rotation [3, 3] (columns = axes) and radii [3] of points on an ellipsoid.

    Solves the quadric ``x^T Q x + b^T x = 1`` by least squares; exact for any
    tessellated sphere under an affine map.
    """
    mu = points.mean(0)
    scale = max(float(np.abs(points - mu).max()), 1e-12)
    x = (points - mu) / scale
    d = np.stack([x[:, 0] ** 2, x[:, 1] ** 2, x[:, 2] ** 2, 2 * x[:, 0] * x[:, 1], 2 * x[:, 0] * x[:, 2],
                  2 * x[:, 1] * x[:, 2], x[:, 0], x[:, 1], x[:, 2]], 1)
    coef, *_ = np.linalg.lstsq(d, np.ones(len(x)), rcond=None)
    q = np.array([[coef[0], coef[3], coef[4]], [coef[3], coef[1], coef[5]], [coef[4], coef[5], coef[2]]])
    b = coef[6:]
    centre = -0.5 * np.linalg.solve(q, b)
    k = 1 + centre @ q @ centre
    evals, evecs = np.linalg.eigh(q / k)
    if (evals <= 0).any():
        raise ValueError("points do not lie on an ellipsoid")
    radii = 1 / np.sqrt(evals) * scale
    if np.linalg.det(evecs) < 0:
        evecs[:, 2] *= -1
    return centre * scale + mu, evecs, radii


def read_bone_ellipsoids(path: Path, num_joints: int):
    """Ellipsoids (centres [J, 3], rotations [J, 3, 3], radii [J, 3]) of a bone file, or None.

    None when the file is Lab4D's skeleton drawing (spheres on joints, boxes on links) or
    otherwise does not hold exactly one ellipsoid per joint.
    """
    from pets_usd.ingest.meshes import load_mesh_file

    meshes = load_mesh_file(path)
    pts = np.concatenate([m.points for m in meshes])
    faces = np.concatenate([m.faces + sum(len(mm.points) for mm in meshes[:i]) for i, m in enumerate(meshes)])
    comps = _components(pts, faces)
    if len(comps) != num_joints:
        return None
    out = []
    for c in comps:
        try:
            out.append(fit_ellipsoid(pts[c]))
        except (ValueError, np.linalg.LinAlgError):
            return None
        centre, rot, radii = out[-1]
        resid = np.abs(np.einsum("na,ab,nb->n", pts[c] - centre, rot @ np.diag(1 / radii**2) @ rot.T, pts[c] - centre) - 1)
        if resid.max() > 1e-2:
            return None
    return (np.stack([o[0] for o in out]), np.stack([o[1] for o in out]), np.stack([o[2] for o in out]))


def read_skeleton_drawing(path: Path, num_joints: int) -> np.ndarray | None:
    """Joint centres [J, 3] of Lab4D's skeleton drawing (J spheres, then boxes on the links), or None."""
    from pets_usd.ingest.meshes import load_mesh_file

    meshes = load_mesh_file(path)
    pts = np.concatenate([m.points for m in meshes])
    faces = np.concatenate([m.faces + sum(len(mm.points) for mm in meshes[:i]) for i, m in enumerate(meshes)])
    comps = _components(pts, faces)
    if len(comps) <= num_joints:
        return None
    spheres = comps[:num_joints]
    sizes = {len(c) for c in spheres}
    if len(sizes) != 1:
        return None
    centres = np.stack([pts[c].mean(0) for c in spheres])
    radii = np.array([np.linalg.norm(pts[c] - m, axis=1).std() for c, m in zip(spheres, centres)])
    if (radii > 1e-3 * np.ptp(pts, axis=0).max() + 1e-9).any():  # not spheres
        return None
    return centres


# ------------------------------------------------------------------------------ import


#: Axes of a Lab4D space: ``cv`` = OpenCV-like (y down), ``gl`` = OpenGL/USD (y up).
Lab4DAxes = Literal["cv", "gl"]


@dataclass
class Lab4DImportConfig:
    """Options of :func:`import_lab4d`; checked on construction.

    Attributes:
        fps: frames per second of the export (Lab4D does not store it; positive).
        body_length: nose-to-tail-base metres used for the scale when no world scale is known (positive).
        world_scale: metres per export unit (positive); overrides camera.json's ``bg_scale`` and ``body_length``.
        object_axes: ``"cv"`` (y down, head -z: Lab4D's object space) or ``"gl"`` (+y up, head +z).
        world_axes: axes of the scene / field2world world: ``"cv"`` (y down) or ``"gl"`` (y up).
        skinning: the asset's skinning method, ``"dqs"`` or ``"lbs"``.
        top_k: influences per vertex (1 to 8).

    Raises:
        ConfigError: a field outside its choices or range (the error names the field).

    Example:
        >>> Lab4DImportConfig(world_axes="up")
        Traceback (most recent call last):
            ...
        pets_usd.core.errors.ConfigError: world_axes 'up': expected one of cv, gl
    """

    fps: float = 30.0
    body_length: float = CAT_BODY_LENGTH
    world_scale: float | None = None
    object_axes: Lab4DAxes = "cv"
    world_axes: Lab4DAxes = "cv"
    skinning: Skinning = "dqs"
    top_k: int = 4

    def __post_init__(self) -> None:
        check_positive("fps", self.fps)
        check_positive("body_length", self.body_length)
        check_positive("world_scale", self.world_scale, optional=True)
        check_choice("object_axes", self.object_axes, Lab4DAxes)
        check_choice("world_axes", self.world_axes, Lab4DAxes)
        check_choice("skinning", self.skinning, Skinning)
        check_range("top_k", self.top_k, 1, 8)


@dataclass
class Lab4DImport:
    """The converted export, canonical frame (Y-up, metres) and USD world axes.

    Attributes:
        template: the asset's CatTemplate (rest mesh, recovered skeleton, weights).
        motion: root poses (canonical -> world) and joint_so3.
        metres_per_unit: the scale used.
        object_to_canonical: [4, 4] similarity from export object space to the asset's frame.
        export_world_to_world: [4, 4] similarity from the export's world (scene or camera
            frame, export units) to the USD world in metres.
        camera: [T, 4, 4] USD camera-to-world, or None.
        weights_from: ``"ellipsoids"`` or ``"skeleton"``.
        rest_residual: RMS bone-centre residual of the rest skeleton fit (export units).
        drawing_error: where the bone file is Lab4D's skeleton drawing, the largest distance
            (fraction of body length) between its joints and the recovered skeleton's at frame 0.
    """

    export: Lab4DExport
    template: object
    motion: object
    metres_per_unit: float
    object_to_canonical: np.ndarray
    export_world_to_world: np.ndarray
    object_to_world_export: np.ndarray
    camera: np.ndarray | None
    weights_from: str
    rest_residual: float
    drawing_error: float | None = None


def _axes(name: Lab4DAxes, what: str) -> np.ndarray:
    check_choice(what, name, Lab4DAxes)
    return np.eye(4) if name == "gl" else CV_TO_GL.copy()


def object_to_world_export(exp: Lab4DExport) -> np.ndarray:
    """[T, 4, 4] object -> export world (``field2world @ inv(field2cam_bg) @ field2cam_fg``; camera without bg)."""
    from pets_usd.core.geometry.se3 import invert_rigid

    if exp.field2cam_bg is None:
        return exp.field2cam_fg.copy()
    out = invert_rigid(exp.field2cam_bg) @ exp.field2cam_fg
    if exp.field2world is not None:
        out = exp.field2world @ out
    return out


def convert_export(exp: Lab4DExport, config: Lab4DImportConfig | None = None, progress: bool = False) -> Lab4DImport:
    """Convert a read export to the canonical frame: skeleton, mesh, weights, motion, camera."""
    from pets_usd.core.geometry.se3 import invert_rigid
    from pets_usd.ingest.meshes import load_mesh_file
    from pets_usd.core.motion import Motion
    from pets_usd.core.species.bones import GaussianBones, gaussian_bones, skinning_weights
    from pets_usd.core.species.quad import canonicalise, quad_from_rest
    from pets_usd.core.species.template import CatTemplate

    config = config or Lab4DImportConfig()
    from pets_usd.core.species.quad import QUAD_PARENTS

    parents = np.array(QUAD_PARENTS)
    rest_obj, resid = recover_rest_joints(exp.t_articulation, exp.joint_so3, parents, str(exp.root))
    a_obj = _axes(config.object_axes, "object_axes")
    a_world = _axes("cv" if exp.field2cam_bg is None else config.world_axes, "world_axes")
    rest_axes = rest_obj @ a_obj[:3, :3].T
    raw = quad_from_rest(rest_axes)
    raw_len = raw.body_length
    if not raw_len > 0:
        raise InputError(exp.root, "the recovered rest skeleton has no positive nose-to-tail length (wrong object axes?)")
    s = config.world_scale or exp.bg_scale or (config.body_length / raw_len)
    canon = canonicalise(rest_axes, body_length=s * raw_len)
    offset = (canon - s * rest_axes).mean(0)  # canonical = s * A_obj x + offset
    skeleton = quad_from_rest(canon)
    k_obj = np.eye(4)
    k_obj[:3, :3] = s * a_obj[:3, :3]
    k_obj[:3, 3] = offset
    w_world = np.diag([s, s, s, 1.0]) @ a_world  # export world -> USD world metres

    # Motion: G_t = W E_t K^-1 (rigid).
    e = object_to_world_export(exp)
    root = w_world @ e @ np.linalg.inv(k_obj)
    root[:, 3] = [0, 0, 0, 1]
    # orthonormalise numerically
    u, _, vt = np.linalg.svd(root[:, :3, :3])
    root[:, :3, :3] = u @ vt
    # joint_so3 are local rotations in object axes; re-express in canonical axes.
    so3 = exp.joint_so3 @ a_obj[:3, :3].T
    motion = Motion(config.fps, root, so3, None)

    meshes = load_mesh_file(exp.rest_mesh)
    pts = np.concatenate([m.points for m in meshes])
    faces = np.concatenate([m.faces + sum(len(mm.points) for mm in meshes[:i]) for i, m in enumerate(meshes)])
    points = pts @ k_obj[:3, :3].T + k_obj[:3, 3]

    weights_from = "skeleton"
    drawing_error = None
    bones = gaussian_bones(skeleton)
    if exp.bone_meshes:
        ell = read_bone_ellipsoids(exp.bone_meshes[0], exp.num_joints)
        if ell is not None:
            centres, rots, radii = ell
            to_obj = np.eye(4) if exp.frame_meshes_space == "object" else invert_rigid(exp.field2cam_fg[0])
            tart = exp.t_articulation[0]
            rest_centres = bone_centre_matrix(parents) @ rest_obj
            c_obj = centres @ to_obj[:3, :3].T + to_obj[:3, 3]
            r_obj = to_obj[:3, :3] @ rots
            c_rest = rest_centres + np.einsum("jba,jb->ja", tart[:, :3, :3], c_obj - tart[:, :3, 3])
            r_rest = np.einsum("jba,jbc->jac", tart[:, :3, :3], r_obj)
            bones = GaussianBones(c_rest @ k_obj[:3, :3].T + k_obj[:3, 3],
                                  np.einsum("ab,jbc->jac", a_obj[:3, :3], r_rest), radii * s)
            weights_from = "ellipsoids"
        else:
            log.info("%s: bone file is not one ellipsoid per joint; weights from the skeleton", exp.bone_meshes[0])
            drawn = read_skeleton_drawing(exp.bone_meshes[0], exp.num_joints)
            if drawn is not None:  # Lab4D's skeleton drawing: check the recovered skeleton against it
                from pets_usd.core.kinematics.skinning import joint_world_positions

                to_space = exp.field2cam_fg[0] if exp.frame_meshes_space == "camera" else np.eye(4)
                p0 = joint_world_positions(quad_from_rest(rest_obj), exp.joint_so3[:1])[0]
                p0 = p0 @ to_space[:3, :3].T + to_space[:3, 3]
                drawing_error = float(np.linalg.norm(p0 - drawn, axis=1).max() / raw_len)
                if drawing_error > 0.02:
                    warnings.warn(f"{exp.bone_meshes[0]}: the drawn skeleton is {drawing_error:.1%} of the body length "
                                  "from the one motion.json gives (axes or layout not as expected?)", stacklevel=2)
    idx, w = skinning_weights(points, bones, top_k=config.top_k)
    normals = np.concatenate([m.normals for m in meshes]) @ a_obj[:3, :3].T
    uv_list = [m.uvs if m.uvs is not None else np.zeros((len(m.points), 2)) for m in meshes]
    template = CatTemplate(skeleton, points, faces.astype(np.int32), normals.astype(np.float32),
                           np.concatenate(uv_list).astype(np.float32), idx, w)

    camera = None
    if exp.field2cam_bg is not None or exp.intrinsics is not None:
        if exp.field2cam_bg is not None:
            cam_to_world_export = invert_rigid(exp.field2cam_bg)
            if exp.field2world is not None:
                cam_to_world_export = exp.field2world @ cam_to_world_export
        else:
            cam_to_world_export = np.repeat(np.eye(4)[None], exp.num_frames, 0)
        # USD camera axes (x right, y up, looking down -z) -> OpenCV camera axes: diag(1, -1, -1)
        camera = w_world @ cam_to_world_export @ CV_TO_GL @ np.diag([1 / s, 1 / s, 1 / s, 1.0])
        camera[:, 3] = [0, 0, 0, 1]
    return Lab4DImport(exp, template, motion, s, k_obj, w_world, e, camera, weights_from, resid, drawing_error)


def _write_camera(path: Path, result: Lab4DImport, fps: float, force: bool) -> Path:
    """A camera layer: ``/Camera`` with time-sampled transform and intrinsics."""
    from pxr import Gf, Sdf, UsdGeom

    from pets_usd.usd.animation import set_time_samples
    from pets_usd.usd.schema import gf_matrix
    from pets_usd.usd.stage import CANONICAL, new_stage, save_stage, set_stage_metadata

    exp = result.export
    t = exp.num_frames
    stage = new_stage()
    cam = UsdGeom.Camera.Define(stage, "/Camera")
    op = cam.AddTransformOp()
    cam.CreateClippingRangeAttr(Gf.Vec2f(0.01, 1000.0))
    cam.CreateProjectionAttr(UsdGeom.Tokens.perspective)
    layer = stage.GetRootLayer()
    times = np.arange(t, dtype=np.float64)
    h_ap = 36.0  # mm; focal length and offsets follow from the pixel intrinsics
    focal = v_ap = h_off = v_off = None
    if exp.intrinsics is not None:
        fx, fy, cx, cy = exp.intrinsics.T
        if exp.raw_size is not None:
            width, height = exp.raw_size
        else:
            width, height = 2 * np.median(cx), 2 * np.median(cy)
        pitch = h_ap / width
        focal = fx * pitch
        v_ap = height * pitch * fx / fy  # keeps fy with one focal length
        h_off = (cx - width / 2) * pitch
        v_off = -(cy - height / 2) * pitch * fx / fy
    series = []
    if focal is not None:
        cam.CreateHorizontalApertureAttr(h_ap)
        series = [(cam.CreateFocalLengthAttr(), focal), (cam.CreateVerticalApertureAttr(), v_ap),
                  (cam.CreateHorizontalApertureOffsetAttr(), h_off), (cam.CreateVerticalApertureOffsetAttr(), v_off)]
    with Sdf.ChangeBlock():
        set_time_samples(layer, op.GetAttr().GetPath(), times, [gf_matrix(m) for m in result.camera])
        for attr, values in series:
            set_time_samples(layer, attr.GetPath(), times, [float(v) for v in values])
    set_stage_metadata(stage, CANONICAL, default_prim="/Camera", fps=fps, start=0, end=t - 1,
                       comment="pets-usd camera from a Lab4D export")
    return save_stage(stage, path, force)


def import_lab4d(export_dir: str | os.PathLike, out_dir: str | os.PathLike, config: Lab4DImportConfig | None = None,
                 force: bool = False, progress: bool = False) -> dict[str, Path]:
    """Import a Lab4D export as USD layers (``pets-usd import lab4d``).

    Writes ``cat.usda`` (asset), ``anim.usda`` (motion), ``scene.usda`` (background mesh,
    when the export has one), ``camera.usda`` (when it has a background or intrinsics) and
    ``shot.usda`` composing them, all in the canonical frame (Y-up, metres). Nothing is left
    behind when any step fails.

    Returns:
        name -> written path.

    Example:
        >>> import_lab4d("logdir/cat-pikachu/export_0000", "pikachu_usd")   # doctest: +SKIP
        {'cat': ..., 'anim': ..., 'shot': ...}
    """
    from tqdm import tqdm

    from pets_usd.core.io import check_writable, rollback_on_error
    from pets_usd.ingest.meshes import load_mesh_file, write_scene_layer
    from pets_usd.usd.animation import write_animation
    from pets_usd.usd.asset import write_cat_asset
    from pets_usd.usd.schema import Provenance
    from pets_usd.usd.shot import write_shot
    from pets_usd.usd.stage import CANONICAL

    config = config or Lab4DImportConfig()
    out_dir = Path(out_dir)
    exp = read_export(export_dir)  # checks everything before any progress is shown
    paths = {"cat": out_dir / "cat.usda", "anim": out_dir / "anim.usda", "shot": out_dir / "shot.usda"}
    if exp.bg_mesh is not None:
        paths["scene"] = out_dir / "scene.usda"
    if exp.field2cam_bg is not None or exp.intrinsics is not None:
        paths["camera"] = out_dir / "camera.usda"
    for p in paths.values():  # refuse before any work
        check_writable(p, force)
    steps = tqdm(total=6, desc="import lab4d", disable=not progress, unit="step")
    steps.update()
    try:
        result = convert_export(exp, config)
    except BaseException:
        steps.close()
        raise
    steps.update()
    scene_meshes = None
    if exp.bg_mesh is not None:
        scene_meshes = load_mesh_file(exp.bg_mesh)
        w = result.export_world_to_world
        sw = np.eye(4) if exp.field2world is None else exp.field2world
        m = w @ sw
        for sm in scene_meshes:
            sm.points = sm.points @ m[:3, :3].T + m[:3, 3]
            if sm.normals is not None:
                sm.normals = sm.normals @ (m[:3, :3] / result.metres_per_unit).T
    out_dir.mkdir(parents=True, exist_ok=True)
    tex = out_dir / "scene_textures"  # write_scene_layer's textures for scene.usda
    try:
        with rollback_on_error([tex]) as written:
            written.append(write_cat_asset(result.template, paths["cat"], skinning=config.skinning, force=force,
                                           source=f"lab4d:{exp.layout}:{exp.root.name}"))
            steps.update()
            prov = Provenance(model_id="lab4d-import", source=str(exp.root.name))
            written.append(write_animation(result.motion, paths["anim"], result.template.skeleton, CANONICAL,
                                           provenance=prov, force=force))
            _record_frame_ids(paths["anim"], exp.frame_ids)
            steps.update()
            if scene_meshes is not None:
                written.append(write_scene_layer(scene_meshes, paths["scene"], CANONICAL, force=force,
                                                 comment=f"Background of the Lab4D export {exp.root.name}"))
                written.extend(tex.iterdir() if tex.is_dir() else ())
            if result.camera is not None:
                written.append(_write_camera(paths["camera"], result, config.fps, force))
            steps.update()
            written.append(write_shot(paths["shot"], paths.get("scene"), paths["cat"], {"lab4d": paths["anim"]},
                                      CANONICAL, config.fps, 0, exp.num_frames - 1, force=force))
            if "camera" in paths:
                _add_camera_to_shot(paths["shot"], paths["camera"])
            steps.update()
    finally:
        steps.close()
    if result.rest_residual > 1e-3 * result.template.skeleton.body_length / result.metres_per_unit:
        warnings.warn(f"{exp.root}: t_articulation centres fit the recovered skeleton with RMS "
                      f"{result.rest_residual:.3g} export units (expected ~0)", stacklevel=2)
    return paths


def _record_frame_ids(path: Path, frame_ids: list[int]) -> None:
    from pxr import Sdf, Vt

    from pets_usd.usd.stage import save_layer

    layer = Sdf.Layer.FindOrOpen(str(path))
    data = dict(layer.customLayerData)
    data["lab4dFrameIds"] = Vt.IntArray([int(i) for i in frame_ids])
    layer.customLayerData = data
    save_layer(layer, path, force=True)


def _add_camera_to_shot(shot: Path, camera: Path) -> None:
    from pxr import Sdf, UsdGeom, Usd

    from pets_usd.usd.stage import relative_asset_path, save_layer

    layer = Sdf.Layer.FindOrOpen(str(shot))
    stage = Usd.Stage.Open(layer)
    prim = UsdGeom.Camera.Define(stage, "/Shot/Camera").GetPrim()
    prim.GetReferences().AddReference(relative_asset_path(camera, shot))
    save_layer(layer, shot, force=True)
