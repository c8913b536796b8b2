"""Retargeting BVH motion onto the quad skeleton: the joint map and the rotation transfer.

:mod:`pets_usd.ingest.bvh` reads the file (:class:`~pets_usd.ingest.bvh.BvhClip`) and writes
its own skeleton; this module drives the project's 25-joint quad skeleton with it
(:func:`retarget_to_quad`), through a joint correspondence given by the user
(:func:`load_joint_map`) or found from common quadruped joint names (:func:`default_joint_map`).
Every name here is re-exported by :mod:`pets_usd.ingest.bvh`.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np

from pets_usd.core.config import StageUpAxis, Units, check_choice, check_positive
from pets_usd.core.errors import InputError

if TYPE_CHECKING:
    from pets_usd.ingest.bvh import BvhClip

#: A BVH file's units: a known unit, or ``"auto"`` (centimetres when the skeleton spans over 5 units).
BvhUnits = Literal["auto", Units]

#: Default correspondence, quad joint -> candidate BVH joint names (compared lower-case,
#: without namespace prefixes such as ``mixamorig:`` and without ``_``/``-``/spaces).
DEFAULT_MAP_CANDIDATES: dict[str, tuple[str, ...]] = {
    "root": ("hips", "pelvis", "root"),
    "spine1": ("spine", "spine0", "spine1", "lowerback"),
    "spine2": ("spine1", "spine2", "chest", "upperback"),
    "spine3": ("neck", "neck1", "spine3"),
    "spine4": ("head",),
    "L_shoulder": ("leftarm", "lupperarm", "leftupperarm", "lfrontupleg", "leftfrontupleg"),
    "L_elbow": ("leftforearm", "lforearm", "lfrontleg", "leftfrontleg"),
    "L_wrist": ("lefthand", "lhand", "lfrontfoot", "leftfrontfoot"),
    "R_shoulder": ("rightarm", "rupperarm", "rightupperarm", "rfrontupleg", "rightfrontupleg"),
    "R_elbow": ("rightforearm", "rforearm", "rfrontleg", "rightfrontleg"),
    "R_wrist": ("righthand", "rhand", "rfrontfoot", "rightfrontfoot"),
    "L_hip": ("leftupleg", "lthigh", "leftthigh", "lupleg"),
    "L_knee": ("leftleg", "lshin", "leftshin", "lcalf", "lleg"),
    "L_ankle": ("leftfoot", "lfoot"),
    "R_hip": ("rightupleg", "rthigh", "rightthigh", "rupleg"),
    "R_knee": ("rightleg", "rshin", "rightshin", "rcalf", "rleg"),
    "R_ankle": ("rightfoot", "rfoot"),
    "tail1": ("tail", "tail1", "tail01", "tail0"),
    "tail2": ("tail2", "tail02", "tail1"),
    "tail3": ("tail3", "tail03", "tail2"),
    "tail4": ("tail4", "tail04", "tail3"),
    "tail5": ("tail5", "tail05", "tail4"),
}


def _norm(name: str) -> str:
    return re.sub(r"[\s_\-\.]", "", name.split(":")[-1].split("|")[-1]).lower()


def default_joint_map(clip: BvhClip, target_names: list[str]) -> dict[str, str]:
    """Quad joint -> BVH joint, from :data:`DEFAULT_MAP_CANDIDATES` (each BVH joint used once).

    Tails are matched as a chain: the BVH joints named ``tail*`` in hierarchy order fill
    ``tail1..tail5``.
    """
    by_norm = {_norm(n): n for n in clip.names}
    used: set[str] = set()
    out: dict[str, str] = {}
    tails = [n for n in clip.names if _norm(n).startswith("tail")]
    for i, n in enumerate(tails[:5]):
        out[f"tail{i + 1}"] = n
        used.add(n)
    for quad, cands in DEFAULT_MAP_CANDIDATES.items():
        if quad in out or (quad != "root" and quad not in target_names):
            continue
        for c in cands:
            src = by_norm.get(c)
            if src is not None and src not in used:
                out[quad] = src
                used.add(src)
                break
    # The quad's shoulders hang off spine3: drive spine3 by the BVH joint the front legs hang
    # off (often Spine1/Chest, not Neck) and spine1/spine2 by the joints before it, so a neck
    # rotation never swings the front legs.
    idx = {n: i for i, n in enumerate(clip.names)}
    if "L_shoulder" in out and "root" in out and "spine3" in target_names:
        def ancestors(i: int) -> list[int]:
            chain = []
            while i >= 0:
                chain.append(i)
                i = int(clip.parents[i])
            return chain

        head = out.get("spine4")
        spine_path = set(ancestors(idx[head])) if head else set()
        attach = next((a for a in ancestors(idx[out["L_shoulder"]])[1:] if a in spine_path), None)
        root_i = idx[out["root"]]
        if attach is not None and attach != root_i:
            chain = [a for a in reversed(ancestors(attach)) if a != root_i and root_i in ancestors(a)]
            for k in ("spine1", "spine2", "spine3"):
                out.pop(k, None)
            for quad, src in zip(("spine3", "spine2", "spine1"), reversed(chain)):
                out[quad] = clip.names[src]
    return out


def load_joint_map(path: str | os.PathLike, clip: BvhClip, target_names: list[str]) -> dict[str, str]:
    """Read a ``{quad_joint: bvh_joint}`` JSON map and check both sides exist."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "no such file")
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(path, f"not valid JSON ({exc.__class__.__name__}: {exc})") from None
    if not isinstance(data, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in data.items()):
        raise InputError(path, "expected a JSON object {quad_joint: bvh_joint}")
    for k, v in data.items():
        if k != "root" and k not in target_names:
            raise InputError(path, f"{k!r} is not a joint of the target skeleton")
        if v not in clip.names:
            raise InputError(path, f"{v!r} is not a joint of {Path(clip.path).name}")
    return dict(data)


@dataclass
class RetargetConfig:
    """How a BVH clip drives the quad template; checked on construction.

    Attributes:
        up: source up axis, ``"y"`` or ``"z"``.
        units: source units (``"m"``, ``"cm"``, ...), or ``"auto"`` (:func:`resolve_units`).
        joint_map: quad joint (or ``"root"``) -> BVH joint; None = :func:`default_joint_map`.
        scale: metres per source metre applied to the root path (positive); None = hind-leg length ratio.

    Raises:
        ConfigError: a field outside its choices or range (the error names the field).

    Example:
        >>> RetargetConfig(units="furlong")
        Traceback (most recent call last):
            ...
        pets_usd.core.errors.ConfigError: units 'furlong': expected one of auto, m, cm, mm, in, ft
    """

    up: StageUpAxis = "y"
    units: BvhUnits = "auto"
    joint_map: dict[str, str] | None = None
    scale: float | None = None

    def __post_init__(self) -> None:
        check_choice("up", self.up, StageUpAxis)
        check_choice("units", self.units, BvhUnits)
        check_positive("scale", self.scale, optional=True)


def _first_child_point(clip: BvhClip, j: int, rest_world: np.ndarray) -> np.ndarray | None:
    kids = [c for c, p in enumerate(clip.parents) if p == j]
    if kids:
        return rest_world[kids[0], :3, 3]
    ends = [o for p, o in clip.end_sites if p == j]
    if ends:
        return rest_world[j, :3, :3] @ ends[0] + rest_world[j, :3, 3]
    return None


def _align(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Smallest rotation [3, 3] taking direction ``a`` onto direction ``b``."""
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    v = np.cross(a, b)
    c = float(a @ b)
    s = np.linalg.norm(v)
    if s < 1e-9:
        if c > 0:
            return np.eye(3)
        axis = np.cross(a, [1.0, 0, 0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(a, [0, 1.0, 0])
        axis /= np.linalg.norm(axis)
        return 2 * np.outer(axis, axis) - np.eye(3)
    from pets_usd.core.geometry.rotations import axis_angle_to_matrix

    return axis_angle_to_matrix(v / s * np.arctan2(s, c))


def retarget_to_quad(clip: BvhClip, skeleton, config: RetargetConfig | None = None):
    """Drive a quad skeleton with a BVH clip.

    Rotations are transferred through rest-pose-aligned frames: for a quad joint ``j``
    driven by BVH joint ``s``, the source's world rotation change from its rest pose,
    ``D_s(t) = W_s(t) W_s(rest)^-1``, is expressed in canonical axes (``C``: up axis, units,
    and a heading turn so the source's hips->head direction is +Z) and applied after the
    rotation that takes the quad's rest bone direction onto the source's rest bone
    direction, ``G_j(t) = C D_s(t) C^T A_j^T``; so every mapped quad bone points where its
    source bone points. Unmapped joints follow their parent. The root follows the source's
    root joint; its path is scaled by the hind-leg length ratio.

    Args:
        clip: the parsed BVH.
        skeleton: the target :class:`pets_usd.core.species.quad.Skeleton` (canonical, metres).
        config: axes, units, joint map, scale.

    Returns:
        :class:`pets_usd.core.motion.Motion` at the clip's frame rate, and the map used.
    """
    from pets_usd.core.axes import up_axis_matrix
    from pets_usd.core.geometry.rotations import matrix_to_axis_angle, yaw_matrix
    from pets_usd.core.motion import Motion
    from pets_usd.ingest.bvh import resolve_units

    config = config or RetargetConfig()
    names = list(skeleton.names)
    jmap = dict(config.joint_map) if config.joint_map is not None else default_joint_map(clip, names)
    if "root" not in jmap:
        jmap["root"] = clip.names[int(np.flatnonzero(clip.parents < 0)[0])]
    src_idx = {n: i for i, n in enumerate(clip.names)}
    mpu = resolve_units(clip, config.units)

    rest_w = clip.joint_world_transforms(clip.rest_local_transforms())  # [J, 4, 4]
    world = clip.joint_world_transforms()  # [T, Js, 4, 4]
    up = up_axis_matrix(config.up)[:3, :3]
    # Heading: source hips -> head (or the map's frontmost mapped joint) becomes +Z.
    root_s = src_idx[jmap["root"]]
    front = jmap.get("spine4") or jmap.get("spine3") or jmap.get("L_shoulder")
    if front is None:
        raise InputError(clip.path, "the joint map names no head, neck or shoulder: cannot tell where the animal faces")
    fwd = up @ (rest_w[src_idx[front], :3, 3] - rest_w[root_s, :3, 3])
    yaw = float(np.arctan2(fwd[0], fwd[2]))
    c = yaw_matrix(np.array([-yaw]))[0] @ up  # source axes -> canonical axes
    rest_pos = np.asarray(skeleton.rest_positions, dtype=np.float64)
    parents = np.asarray(skeleton.parents)
    children = {j: [k for k in range(len(names)) if parents[k] == j] for j in range(len(names))}

    # Scale: quad hind leg length over the source's (mapped hip..ankle chain + foot end).
    def chain_len(points: list[np.ndarray]) -> float:
        return float(sum(np.linalg.norm(b - a) for a, b in zip(points[:-1], points[1:])))

    scale = config.scale
    if scale is None:
        src_pts = [rest_w[src_idx[jmap[k]], :3, 3] for k in ("L_hip", "L_knee", "L_ankle") if k in jmap]
        if len(src_pts) >= 1:
            tip = _first_child_point(clip, src_idx[jmap[[k for k in ("L_hip", "L_knee", "L_ankle") if k in jmap][-1]]], rest_w)
            if tip is not None:
                src_pts.append(tip)
        q_ids = [names.index(k) for k in ("L_hip", "L_knee", "L_ankle", "L_foot") if k in names]
        src_len = chain_len(src_pts) * mpu
        scale = chain_len([rest_pos[i] for i in q_ids]) / src_len if src_len > 1e-9 and len(q_ids) > 1 else 1.0
        scale *= mpu
    else:
        scale *= mpu

    t = clip.num_frames
    glob = np.tile(np.eye(3), (t, len(names), 1, 1))
    # root rotation
    d_root = world[:, root_s, :3, :3] @ rest_w[root_s, :3, :3].T
    root_rot = c @ d_root @ c.T
    for j in range(len(names)):
        p = parents[j]
        parent_rot = root_rot if p < 0 else glob[:, p]
        src = jmap.get(names[j])
        kids = children[j]
        if src is None or not kids:
            glob[:, j] = parent_rot
            continue
        s = src_idx[src]
        # quad rest bone direction: to the (first) child, e.g. shoulder -> elbow
        q_dir = rest_pos[kids[0]] - rest_pos[j]
        child_src = jmap.get(names[kids[0]])
        s_child = rest_w[src_idx[child_src], :3, 3] if child_src is not None else _first_child_point(clip, s, rest_w)
        if s_child is None or np.linalg.norm(s_child - rest_w[s, :3, 3]) < 1e-9 or np.linalg.norm(q_dir) < 1e-12:
            a = np.eye(3)
        else:
            a = _align(q_dir, c @ (s_child - rest_w[s, :3, 3]))  # quad rest dir -> source rest dir
        d = world[:, s, :3, :3] @ rest_w[s, :3, :3].T
        glob[:, j] = c @ d @ c.T @ a
    # local rotations relative to the parent
    so3 = np.zeros((t, len(names), 3))
    for j in range(len(names)):
        p = parents[j]
        parent_rot = root_rot if p < 0 else glob[:, p]
        so3[:, j] = matrix_to_axis_angle(np.swapaxes(parent_rot, -1, -2) @ glob[:, j])
    # root translation: the quad's hip centre follows the source root joint.
    hip_ids = [names.index(k) for k in ("L_hip", "R_hip") if k in names]
    anchor = rest_pos[hip_ids].mean(0) if hip_ids else np.zeros(3)
    src_root = world[:, root_s, :3, 3] - rest_w[root_s, :3, 3]
    src_root_c = (c @ src_root.T).T * scale
    rest_anchor = anchor.copy()
    root = np.tile(np.eye(4), (t, 1, 1))
    root[:, :3, :3] = root_rot
    root[:, :3, 3] = rest_anchor + src_root_c - (root_rot @ anchor)
    return Motion(fps=clip.fps, root=root, so3=so3, labels=None), jmap


__all__ = ["BvhUnits", "DEFAULT_MAP_CANDIDATES", "RetargetConfig", "default_joint_map", "load_joint_map",
           "retarget_to_quad"]
