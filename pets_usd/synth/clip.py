"""One procedural clip: a cat doing a mix of behaviours in a room, checked with the skinned mesh.

Behaviours are appended one by one (:func:`~pets_usd.synth.planner.choose_and_build`);
after each, the new frames are solved (leg IK), skinned with DQS on a probe of the
template's vertices and checked: stance paws within ``ClipConfig.contact_tol`` of their
surface, no vertex deeper than ``ClipConfig.penetration_tol`` inside a box of the room.
A behaviour that fails is rolled back and another is drawn.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from pets_usd.core.motion import JUMP_BEHAVIOURS, Motion
from pets_usd.synth.behaviours import CatRig, ClipBuilder, Keys
from pets_usd.synth.checks import make_probe, penetration_depth, skin, sole_heights
from pets_usd.synth.planner import PlannerConfig, RoomPlanner, choose_and_build


@dataclass(frozen=True)
class ClipConfig:
    """Clip length and physical tolerances.

    Args:
        fps: frames per second (1 to 240).
        seconds: range of clip durations, (shortest, longest) with 0 < shortest <= longest <= 120; a
            clip whose last behaviour ends in a jump runs on to the landing (:func:`_cut`).
        floor_start: probability that a clip starts on the floor.
        contact_tol: metres a stance paw may be off its surface (checked on the probe).
        penetration_tol: metres any probed vertex may reach into furniture, walls or floor.
        probe_stride: every n-th template vertex is checked.
        paw_stride: every n-th paw vertex is checked (the lowest sole vertices always are).
        planner: behaviour weights and durations.
    """

    fps: float = 30.0
    seconds: tuple[float, float] = (6.0, 10.0)
    floor_start: float = 0.6
    contact_tol: float = 0.008
    penetration_tol: float = 0.008
    probe_stride: int = 12
    paw_stride: int = 3
    planner: PlannerConfig = PlannerConfig()

    def __post_init__(self) -> None:
        from pets_usd.core.config import check_range
        from pets_usd.core.errors import ConfigError

        check_range("fps", self.fps, 1, 240)
        lo, hi = self.seconds
        if not 0 < lo <= hi <= 120:
            raise ConfigError("seconds", f"{lo:g}..{hi:g}", "0 < shortest <= longest <= 120")


@dataclass
class Clip:
    """A generated clip: the motion (with labels), its body keys, and per-frame support heights."""

    motion: Motion
    keys: Keys
    surfaces: list[str]


def _check(template, rig, probe, keys: Keys, room, config: ClipConfig, fps: float) -> bool:
    b = ClipBuilder.__new__(ClipBuilder)
    b.rig, b.fps = rig, fps
    motion = ClipBuilder.to_motion(b, keys)
    verts = skin(template, motion, probe)
    soles = sole_heights(verts, probe)
    mask = keys.contact & np.isfinite(keys.support)[:, None]
    if mask.any() and np.abs(soles - keys.support[:, None])[mask].max() > config.contact_tol:
        return False
    return bool(penetration_depth(verts, room.boxes()).max() <= config.penetration_tol)


def make_clip(room, template, rng: np.random.Generator, config: ClipConfig = ClipConfig(),
              planner: RoomPlanner | None = None, rig: CatRig | None = None) -> Clip:
    """Generate one checked clip of the template cat in ``room``.

    Example:
        >>> import numpy as np
        >>> from pets_usd.core.species.template import default_cat
        >>> from pets_usd.synth.rooms import generate_room
        >>> clip = make_clip(generate_room(np.random.default_rng(0)), default_cat(), np.random.default_rng(1))
        >>> 180 <= clip.motion.num_frames <= 300
        True
    """
    planner = planner or RoomPlanner(room, scale=template.skeleton.body_scale)
    rig = rig or CatRig(template.skeleton, template)
    probe = make_probe(template, rig.legs, config.probe_stride, config.paw_stride)
    n_target = int(round(rng.uniform(*config.seconds) * config.fps))
    start = None
    names = [s.name for s in room.surfaces if s.name != "floor" and s.area > 0.12]
    surface = room.floor
    if names and rng.random() > config.floor_start:
        chosen = names[int(rng.integers(len(names)))]  # surfaces may lie one above another (shelf levels)
        start = planner.random_pose(rng, chosen)
        surface = room.surface(chosen)
    if start is None:
        start = planner.random_pose(rng, "floor")
        surface = room.floor
    if start is None:
        raise RuntimeError("no free spot for the cat in this room")
    b = ClipBuilder(rig, rng, surface, start[0], start[1], config.fps)
    failures = 0
    while b.num_frames < n_target and failures < 40:
        snap_segments, snap_state = len(b.segments), copy.deepcopy(b.state)
        banned: list[str] = []
        while True:
            pick = choose_and_build(b, planner, rng, config.planner, n_target - b.num_frames, banned)
            new = Keys.concat(b.segments[snap_segments:])
            if _check(template, rig, probe, new, room, config, config.fps):
                break
            failures += 1
            b.segments = b.segments[:snap_segments]
            b.state = copy.deepcopy(snap_state)
            banned.append(pick)
            if len(banned) > 8 or failures >= 40:
                b.idle(0.5)
                break
    keys = b.keys()
    n = _cut(keys.labels, n_target, int(config.seconds[0] * config.fps))
    keys = _slice_keys(keys, n)
    motion = b.to_motion(keys)
    surfaces = _surface_names(room, keys)
    return Clip(motion, keys, surfaces)


def _cut(labels: list[str], n_target: int, n_min: int) -> int:
    """Clip length near ``n_target`` that does not cut a jump.

    The behaviour that crosses ``n_target`` runs on: when it holds a jump (an approach walk and
    the jump, which the target would almost always cut away), the clip ends one settled frame after
    its landing; otherwise a jump in progress at the target is dropped (end before it) when what
    is left is long enough, else finished.

    Example:
        >>> _cut(["walk"] * 10 + ["jump_up"] * 5 + ["idle"] * 3, 8, 4)
        16
        >>> _cut(["walk"] * 10 + ["jump_up"] * 5 + ["idle"] * 3, 12, 4)
        10
        >>> _cut(["walk"] * 20, 8, 4)
        8
    """
    n = min(len(labels), n_target)
    if n == len(labels):
        return n
    later = [i for i in range(n, len(labels)) if labels[i] in JUMP_BEHAVIOURS]
    if later and labels[n - 1] not in JUMP_BEHAVIOURS:  # the last behaviour ends in a jump: keep it
        return min(later[-1] + 2, len(labels))
    if labels[n - 1] not in JUMP_BEHAVIOURS or labels[n] != labels[n - 1]:
        return n
    start = n - 1
    while start > 0 and labels[start - 1] == labels[n - 1]:
        start -= 1
    if start >= n_min:
        return start
    end = n
    while end < len(labels) and labels[end] == labels[n - 1]:
        end += 1
    return min(end + 1, len(labels))  # one settled frame after the landing


def _slice_keys(k: Keys, n: int) -> Keys:
    fields = {f: getattr(k, f)[:n] for f in ("xz", "yaw", "height", "dy", "pitch", "pivot_z", "spine", "feet",
                                               "paw_rot", "contact", "support")}
    return Keys(labels=k.labels[:n], **fields)


def _surface_names(room, k: Keys) -> list[str]:
    out = []
    for xz, h in zip(k.xz, k.support):
        name = ""
        if np.isfinite(h):
            for s in room.surfaces:
                if abs(s.height - h) < 1e-6 and s.contains(xz, margin=-0.3):
                    name = s.name
                    break
        out.append(name)
    return out
