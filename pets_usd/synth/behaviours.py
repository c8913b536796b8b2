"""Behaviour segments over the template cat: idle, walk, trot, turn, sit, lie, groom, jumps.

A :class:`ClipBuilder` holds the cat's state (ground pose, support surface, planted paws)
and appends one behaviour after another as per-frame *body keys*: the root pose, the
spine / head / tail articulation, the paw ground points and orientations and which paws
are in contact, and the behaviour label. :meth:`ClipBuilder.to_motion` then solves the legs
analytically (:mod:`pets_usd.core.kinematics.legs`) so stance paws sit exactly on their surface.

Conventions: ground pose = (x, z, yaw) on a surface of height h, yaw turning +Z towards +X;
body pitch > 0 lifts the nose. Speeds and accelerations are cat-like: walk 0.5-0.9 m/s,
trot 1.1-1.8 m/s, accelerations about 2 m/s^2 outside jumps; jumps are ballistic (g = 9.81)
with a take-off push and a landing absorb.

Kept as one module (about 530 lines) on purpose: every behaviour is a method of
:class:`ClipBuilder` that reads and advances the same state (ground pose, support surface,
planted paws) through its private key builders; split, one state machine would be scattered.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pets_usd.core.geometry.rotations import axis_angle_to_matrix, wrap_angle, yaw_matrix
from pets_usd.synth.gait import TURN, WALK, Gait, ground_to_world, smootherstep, step_feet  # WALK: doctest
from pets_usd.core.kinematics.legs import LIE_LOWERING, STAND_CROUCH, leg_chains, solve_legs
from pets_usd.core.physics import GRAVITY as G

WALK_TWIST = 1.3  # radians a cat turns into a path while setting off (more: it turns in place first)
SIT_TAIL_LIFT = 0.2  # radians the tail is raised above the body line when sitting
LIE_DOWN_S = 0.8  # seconds a lie takes to lower the body onto the surface
LIE_UP_S = 0.7  # seconds it takes to get up again
SIT_DOWN_S = 0.6  # seconds a sit takes to lower the rear and pitch the body up
SIT_UP_S = 0.5  # seconds it takes to stand up again


def _smooth(s):
    """Ease 0 -> 1 on [0, 1] with zero slope and curvature at the ends (C2 joins between behaviours)."""
    return smootherstep(s)


def quintic(p0, v0, a0, p1, v1, a1, duration: float, t: np.ndarray) -> np.ndarray:
    """The quintic polynomial with position, velocity and acceleration ``(p0, v0, a0)`` at t = 0 and
    ``(p1, v1, a1)`` at ``duration``, evaluated at ``t`` (the C2 blend of two motions)."""
    T = float(duration)
    t = np.asarray(t, dtype=np.float64)
    c0, c1, c2 = p0, v0, a0 / 2
    d = p1 - (c0 + c1 * T + c2 * T**2)
    dv = v1 - (c1 + 2 * c2 * T)
    da = a1 - 2 * c2
    c3 = (10 * d - 4 * dv * T + 0.5 * da * T**2) / T**3
    c4 = (-15 * d + 7 * dv * T - da * T**2) / T**4
    c5 = (6 * d - 3 * dv * T + 0.5 * da * T**2) / T**5
    return c0 + t * (c1 + t * (c2 + t * (c3 + t * (c4 + t * c5))))


def _rot_x(angle):
    a = np.asarray(angle, dtype=np.float64)
    return axis_angle_to_matrix(np.stack([a, np.zeros_like(a), np.zeros_like(a)], -1))


@dataclass
class CatRig:
    """What behaviours need to know about the template: skeleton, legs, home paw points.

    ``known_sit_pitch`` is the sit's pitch (radians) once :meth:`sit_pitch` has found it, or given where
    it was found on another skeleton's mesh (a pet whose motion is solved on the template's legs sits
    as its own mesh does).
    """

    skeleton: object
    template: object = None
    known_sit_pitch: float | None = None
    legs: tuple = field(init=False)
    home: np.ndarray = field(init=False)  # [4, 2] paw home points (x, z) in the ground frame
    joint: dict = field(init=False)

    def __post_init__(self) -> None:
        sk = self.skeleton
        self.legs = leg_chains(sk)
        rest = sk.rest_positions
        self.home = np.array([[rest[l.end, 0], rest[l.upper, 2] - 0.01] for l in self.legs])
        self.joint = {n: i for i, n in enumerate(sk.names)}

    @property
    def hip_z(self) -> float:
        return float(self.skeleton.rest_positions[self.joint["L_hip"], 2])

    @property
    def shoulder_z(self) -> float:
        return float(self.skeleton.rest_positions[self.joint["L_shoulder"], 2])

    def sit_pitch(self) -> float:
        """Body pitch (radians) of a sit about the shoulders that rests the rear on the surface.

        Found by bisection on the skinned template (spine, tail and thigh vertices); 0.42 rad
        without a template.
        """
        if self.known_sit_pitch is not None:
            return float(self.known_sit_pitch)
        if self.template is None:
            self.known_sit_pitch = 0.42
            return self.known_sit_pitch
        from pets_usd.core.kinematics.skinning import pose_points

        tpl = self.template
        dom = tpl.dominant_joint()
        legs_j = [j for leg in self.legs for j in (leg.middle, leg.end, leg.paw)] + [self.legs[0].upper, self.legs[1].upper]
        ids = np.flatnonzero(~np.isin(dom, legs_j))[::3]
        home = np.c_[self.home[:, 0], np.zeros(4), self.home[:, 1]][None]

        def lowest(th: float) -> float:
            spine = np.zeros((1, self.skeleton.num_joints, 3))
            spine[0, self.joint["tail1"], 0] = th - SIT_TAIL_LIFT
            k = Keys(np.zeros((1, 2)), np.zeros(1), np.zeros(1), np.array([-STAND_CROUCH]), np.array([th]),
                     np.array([self.shoulder_z]), spine, home, np.eye(3)[None, None].repeat(4, 1),
                     np.ones((1, 4), bool), np.zeros(1), ["sit"])
            root = body_roots(k)
            so3 = solve_legs(self.skeleton, self.legs, root, spine, k.feet, k.paw_rot)
            pts = pose_points(self.skeleton, tpl.points[ids], tpl.joint_indices[ids], tpl.joint_weights[ids], so3, root)
            return float(pts[..., 1].min())

        lo, hi = 0.1, 0.8
        for _ in range(12):
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if lowest(mid) > 0.012 else (lo, mid)
        self.known_sit_pitch = lo
        return lo


@dataclass
class Keys:
    """Per-frame body keys of a segment (N frames)."""

    xz: np.ndarray  # [N, 2] ground position
    yaw: np.ndarray  # [N]
    height: np.ndarray  # [N] root height (support height, or the flight arc)
    dy: np.ndarray  # [N] body lowering (negative) relative to the rest stance
    pitch: np.ndarray  # [N] radians, nose up
    pivot_z: np.ndarray  # [N] z (cat frame) of the pitch pivot
    spine: np.ndarray  # [N, J, 3] articulation of the spine, head and tail
    feet: np.ndarray  # [N, 4, 3] paw ground points (world)
    paw_rot: np.ndarray  # [N, 4, 3, 3] paw orientations (world)
    contact: np.ndarray  # [N, 4] bool
    support: np.ndarray  # [N] support height under the paws in contact (nan in flight)
    labels: list[str]

    @staticmethod
    def concat(keys: list["Keys"]) -> "Keys":
        out = {}
        for name in ("xz", "yaw", "height", "dy", "pitch", "pivot_z", "spine", "feet", "paw_rot", "contact", "support"):
            out[name] = np.concatenate([getattr(k, name) for k in keys])
        return Keys(labels=[lab for k in keys for lab in k.labels], **out)

    def __len__(self) -> int:
        return len(self.yaw)


@dataclass
class CatState:
    """Where the cat is at the end of what has been built so far."""

    xz: np.ndarray
    yaw: float
    surface: object  # synth.furniture.Surface
    feet: np.ndarray  # [4, 3]


class ClipBuilder:
    """Append behaviours to a clip and turn it into a :class:`~pets_usd.core.motion.Motion`.

    Example:
        >>> import numpy as np
        >>> from pets_usd.core.species.quad import quad_skeleton
        >>> from pets_usd.synth.furniture import Surface
        >>> floor = Surface("floor", 0.0, (-2, -2), (2, 2), "floor")
        >>> b = ClipBuilder(CatRig(quad_skeleton()), np.random.default_rng(0), floor, np.zeros(2), 0.0)
        >>> b.idle(1.0); b.walk_path(np.array([[0, 0], [0, 1.0]]), WALK, 0.7)
        >>> m = b.to_motion(); m.labels[0], m.labels[-1], m.num_frames > 30
        ('idle', 'walk', True)
    """

    def __init__(self, rig: CatRig, rng: np.random.Generator, surface, xz, yaw: float, fps: float = 30.0):
        self.rig = rig
        self.rng = rng
        self.fps = fps
        self.segments: list[Keys] = []
        feet = self._home_world(np.asarray(xz, dtype=np.float64)[None], np.array([yaw]), surface.height)[0]
        self.state = CatState(np.asarray(xz, dtype=np.float64), float(yaw), surface, feet)
        self._tail_phase = rng.uniform(0, 2 * np.pi)

    # ----------------------------------------------------------------- helpers
    @property
    def num_frames(self) -> int:
        return sum(len(s) for s in self.segments)

    def _home_world(self, xz, yaw, h) -> np.ndarray:
        w = ground_to_world(xz, yaw, self.rig.home)  # [N, 4, 2]
        return np.stack([w[..., 0], np.full(w.shape[:2], h), w[..., 1]], -1)

    def _frames(self, seconds: float) -> int:
        return max(2, int(round(seconds * self.fps)))

    def _spine(self, n: int, label: str, head_yaw=None, head_pitch=None, tail_up: float = 0.6, bend=None) -> np.ndarray:
        """Spine/head/tail articulation [n, J, 3]: tail carried up with a slow sway, head motion."""
        j = self.rig.joint
        so3 = np.zeros((n, self.rig.skeleton.num_joints, 3))
        t = (np.arange(n) + self.num_frames) / self.fps
        sway = 0.15 * np.sin(2 * np.pi * 0.6 * t + self._tail_phase)
        # tail: lift at its base (negative x-rotation lifts a tail pointing -Z), curl and sway down the chain
        so3[:, j["tail1"], 0] = -tail_up
        for k, name in enumerate(("tail2", "tail3", "tail4", "tail5")):
            so3[:, j[name], 0] = 0.12 * tail_up * (k + 1) / 2
            so3[:, j[name], 1] = sway * (0.4 + 0.2 * k)
        if bend is not None:  # lateral spine bend (turning), split over the spine joints
            for name in ("spine1", "spine2", "spine3"):
                so3[:, j[name], 1] = bend / 3
        if head_yaw is not None:
            so3[:, j["spine4"], 1] = head_yaw
        if head_pitch is not None:
            so3[:, j["spine4"], 0] = head_pitch
        return so3

    def _append(self, keys: Keys) -> None:
        self.segments.append(keys)
        self.state.xz = keys.xz[-1].copy()
        self.state.yaw = float(keys.yaw[-1])
        self.state.feet = keys.feet[-1].copy()

    def _static(self, n, label, dy, pitch=None, pivot=None, spine=None, feet=None, contact=None, paw_rot=None) -> Keys:
        st = self.state
        h = st.surface.height
        feet = np.repeat(st.feet[None], n, 0) if feet is None else feet
        return Keys(
            xz=np.repeat(st.xz[None], n, 0),
            yaw=np.full(n, st.yaw),
            height=np.full(n, h),
            dy=np.broadcast_to(dy, (n,)).astype(np.float64),
            pitch=np.zeros(n) if pitch is None else pitch,
            pivot_z=np.full(n, self.rig.hip_z) if pivot is None else pivot,
            spine=self._spine(n, label) if spine is None else spine,
            feet=feet,
            paw_rot=np.repeat(yaw_matrix(np.full((n, 1), st.yaw)), 4, 1) if paw_rot is None else paw_rot,
            contact=np.ones((n, 4), dtype=bool) if contact is None else contact,
            support=np.full(n, h),
            labels=[label] * n,
        )

    # ----------------------------------------------------------------- behaviours
    def idle(self, seconds: float) -> None:
        """Stand, breathe, look around."""
        n = self._frames(seconds)
        t = np.arange(n) / self.fps
        look = self.rng.uniform(-0.6, 0.6)
        head_yaw = look * _smooth(t / 0.8) * (1 - _smooth((t - seconds + 0.8) / 0.8))
        dy = -STAND_CROUCH + 0.004 * np.sin(2 * np.pi * 0.4 * t)
        spine = self._spine(n, "idle", head_yaw=head_yaw, tail_up=0.4)
        self._append(self._static(n, "idle", dy, spine=spine))

    def turn(self, target_yaw: float, rate: float = 3.0, wrap: bool = True) -> None:
        """Turn in place to ``target_yaw`` stepping around (label ``turn``), the shorter way unless not ``wrap``."""
        st = self.state
        delta = wrap_angle(target_yaw - st.yaw) if wrap else target_yaw - st.yaw
        seconds = max(0.6, abs(delta) / rate * 1.5)
        n = self._frames(seconds)
        s = _smooth(np.linspace(0, 1, n))
        yaw = st.yaw + delta * s
        xz = np.repeat(st.xz[None], n, 0)
        self._locomote(xz, yaw, TURN, "turn", bend=0.25 * np.sign(delta) * np.sin(np.pi * s))

    def walk_path(self, path: np.ndarray, gait: Gait, speed: float, accel: float = 2.0, turn_dir: int = 0,
                  end_creep: bool = True) -> None:
        """Follow a polyline ``path`` [P, 2] on the current surface at up to ``speed`` m/s.

        A heading more than ``WALK_TWIST`` off the path's start is first fixed by turning in place,
        the shorter way round, or anticlockwise / clockwise when ``turn_dir`` is +1 / -1.

        ``end_creep`` (the corpus's profile, which the shipped checkpoint learned): the bends' window
        minimum also takes in the set-off and stopping ramps, which spreads their 0.02 m/s end speed
        over 0.15 m: a walk creeps its first and its last 0.1 m for 2.1 s each, and one shorter than
        0.3 m never gets faster than 0.02 m/s. False: the ramps alone, of constant acceleration
        ``accel`` / 2 (a 0.7 m/s walk is at speed 0.25 m after setting off, 0.7 s).
        """
        path = np.asarray(path, dtype=np.float64)
        seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
        arc = np.r_[0.0, np.cumsum(seg)]
        length = arc[-1]
        if length < 1e-3:
            return
        # speed along the path: ramps of constant acceleration, slower where the path bends
        # (lateral acceleration at most `accel`), smoothed, then integrated into time
        ds = 0.01
        grid = np.linspace(0, length, max(3, int(np.ceil(length / ds)) + 1))
        px, pz = np.interp(grid, arc, path[:, 0]), np.interp(grid, arc, path[:, 1])
        heading = np.unwrap(np.arctan2(np.gradient(px), np.gradient(pz)))
        kappa = np.abs(np.gradient(heading, grid))
        kappa = np.convolve(kappa, np.ones(5) / 5, mode="same")
        ramps = np.minimum(np.sqrt(accel * grid), np.sqrt(accel * (length - grid))) + 0.02
        limits = [np.full_like(grid, speed), np.sqrt(accel / np.maximum(kappa, 1e-6))]
        v = np.minimum.reduce(limits + [ramps] if end_creep else limits)
        k = max(1, int(0.15 / ds))
        # the window's minimum first, so the smoothed speed never exceeds a limit (sharp bends)
        v = np.lib.stride_tricks.sliding_window_view(np.pad(v, k, mode="edge"), 2 * k + 1).min(-1)
        v = np.convolve(np.pad(v, k, mode="edge"), np.ones(2 * k + 1) / (2 * k + 1), mode="valid")
        v = np.maximum(np.minimum(v, ramps), 0.02)
        tt = np.r_[0.0, np.cumsum(np.diff(grid) / (0.5 * (v[1:] + v[:-1])))]
        n = max(3, int(np.ceil(tt[-1] * self.fps)) + 1)
        s = np.interp(np.linspace(0, tt[-1], n), tt, grid)
        xz = np.stack([np.interp(s, arc, path[:, 0]), np.interp(s, arc, path[:, 1])], -1)
        # heading: tangent of the path a little ahead, unwrapped and smoothed
        ahead = np.clip(s + 0.08, 0, length)
        behind = np.clip(s - 0.08, 0, length)
        d = np.stack([np.interp(ahead, arc, path[:, 0]) - np.interp(behind, arc, path[:, 0]),
                      np.interp(ahead, arc, path[:, 1]) - np.interp(behind, arc, path[:, 1])], -1)
        yaw = np.unwrap(np.arctan2(d[:, 0], d[:, 1]))
        delta = wrap_angle(yaw[0] - self.state.yaw)
        if abs(delta) > WALK_TWIST:  # a sharp change of direction: turn in place first
            if turn_dir and np.sign(delta) != turn_dir:
                delta += turn_dir * 2 * np.pi
            self.turn(self.state.yaw + delta, wrap=False)
            delta = 0.0
        # otherwise turn into the path while setting off, over its first 0.5 m
        yaw = yaw - yaw[0] + self.state.yaw + delta * _smooth(s / 0.5)
        yaw_rate = np.gradient(yaw) * self.fps
        self._locomote(xz, yaw, gait, gait.name, bend=np.clip(0.15 * yaw_rate, -0.3, 0.3))

    def _locomote(self, xz, yaw, gait: Gait, label: str, bend=None) -> None:
        st = self.state
        n = len(xz)
        h = st.surface.height
        feet, contact, phase = step_feet(xz, yaw, h, self.rig.home, st.feet, gait)
        ramp = np.minimum(_smooth(np.arange(n) / (0.25 * self.fps)), _smooth((n - 1 - np.arange(n)) / (0.25 * self.fps)))
        dy = -STAND_CROUCH - (gait.crouch - STAND_CROUCH) * ramp
        bob = 0.002 if gait.name == "turn" else 0.003
        dy = dy + bob * ramp * np.cos(4 * np.pi * phase)  # body bob, twice per cycle
        head_pitch = 0.05 * ramp * np.sin(4 * np.pi * phase)
        spine = self._spine(n, label, head_pitch=head_pitch, tail_up=1.1 if gait is TURN else 0.7, bend=bend)
        paw_rot = np.repeat(yaw_matrix(yaw)[:, None], 4, 1)
        keys = Keys(xz, yaw, np.full(n, h), dy, np.zeros(n), np.full(n, self.rig.hip_z), spine, feet, paw_rot,
                    contact, np.full(n, h), [label] * n)
        self._append(keys)

    def sit(self, seconds: float, groom: bool = False) -> None:
        """Sit down (rear lowered, body pitched up), hold, stand up. ``groom`` licks a raised forepaw."""
        n_in, n_out = self._frames(SIT_DOWN_S), self._frames(SIT_UP_S)
        n_hold = self._frames(seconds)
        n = n_in + n_hold + n_out
        i = np.arange(n)
        w = np.minimum(_smooth(i / n_in), _smooth((n - 1 - i) / n_out))
        full = self.rig.sit_pitch()
        pitch = full * w
        dy = np.full(n, -STAND_CROUCH)
        label = "groom" if groom else "sit"
        spine = self._spine(n, label, head_pitch=-0.2 * w if not groom else 0.25 * w, tail_up=0.4 * (1 - w))
        spine[:, self.rig.joint["tail1"], 0] += (full - SIT_TAIL_LIFT) * w
        feet = np.repeat(self.state.feet[None], n, 0)
        contact = np.ones((n, 4), dtype=bool)
        paw_rot = np.repeat(yaw_matrix(np.full((n, 1), self.state.yaw)), 4, 1)
        if groom:
            # raise the left forepaw towards the mouth during the hold, licking rhythmically
            j = self.rig.joint
            hold = (i >= n_in) & (i < n_in + n_hold)
            k = np.clip((i - n_in) / max(n_hold, 1), 0, 1)
            lift = _smooth(np.minimum(k * 6, (1 - k) * 6))
            lick = 0.5 + 0.5 * np.sin(2 * np.pi * 2.5 * (i - n_in) / self.fps)
            up = np.array([0.0, 0.14, 0.07])
            fwd = yaw_matrix(np.array(self.state.yaw))
            feet[:, 0] = feet[:, 0] + (lift * (1 + 0.15 * lick))[:, None] * (fwd @ up)[None]
            contact[hold & (lift > 0.02), 0] = False
            spine[:, j["spine4"], 0] += 0.25 * lift * lick
            spine[:, j["spine4"], 1] += 0.35 * lift
        keys = self._static(n, label, dy, pitch=pitch, pivot=np.full(n, self.rig.shoulder_z), spine=spine, feet=feet,
                            contact=contact, paw_rot=paw_rot)
        keys.support = np.full(n, self.state.surface.height)
        self._append(keys)

    def lie(self, seconds: float) -> None:
        """Lie down in a loaf (body lowered onto the surface, legs folded), hold, get up."""
        n_in, n_out = self._frames(LIE_DOWN_S), self._frames(LIE_UP_S)
        n_hold = self._frames(seconds)
        n = n_in + n_hold + n_out
        i = np.arange(n)
        w = np.minimum(_smooth(i / n_in), _smooth((n - 1 - i) / n_out))
        dy = -STAND_CROUCH - LIE_LOWERING * w
        spine = self._spine(n, "lie", head_pitch=0.1 * w, tail_up=0.1)
        feet = np.repeat(self.state.feet[None], n, 0)
        self._append(self._static(n, "lie", dy, spine=spine, feet=feet))

    def jump(self, land_xz: np.ndarray, land_surface, label: str, turn_dir: int = 0) -> None:
        """Jump from the current pose to ``land_xz`` on ``land_surface``: crouch, push, ballistic arc, absorb.

        The cat first turns in place to face the landing point (the shorter way, or the way
        ``turn_dir`` gives).
        """
        face = np.asarray(land_xz, dtype=np.float64) - self.state.xz
        delta = wrap_angle(np.arctan2(face[0], face[1]) - self.state.yaw)
        if abs(delta) > JUMP_TWIST:
            if turn_dir and np.sign(delta) != turn_dir:
                delta += turn_dir * 2 * np.pi
            self.turn(self.state.yaw + delta, wrap=False)
            delta = 0.0
        st = self.state
        h0, h1 = st.surface.height, land_surface.height
        x0 = st.xz.copy()
        x1 = np.asarray(land_xz, dtype=np.float64)
        d = x1 - x0
        dist = float(np.linalg.norm(d))
        fwd = d / max(dist, 1e-9)
        arc = jump_arc(h0, h1, dist, self.fps)
        crouch, t, s, y = JUMP_CROUCH, arc["t"], arc["s"], arc["y"]
        t_push, t_fl, vh = arc["t_push"], arc["t_flight"], arc["vh"]
        n_c, n_r = self._frames(0.35), self._frames(0.35)
        n_air = len(t)
        flight = (t >= t_push) & (t < t_push + t_fl)
        vy = np.gradient(y, t)
        pitch_air = np.clip(0.4 * np.arctan2(vy, max(vh, 0.3)), -0.4, 0.45)  # body follows its velocity
        # crouch phase (paws planted), air phase, recovery phase
        i = np.arange(n_c)
        wc = _smooth(i / (n_c - 1))
        xz_c = np.repeat(x0[None], n_c, 0)
        xz_a = x0[None] + s[:, None] * fwd[None]
        land_origin = x0 + (s[-1]) * fwd
        n = n_c + n_air + n_r
        xz = np.concatenate([xz_c, xz_a, np.repeat(xz_a[-1:], n_r, 0)])
        # the body turns the last few degrees towards the landing point while it crouches and pushes
        twist = _smooth(np.arange(n) / max(n_c + int(np.searchsorted(t, t_push)), 1))
        yaw_all = st.yaw + delta * twist
        height = np.concatenate([np.full(n_c, h0), y, np.full(n_r, h1)])
        dy_c = -STAND_CROUCH - (crouch - STAND_CROUCH) * wc
        dy = np.concatenate([dy_c, np.zeros(n_air), -crouch + (crouch - STAND_CROUCH) * _smooth(np.arange(n_r) / (n_r - 1))])
        # in the air the vertical root motion is carried by `height`; dy = 0 there (crouch folded into y)
        pitch = np.concatenate([0.08 * wc, pitch_air, np.zeros(n_r)])
        k = 3  # smooth the pitch over +-3 frames so the body turns into and out of the arc
        pitch = np.convolve(np.pad(pitch, k, mode="edge"), np.ones(2 * k + 1) / (2 * k + 1), mode="valid")
        pitch *= np.minimum(_smooth(np.arange(n) / 3), _smooth((n - 1 - np.arange(n)) / 3))
        # paws
        feet = np.empty((n, 4, 3))
        contact = np.ones((n, 4), dtype=bool)
        feet[:n_c] = st.feet[None]
        land_feet = self._home_world(land_origin[None], np.array([st.yaw + delta]), h1)[0]
        take_feet = st.feet
        body_r = yaw_matrix(yaw_all[n_c:n_c + n_air])
        paw_rot = yaw_matrix(yaw_all)[:, None].repeat(4, 1)
        paw_rot[:n_c + int(np.searchsorted(t, t_push))] = yaw_matrix(np.array(st.yaw))  # planted paws keep theirs
        for k in range(n_air):
            tk = t[k]
            if tk < t_push:
                feet[n_c + k] = take_feet
                continue
            if tk >= t_push + t_fl:
                feet[n_c + k] = land_feet
                continue
            u = (tk - t_push) / t_fl
            root_p = np.array([xz_a[k, 0], y[k], xz_a[k, 1]])
            tuck = np.array([0.0, 0.05 + 0.04 * np.sin(np.pi * u), 0.0])
            reach = np.array([[0, 0, 0.06 * (1 - u) + 0.04], [0, 0, 0.06 * (1 - u) + 0.04], [0, 0, -0.06 * (1 - u)],
                              [0, 0, -0.06 * (1 - u)]])
            for leg in range(4):
                hx, hz = self.rig.home[leg]
                local = np.array([hx, 0.0, hz]) + tuck + reach[leg]
                feet[n_c + k, leg] = root_p + body_r[k] @ local
            contact[n_c + k] = False
        feet[n_c + n_air:] = land_feet[None]
        support = np.concatenate([np.full(n_c, h0), np.where(flight, np.nan, np.where(t < t_push, h0, h1)), np.full(n_r, h1)])
        # paws touch while the legs can reach the surface (push-off and absorb)
        grounded = np.where(t < t_push, y <= h0 - STAND_CROUCH + 0.002, y <= h1 - STAND_CROUCH + 0.002) & ~flight
        contact[n_c: n_c + n_air] = grounded[:, None]
        spine = self._spine(n, label, tail_up=0.3)
        spine[:, self.rig.joint["tail1"], 0] += pitch  # keep the tail level while the body pitches
        keys = Keys(xz, yaw_all, height, dy, pitch, np.full(n, 0.0), spine, feet, paw_rot, contact, support,
                    [label] * n)
        self._append(keys)
        self.state.surface = land_surface

    # ----------------------------------------------------------------- output
    def keys(self) -> Keys:
        return Keys.concat(self.segments)

    def to_motion(self, keys: Keys | None = None):
        """Solve the legs and return the clip as a :class:`~pets_usd.core.motion.Motion` (+ its keys)."""
        from pets_usd.core.motion import Motion

        k = self.keys() if keys is None else keys
        root = body_roots(k)
        so3 = solve_legs(self.rig.skeleton, self.rig.legs, root, k.spine, k.feet, k.paw_rot)
        return Motion(self.fps, root, so3, list(k.labels))


JUMP_CROUCH = 0.07  # metres the body sinks before take-off and after landing
JUMP_TWIST = 0.35  # radians the body may turn towards the landing point during the take-off (more: turn first)
JUMP_EXTEND = 0.04  # metres the root rises above the stance at launch / touch-down (legs stretched)


def jump_apex(h0: float, h1: float, dist: float) -> float:
    """Root height at the top of a jump from height ``h0`` to ``h1`` over ``dist`` metres."""
    return max(h0, h1) + 0.2 + 0.1 * dist


def jump_arc(h0: float, h1: float, dist: float, fps: float) -> dict:
    """Root path of a jump, sampled at ``fps`` from the end of the crouch to the end of the absorb.

    The push takes the body from rest in the crouch to the launch speed, the flight is
    ballistic (g = 9.81) up to :func:`jump_apex`, the absorb brings it back to rest in the
    crouch on the landing surface. Push and absorb are quintics matching position, velocity
    and acceleration at both ends, so the whole arc is C2 (no jump in acceleration at
    launch or touch-down). The root travels exactly ``dist`` horizontally.

    Returns:
        dict: ``t`` [K] seconds, ``s`` [K] horizontal distance travelled, ``y`` [K] root height,
        ``t_push``, ``t_flight``, ``t_absorb`` (seconds) and ``vh`` (horizontal speed, m/s).
    """
    crouch, extend = JUMP_CROUCH, JUMP_EXTEND
    apex = jump_apex(h0, h1, dist)
    y_launch, y_touch = h0 + extend, h1 + extend
    t_up = np.sqrt(2 * (apex - y_launch) / G)
    t_down = np.sqrt(2 * (apex - y_touch) / G)
    t_fl = t_up + t_down
    vy0, vy1 = G * t_up, -G * t_down
    t_push = 2 * (crouch + extend) / vy0
    t_abs = 2 * (crouch + extend) / abs(vy1)
    vh = dist / (t_fl + t_push / 2 + t_abs / 2)
    t = np.arange(0, t_push + t_fl + t_abs, 1.0 / fps)
    y, s = np.empty_like(t), np.empty_like(t)
    p = t < t_push
    s_launch = 0.5 * vh * t_push
    y[p] = quintic(h0 - crouch, 0.0, 0.0, y_launch, vy0, -G, t_push, t[p])
    s[p] = quintic(0.0, 0.0, 0.0, s_launch, vh, 0.0, t_push, t[p])
    f = (t >= t_push) & (t < t_push + t_fl)
    tf = t[f] - t_push
    y[f] = y_launch + vy0 * tf - 0.5 * G * tf**2
    s[f] = s_launch + vh * tf
    s_touch = s_launch + vh * t_fl
    a = t >= t_push + t_fl
    ta = t[a] - t_push - t_fl
    y[a] = quintic(y_touch, vy1, -G, h1 - crouch, 0.0, 0.0, t_abs, ta)
    s[a] = quintic(s_touch, vh, 0.0, dist, 0.0, 0.0, t_abs, ta)
    t = np.r_[t, t_push + t_fl + t_abs]
    y = np.r_[y, h1 - crouch]
    s = np.r_[s, dist]
    return {"t": t, "s": s, "y": y, "t_push": t_push, "t_flight": t_fl, "t_absorb": t_abs, "vh": vh}


def body_roots(k: Keys) -> np.ndarray:
    """Root poses [N, 4, 4] from body keys: ground pose, lowering, pitch about a pivot."""
    n = len(k)
    root = np.tile(np.eye(4), (n, 1, 1))
    ry = yaw_matrix(k.yaw)  # [N, 3, 3]
    rp = _rot_x(-k.pitch)  # nose up = rotation about +X by -pitch
    pivot = np.stack([np.zeros(n), np.zeros(n), k.pivot_z], -1)
    # root = T(ground + dy) @ Ry @ T(pivot) @ Rx @ T(-pivot)
    local_t = pivot - (rp @ pivot[..., None])[..., 0]
    root[:, :3, :3] = ry @ rp
    ground = np.stack([k.xz[:, 0], k.height + k.dy, k.xz[:, 1]], -1)
    root[:, :3, 3] = ground + (ry @ local_t[..., None])[..., 0]
    return root
