"""BVH motion capture: parser, forward kinematics, a generic UsdSkel writer, the import.

Retargeting onto the quad skeleton lives in :mod:`pets_usd.ingest.bvh_retarget` (the joint map
and the rotation transfer); its names are re-exported here.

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
    A two-joint file whose spine turns 90 degrees about Z in its second frame:

    >>> import pathlib, tempfile
    >>> bvh = pathlib.Path(tempfile.mkdtemp()) / "bend.bvh"
    >>> _ = bvh.write_text("\\n".join([
    ...     "HIERARCHY", "ROOT Hips", "{", "OFFSET 0 0 0",
    ...     "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
    ...     "JOINT Spine", "{", "OFFSET 0 10 0", "CHANNELS 3 Zrotation Xrotation Yrotation",
    ...     "End Site", "{", "OFFSET 0 10 0", "}", "}", "}",
    ...     "MOTION", "Frames: 2", "Frame Time: 0.04", "0 0 0 0 0 0 0 0 0", "0 0 0 0 0 0 90 0 0"]))
    >>> clip = parse_bvh(bvh)
    >>> clip.names, clip.num_frames, clip.fps
    (['Hips', 'Spine'], 2, 25.0)
    >>> world = clip.joint_world_transforms()
    >>> world.shape
    (2, 2, 4, 4)
    >>> clip.end_site_world_positions(world)[1].round(6).tolist()   # the tip swung from +Y to -X
    [[-10.0, 10.0, 0.0]]
    >>> layer = write_bvh_skeleton(clip, bvh.with_suffix(".usda"), units="cm")
    >>> from pets_usd.usd.validate import validate_layer
    >>> validate_layer(layer)
    []
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pets_usd.core.config import StageUpAxis, check_choice
from pets_usd.core.errors import InputError
from pets_usd.ingest.bvh_retarget import (  # noqa: F401  (re-exported: the import path of the retargeting API)
    DEFAULT_MAP_CANDIDATES,
    BvhUnits,
    RetargetConfig,
    default_joint_map,
    load_joint_map,
    retarget_to_quad,
)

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

    Example: see the module's.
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
