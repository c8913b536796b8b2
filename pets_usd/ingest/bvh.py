"""BVH motion capture: parser, forward kinematics, a generic UsdSkel writer, retargeting.

Conventions read (the BVH format as Biovision, CMU and Blender write it):

- ``CHANNELS`` may list rotation and position channels in any order on any joint.
  A joint's local transform is ``T(OFFSET + position channels) @ R``, where ``R`` is the
  product of the rotation channels in the order listed (``Zrotation Xrotation Yrotation``
  gives ``Rz @ Rx @ Ry``), angles in degrees. Position channels add to the offset (the
  common reading; a root whose offset is zero gets its channels as its position).
- ``End Site`` offsets are kept as end points (for bone directions when retargeting) but
  are not USD joints.
- Units and up axis are not in the file: ``units`` ("cm", "m", ... or "auto": cm when the
  rest skeleton spans more than 5 units) and ``up`` ("y" or "z") come from the caller.

Example:
    >>> clip = parse_bvh("walk.bvh")                    # doctest: +SKIP
    >>> clip.joint_world_transforms().shape             # doctest: +SKIP
    (120, 31, 4, 4)
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from pets_usd.core.config import StageUpAxis, Units, check_choice, check_positive
from pets_usd.core.errors import InputError

#: A BVH file's units: a known unit, or ``"auto"`` (centimetres when the skeleton spans over 5 units).
BvhUnits = Literal["auto", Units]

_ROT = {"xrotation": 0, "yrotation": 1, "zrotation": 2}
_POS = {"xposition": 0, "yposition": 1, "zposition": 2}


@dataclass
class BvhClip:
    """A parsed BVH file, numbers as in the file.

    Attributes:
        names: joint names [J] (parents before children; End Sites excluded).
        parents: int [J], -1 for roots.
        offsets: float64 [J, 3] rest offsets from the parent.
        channels: per joint, the channel names in file order.
        motion: float64 [T, C] channel values per frame, columns in file order.
        frame_time: seconds per frame.
        end_sites: (parent joint index, offset [3]) of each End Site.
        path: the file it came from.
    """

    names: list[str]
    parents: np.ndarray
    offsets: np.ndarray
    channels: list[list[str]]
    motion: np.ndarray
    frame_time: float
    end_sites: list[tuple[int, np.ndarray]] = field(default_factory=list)
    path: str = "<bvh>"

    @property
    def num_joints(self) -> int:
        return len(self.names)

    @property
    def num_frames(self) -> int:
        return int(self.motion.shape[0])

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time

    def channel_columns(self) -> list[np.ndarray]:
        """Column index range of each joint's channels in :attr:`motion`."""
        cols, start = [], 0
        for ch in self.channels:
            cols.append(np.arange(start, start + len(ch)))
            start += len(ch)
        return cols

    def local_transforms(self) -> np.ndarray:
        """Local joint transforms float64 [T, J, 4, 4] (``T(offset + pos) @ R``)."""
        from pets_usd.core.geometry.rotations import axis_angle_to_matrix

        t, j = self.num_frames, self.num_joints
        out = np.tile(np.eye(4), (t, j, 1, 1))
        for ji, (ch, cols) in enumerate(zip(self.channels, self.channel_columns())):
            trans = np.tile(self.offsets[ji], (t, 1))
            rot = np.tile(np.eye(3), (t, 1, 1))
            for name, col in zip(ch, cols):
                key = name.lower()
                if key in _POS:
                    trans[:, _POS[key]] += self.motion[:, col]
                else:
                    aa = np.zeros((t, 3))
                    aa[:, _ROT[key]] = np.radians(self.motion[:, col])
                    rot = rot @ axis_angle_to_matrix(aa)
            out[:, ji, :3, :3] = rot
            out[:, ji, :3, 3] = trans
        return out

    def rest_local_transforms(self) -> np.ndarray:
        """Rest local transforms [J, 4, 4]: translation = offset, no rotation."""
        out = np.tile(np.eye(4), (self.num_joints, 1, 1))
        out[:, :3, 3] = self.offsets
        return out

    def joint_world_transforms(self, local: np.ndarray | None = None) -> np.ndarray:
        """World transforms [T, J, 4, 4] by chaining local transforms down the hierarchy."""
        local = self.local_transforms() if local is None else local
        world = np.empty_like(local)
        for ji, p in enumerate(self.parents):
            world[..., ji, :, :] = local[..., ji, :, :] if p < 0 else world[..., p, :, :] @ local[..., ji, :, :]
        return world

    def rest_world_positions(self) -> np.ndarray:
        """Rest joint positions [J, 3] (offsets summed down the hierarchy)."""
        return self.joint_world_transforms(self.rest_local_transforms())[:, :3, 3]

    def end_site_world_positions(self, world: np.ndarray) -> np.ndarray:
        """Positions [..., E, 3] of the End Sites given joint world transforms [..., J, 4, 4]."""
        if not self.end_sites:
            return np.zeros(world.shape[:-3] + (0, 3))
        idx = np.array([p for p, _ in self.end_sites])
        off = np.stack([o for _, o in self.end_sites])
        w = world[..., idx, :, :]
        return (w[..., :3, :3] @ off[..., None])[..., 0] + w[..., :3, 3]


def _tokens(text: str):
    for lineno, line in enumerate(text.splitlines(), 1):
        for tok in line.split():
            yield lineno, tok


def parse_bvh(path: str | os.PathLike) -> BvhClip:
    """Parse a BVH file.

    Raises:
        InputError: missing file, or a malformed hierarchy/motion section (the message
            names the line).
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "no such file")
    try:
        text = path.read_text(encoding="utf-8", errors="strict")
    except (UnicodeDecodeError, OSError) as exc:
        raise InputError(path, f"cannot read as text ({exc.__class__.__name__})") from None
    lines = text.splitlines()
    try:
        motion_line = next(i for i, line in enumerate(lines) if line.strip().upper() == "MOTION")
    except StopIteration:
        raise InputError(path, "no MOTION section (not a BVH file?)") from None
    toks = list(_tokens("\n".join(lines[:motion_line])))
    pos = 0

    def err(msg: str, lineno: int | None = None) -> InputError:
        where = f"line {lineno}: " if lineno else ""
        return InputError(path, f"{where}{msg}")

    def take(expect: str | None = None) -> tuple[int, str]:
        nonlocal pos
        if pos >= len(toks):
            raise err(f"hierarchy ends early{f' (expected {expect!r})' if expect else ''}", motion_line)
        lineno, tok = toks[pos]
        pos += 1
        if expect is not None and tok.upper() != expect.upper():
            raise err(f"expected {expect!r}, found {tok!r}", lineno)
        return lineno, tok

    def number(lineno_hint: int) -> float:
        lineno, tok = take()
        try:
            v = float(tok)
        except ValueError:
            raise err(f"expected a number, found {tok!r}", lineno) from None
        if not np.isfinite(v):
            raise err(f"non-finite number {tok!r}", lineno)
        return v

    names: list[str] = []
    parents: list[int] = []
    offsets: list[np.ndarray] = []
    channels: list[list[str]] = []
    end_sites: list[tuple[int, np.ndarray]] = []

    take("HIERARCHY")

    def parse_joint(parent: int, lineno: int, name: str) -> None:
        if name in names:
            raise err(f"joint name {name!r} used twice", lineno)
        idx = len(names)
        names.append(name)
        parents.append(parent)
        offsets.append(np.zeros(3))
        channels.append([])
        take("{")
        seen_offset = False
        while True:
            ln, tok = take()
            key = tok.upper()
            if key == "OFFSET":
                offsets[idx] = np.array([number(ln) for _ in range(3)])
                seen_offset = True
            elif key == "CHANNELS":
                ln2, n_tok = take()
                try:
                    n = int(n_tok)
                except ValueError:
                    raise err(f"expected a channel count, found {n_tok!r}", ln2) from None
                if not 0 <= n <= 6:
                    raise err(f"joint {name!r} has {n} channels (at most 6)", ln2)
                for _ in range(n):
                    ln3, ch = take()
                    if ch.lower() not in _ROT and ch.lower() not in _POS:
                        raise err(f"unknown channel {ch!r} on joint {name!r}", ln3)
                    channels[idx].append(ch)
            elif key == "JOINT":
                ln2, child = take()
                parse_joint(idx, ln2, child)
            elif key == "END":
                take("Site")
                take("{")
                ln2, _ = take("OFFSET")
                end_sites.append((idx, np.array([number(ln2) for _ in range(3)])))
                take("}")
            elif key == "}":
                break
            else:
                raise err(f"unexpected {tok!r} in joint {name!r}", ln)
        if not seen_offset:
            raise err(f"joint {name!r} has no OFFSET", lineno)

    n_roots = 0
    while pos < len(toks):
        ln, tok = take()
        if tok.upper() != "ROOT":
            raise err(f"expected 'ROOT', found {tok!r}", ln)
        ln2, name = take()
        parse_joint(-1, ln2, name)
        n_roots += 1
    if n_roots == 0:
        raise err("no ROOT joint", motion_line)

    # MOTION section.
    body = [(i + 1, line.strip()) for i, line in enumerate(lines[motion_line + 1 :], start=motion_line + 1)]
    body = [(n, line) for n, line in body if line]
    if len(body) < 2:
        raise err("MOTION section lacks 'Frames:' and 'Frame Time:'", motion_line + 1)
    m = re.fullmatch(r"Frames:\s*(\d+)", body[0][1], flags=re.IGNORECASE)
    if not m:
        raise err(f"expected 'Frames: N', found {body[0][1][:40]!r}", body[0][0])
    n_frames = int(m.group(1))
    m = re.fullmatch(r"Frame\s+Time:\s*(\S+)", body[1][1], flags=re.IGNORECASE)
    try:
        frame_time = float(m.group(1)) if m else float("nan")
    except ValueError:
        frame_time = float("nan")
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise err(f"expected a positive 'Frame Time:', found {body[1][1][:40]!r}", body[1][0])
    n_ch = sum(len(c) for c in channels)
    rows = body[2:]
    if len(rows) != n_frames:
        raise err(f"'Frames: {n_frames}' but {len(rows)} frame lines follow", body[0][0])
    motion = np.zeros((n_frames, n_ch))
    for f, (ln, line) in enumerate(rows):
        parts = line.split()
        if len(parts) != n_ch:
            raise err(f"frame {f} has {len(parts)} values, the hierarchy has {n_ch} channels", ln)
        try:
            motion[f] = [float(x) for x in parts]
        except ValueError:
            raise err(f"frame {f} holds a non-number", ln) from None
    if not np.isfinite(motion).all():
        bad = int(np.argwhere(~np.isfinite(motion))[0, 0])
        raise err(f"frame {bad} holds a non-finite value", rows[bad][0])
    if n_frames == 0:
        raise err("the file has no frames", body[0][0])
    return BvhClip(names, np.array(parents), np.stack(offsets), channels, motion, frame_time, end_sites, str(path))


def resolve_units(clip: BvhClip, units: str) -> float:
    """Metres per BVH unit; ``"auto"`` is cm when the rest skeleton spans > 5 units, else m."""
    from pets_usd.core.axes import unit_scale

    if units == "auto":
        pts = np.concatenate([clip.rest_world_positions(), clip.end_site_world_positions(
            clip.joint_world_transforms(clip.rest_local_transforms())[None])[0]])
        span = float(np.ptp(pts, axis=0).max()) if len(pts) > 1 else 0.0
        return 0.01 if span > 5.0 else 1.0
    return unit_scale(units)


def joint_tokens(clip: BvhClip) -> list[str]:
    """USD joint tokens (path-like, parents first) from BVH names made valid identifiers."""
    from pets_usd.ingest.meshes import usd_identifier

    taken: set[str] = set()
    leaf = [usd_identifier(n, taken) for n in clip.names]
    tokens: list[str] = []
    for ji, p in enumerate(clip.parents):
        tokens.append(leaf[ji] if p < 0 else f"{tokens[p]}/{leaf[ji]}")
    return tokens


def write_bvh_skeleton(clip: BvhClip, path: str | os.PathLike, up: str = "y", units: str = "auto",
                       prim_name: str = "Mocap", force: bool = False) -> Path:
    """Write the BVH's own skeleton and animation as a UsdSkel layer.

    The layer keeps the file's numbers: ``upAxis`` from ``up`` and ``metersPerUnit`` from
    ``units``. ``/<prim_name>`` is a SkelRoot holding ``Skel`` (Skeleton with bind and rest
    transforms) and ``Skel/Anim`` (SkelAnimation, every joint's translations, rotations
    and scales sampled at every frame, time codes 0..T-1 at the file's frame rate).

    Example:
        >>> write_bvh_skeleton(parse_bvh("walk.bvh"), "walk.usda", units="cm")   # doctest: +SKIP
    """
    from pxr import Kind, Sdf, Usd, UsdSkel, Vt

    from pets_usd.core.geometry.rotations import matrix_to_quaternion
    from pets_usd.core.io import check_writable
    from pets_usd.usd.animation import set_time_samples
    from pets_usd.usd.stage import StageFrame, new_stage, save_stage, set_stage_metadata

    check_writable(path, force)
    mpu = resolve_units(clip, units)
    frame = StageFrame(up.upper(), mpu)
    stage = new_stage()
    root = UsdSkel.Root.Define(stage, f"/{prim_name}")
    Usd.ModelAPI(root.GetPrim()).SetKind(Kind.Tokens.component)
    skel = UsdSkel.Skeleton.Define(stage, f"/{prim_name}/Skel")
    anim = UsdSkel.Animation.Define(stage, f"/{prim_name}/Skel/Anim")
    tokens = joint_tokens(clip)
    skel.CreateJointsAttr(tokens)
    skel.CreateJointNamesAttr(list(clip.names))
    rest_local = clip.rest_local_transforms()
    rest_world = clip.joint_world_transforms(rest_local)
    skel.CreateRestTransformsAttr(Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(np.swapaxes(rest_local, -1, -2))))
    skel.CreateBindTransformsAttr(Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(np.swapaxes(rest_world, -1, -2))))
    anim.CreateJointsAttr(tokens)
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets([anim.GetPath()])
    UsdSkel.BindingAPI.Apply(root.GetPrim()).CreateSkeletonRel().SetTargets([skel.GetPath()])

    local = clip.local_transforms()  # [T, J, 4, 4]
    quats = matrix_to_quaternion(local[..., :3, :3]).astype(np.float32)[..., [1, 2, 3, 0]]  # Vt layout x, y, z, w
    trans = np.ascontiguousarray(local[..., :3, 3].astype(np.float32))
    s_val = Vt.Vec3hArray.FromNumpy(np.ones((clip.num_joints, 3), dtype=np.float16))
    t_attr = anim.CreateTranslationsAttr()
    r_attr = anim.CreateRotationsAttr()
    s_attr = anim.CreateScalesAttr()
    layer = stage.GetRootLayer()
    times = np.arange(clip.num_frames, dtype=np.float64)
    with Sdf.ChangeBlock():
        set_time_samples(layer, t_attr.GetPath(), times, [Vt.Vec3fArray.FromNumpy(v) for v in trans])
        set_time_samples(layer, r_attr.GetPath(), times, [Vt.QuatfArray.FromNumpy(np.ascontiguousarray(q)) for q in quats])
        set_time_samples(layer, s_attr.GetPath(), times, [s_val] * clip.num_frames)
    set_stage_metadata(stage, frame, default_prim=f"/{prim_name}", fps=clip.fps, start=0,
                       end=max(clip.num_frames - 1, 0), comment=f"Imported from {Path(clip.path).name} by pets-usd")
    return save_stage(stage, path, force)


# --------------------------------------------------------------------------- retargeting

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
    from pets_usd.core.geometry.rotations import matrix_to_axis_angle, yaw_matrix
    from pets_usd.core.axes import up_axis_matrix
    from pets_usd.core.motion import Motion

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


def import_bvh(path: str | os.PathLike, out: str | os.PathLike, up: str = "y", units: str = "auto",
               retarget_to: str | os.PathLike | None = None, joint_map: str | os.PathLike | None = None,
               force: bool = False) -> tuple[Path, dict[str, str] | None]:
    """Import a BVH file (``pets-usd import bvh``).

    Without ``retarget_to`` the BVH's own skeleton and animation are written
    (:func:`write_bvh_skeleton`). With it, the motion drives the cat asset's quad
    skeleton (:func:`retarget_to_quad`) and ``out`` is an animation layer of overs onto
    that asset's SkelRoot.

    Returns:
        (the written layer, the joint map used or None).

    Example:
        >>> import_bvh("dog_walk.bvh", "walk.usda", retarget_to="cat.usda")   # doctest: +SKIP
    """
    from pets_usd.core.io import check_writable

    check_choice("up", up, StageUpAxis)
    check_choice("units", units, BvhUnits)
    check_writable(out, force)
    clip = parse_bvh(path)
    if retarget_to is None:
        if joint_map is not None:
            raise InputError(joint_map, "a joint map needs a cat asset to retarget to")
        return write_bvh_skeleton(clip, out, up=up, units=units, force=force), None
    from pets_usd.usd.animation import write_animation
    from pets_usd.usd.asset import open_stage, read_cat_asset
    from pets_usd.usd.schema import Provenance

    stage = open_stage(retarget_to)
    template = read_cat_asset(stage)
    skeleton = template.skeleton
    names = list(skeleton.names)
    jmap = load_joint_map(joint_map, clip, names) if joint_map is not None else None
    if jmap is None:
        jmap = default_joint_map(clip, names)
        needed = [k for k in ("root", "L_hip", "L_knee", "R_hip", "R_knee") if k not in jmap]
        if needed:
            raise InputError(path, "the default joint map found no BVH joint for " + ", ".join(needed)
                             + " (give an explicit joint map)")
    motion, jmap = retarget_to_quad(clip, skeleton, RetargetConfig(up=up, units=units, joint_map=jmap))
    root_prim = stage.GetDefaultPrim()
    prim_name = root_prim.GetName() if root_prim else "Cat"
    prov = Provenance(model_id="bvh-retarget", source=Path(path).name)
    return write_animation(motion, out, skeleton, provenance=prov, force=force, prim_name=prim_name), jmap
