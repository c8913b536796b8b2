"""Quadruped gait cycles: per-leg phase offsets, stance and swing, foot placement.

A locomotion segment is given as the cat's ground trajectory (x, z, yaw per frame, on one
support surface). A global gait phase advances with the distance travelled (plus the
turning); each leg lifts off at its own phase offset, swings for ``1 - duty`` of a cycle
and lands where its *home* point (under the shoulder or hip) will be at the middle of its
next stance; during stance the paw stays fixed on the surface. Every leg takes the same
number of steps and the segment starts and ends with all four paws planted.

Offsets are those of cats (Hildebrand): the walk is a lateral-sequence walk
(LH 0, LF 0.25, RH 0.5, RF 0.75, duty 0.62); the trot pairs diagonals (duty 0.45); the
gallop is a rotary gallop (hind pair then fore pair, duty 0.3); the stalk is a slow,
crouched lateral walk with a long stance (duty 0.75) and low paw lift.

Swings are C2: the paw's ground travel follows the quintic smootherstep and its lift
``64 s^3 (1 - s)^3`` (zero velocity and acceleration at lift-off and touch-down).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np


@dataclass(frozen=True)
class Gait:
    """A gait: phase offsets per leg (LF, RF, LH, RH), duty factor, paw lift, body crouch.

    Attributes:
        name: label of frames moving in this gait.
        offsets: phase (0..1) of lift-off of each leg within a cycle.
        duty: fraction of a cycle a paw is on the ground.
        lift: peak paw clearance during swing (metres).
        crouch: how much the body is lowered while moving (metres), so legs stay in reach.
        excursion: largest paw offset from its home point along the travel during stance.
    """

    name: str
    offsets: tuple[float, float, float, float]
    duty: float
    lift: float
    crouch: float
    excursion: float

    def scaled(self, factor: float) -> "Gait":
        """The same gait for a cat ``factor`` times the template's size (lengths scale, phases do not)."""
        return replace(self, lift=self.lift * factor, crouch=self.crouch * factor, excursion=self.excursion * factor)


WALK = Gait("walk", (0.25, 0.75, 0.0, 0.5), 0.62, 0.035, 0.05, 0.085)
TROT = Gait("trot", (0.0, 0.5, 0.5, 0.0), 0.45, 0.05, 0.06, 0.095)
TURN = Gait("turn", (0.25, 0.75, 0.0, 0.5), 0.6, 0.03, 0.045, 0.065)
GALLOP = Gait("gallop", (0.55, 0.65, 0.0, 0.1), 0.3, 0.06, 0.06, 0.1)
STALK = Gait("stalk", (0.25, 0.75, 0.0, 0.5), 0.75, 0.022, 0.085, 0.07)

TURN_RADIUS = 0.2  # metres of paw travel per radian of yaw, to pace steps while turning


def smootherstep(s: np.ndarray) -> np.ndarray:
    """The quintic 6s^5 - 15s^4 + 10s^3 on [0, 1] (clipped): 0 to 1 with zero slope and curvature at both ends."""
    s = np.clip(np.asarray(s, dtype=np.float64), 0.0, 1.0)
    return s * s * s * (s * (6 * s - 15) + 10)


def swing_lift(s: np.ndarray) -> np.ndarray:
    """Paw lift profile on [0, 1]: ``64 s^3 (1 - s)^3``, 1 at mid-swing, zero value, slope and curvature at the ends."""
    s = np.clip(np.asarray(s, dtype=np.float64), 0.0, 1.0)
    return 64.0 * (s * (1 - s)) ** 3


def ground_to_world(xz: np.ndarray, yaw: np.ndarray, local: np.ndarray) -> np.ndarray:
    """Points ``local`` [P, 2] (x left, z forward) at ground poses (xz [N, 2], yaw [N]) -> [N, P, 2]."""
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    wx = local[None, :, 0] * c + local[None, :, 1] * s
    wz = -local[None, :, 0] * s + local[None, :, 1] * c
    return np.stack([wx, wz], -1) + xz[:, None, :]


def step_feet(
    xz: np.ndarray,
    yaw: np.ndarray,
    height: float,
    home: np.ndarray,
    start_feet: np.ndarray,
    gait: Gait,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Paw ground points for a locomotion segment.

    Args:
        xz: float [N, 2] ground positions of the cat per frame.
        yaw: float [N] headings.
        height: support surface height (metres).
        home: float [4, 2] home points of the paws in the cat's ground frame (x, z).
        start_feet: float [4, 3] world paw ground points at the first frame (planted).
        gait: the gait.

    Returns:
        (feet float [N, 4, 3] world paw ground points, contact bool [N, 4],
        phase float [N] global gait phase).
    """
    n = len(xz)
    travel = np.r_[0.0, np.linalg.norm(np.diff(xz, axis=0), axis=1) + TURN_RADIUS * np.abs(np.diff(np.unwrap(yaw)))]
    # the phase also advances a little with time so paws finish their steps while the body slows
    rate = travel + (travel.sum() / max(n - 1, 1)) * 0.3 * (np.arange(n) > 0)
    total = rate.sum()
    k_steps = max(1, int(np.ceil(travel.sum() * gait.duty / (2 * gait.excursion * 0.85))))
    swing = 1.0 - gait.duty
    lead = 0.05  # every paw is planted for a moment at the start
    phase_end = lead + (k_steps - 1) + max(gait.offsets) + swing
    phase = np.cumsum(rate) / max(total, 1e-12) * phase_end if total > 0 else np.zeros(n)
    homes = ground_to_world(xz, yaw, home)  # [N, 4, 2]
    feet = np.zeros((n, 4, 3))
    feet[:, :, 1] = height
    contact = np.ones((n, 4), dtype=bool)
    for leg in range(4):
        cur = np.asarray(start_feet[leg, [0, 2]], dtype=np.float64)
        feet[:, leg, 0], feet[:, leg, 2] = cur[0], cur[1]
        for k in range(k_steps):
            lo = lead + k + gait.offsets[leg]
            td = lo + swing
            i_lo = int(np.searchsorted(phase, lo, side="left"))
            i_td = int(np.searchsorted(phase, td, side="left"))
            i_mid = min(int(np.searchsorted(phase, td + gait.duty / 2, side="left")), n - 1)
            if i_lo >= n:
                break
            i_td = min(i_td, n - 1)
            target = homes[i_mid, leg]
            if i_td > i_lo:
                s = (phase[i_lo:i_td] - lo) / swing
                e = smootherstep(s)[:, None]
                feet[i_lo:i_td, leg, 0::2] = cur + (target - cur) * e
                feet[i_lo:i_td, leg, 1] = height + gait.lift * swing_lift(s)
                contact[i_lo:i_td, leg] = False
            feet[i_td:, leg, 0], feet[i_td:, leg, 2] = target[0], target[1]
            feet[i_td:, leg, 1] = height
            cur = target
    return feet, contact, phase
