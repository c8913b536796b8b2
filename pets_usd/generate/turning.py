"""Turning in place before setting off: the synth's turn, played from the pose the motion model left.

The motion model turns a standing pet towards a goal behind it slowly, and then stands: from a
standstill, a goal 110-150 degrees off its heading took it two clips (3.2 s) to leave by 0.2 m in
the real bedroom (session 18), where the corpus's cat turns in place at up to 3 rad/s and walks
off at once. A pet standing still with its goal more than :data:`TURN_IN_PLACE` off its heading
so turns first (:class:`pets_usd.synth.behaviours.ClipBuilder`'s ``turn``, stepping round), and
the model walks on from there, its goal ahead.

Conventions: canonical frame (Y up, metres); yaw turns +Z towards +X; poses [4, 4] canonical ->
world; joint angles [J, 3] axis-angle in the skeleton's joint order.
"""

from __future__ import annotations

import numpy as np

from pets_usd.core.geometry.rotations import turn_ways, wrap_angle, yaw_of
from pets_usd.generate.synth_clips import (builder_at, check_pose, eased_and_solved, fewest_paws_inside, ground_points,
                                           surface_under)
from pets_usd.synth.behaviours import WALK_TWIST

__all__ = ["STILL_SPEED", "TURN_IN_PLACE", "standing_still", "turn_clip", "turn_to_set_off"]

#: Radians the bearing of a goal may lie off a standing pet's heading before it turns in place
#: first: the corpus's walks turn into their path while setting off up to this, and in place beyond.
TURN_IN_PLACE = WALK_TWIST
#: Horizontal root speed (m/s x body scale) below which the pet is standing: a fifth of the slowest
#: walk the corpus has (0.5 m/s).
STILL_SPEED = 0.1
#: Seconds of root history the speed is measured over (two steps of a 0.6 s walk cycle).
STILL_WINDOW = 0.3


def standing_still(roots: np.ndarray, fps: float, body_scale: float = 1.0) -> bool:
    """Whether the pet whose motion so far is ``roots`` [F >= 1, 4, 4] stands still now: its root moved
    slower than :data:`STILL_SPEED` (x ``body_scale``) over the last :data:`STILL_WINDOW`, horizontally
    (a single frame: it has not moved).

    Example:
        >>> walk = np.repeat(np.eye(4)[None], 12, 0); walk[:, 2, 3] = np.arange(12) * 0.02  # 0.6 m/s
        >>> standing_still(walk, 30.0), standing_still(walk[:1], 30.0)
        (False, True)
    """
    roots = np.asarray(roots, dtype=np.float64).reshape(-1, 4, 4)
    window = roots[-max(2, int(round(STILL_WINDOW * fps)) + 1):]
    if len(window) < 2:
        return True
    step = window[-1, [0, 2], 3] - window[0, [0, 2], 3]
    return bool(np.hypot(*step) / ((len(window) - 1) / fps) <= STILL_SPEED * body_scale)


def turn_to_set_off(roots: np.ndarray, goal: np.ndarray, fps: float, body_scale: float = 1.0) -> float | None:
    """The heading (radians) a standing pet turns to in place before walking to ``goal`` [3], or None.

    ``roots`` [F, 4, 4] is the motion so far (its last frame the pose now). None where the goal is
    within :data:`~pets_usd.generate.sampling.FACE_GOAL_BEYOND` (it is stepped to, not faced), lies
    within :data:`TURN_IN_PLACE` of the heading, or where the pet is moving (its root faster than
    :data:`STILL_SPEED` over the last :data:`STILL_WINDOW`).

    Example:
        >>> still = np.repeat(np.eye(4)[None], 12, 0)
        >>> round(turn_to_set_off(still, np.array([0.0, 0.0, -1.0]), 30.0), 4)
        3.1416
        >>> turn_to_set_off(still, np.array([0.3, 0.0, 1.0]), 30.0) is None  # ahead enough
        True
    """
    from pets_usd.generate.sampling import goal_yaw

    roots = np.asarray(roots, dtype=np.float64).reshape(-1, 4, 4)
    if roots.shape[0] == 0:
        raise ValueError("turn_to_set_off: expected root poses [F >= 1, 4, 4], got none")
    if not standing_still(roots, fps, body_scale):
        return None
    pose = roots[-1]
    heading = float(yaw_of(pose[:3, :3]))
    bearing = goal_yaw(pose, goal, body_scale)
    return bearing if abs(wrap_angle(bearing - heading)) > TURN_IN_PLACE else None


def turn_clip(skeleton, pose: np.ndarray, articulation: np.ndarray, yaw: float, fps: float,
              rng: np.random.Generator, query=None) -> tuple[np.ndarray, np.ndarray] | None:
    """A turn in place from ``pose`` to heading ``yaw``: (root poses [F, 4, 4], joint angles [F, J, 3]).

    Frame 0 is the given pose (``pose`` [4, 4], ``articulation`` [J, 3]); the paws step round on the
    surface under the pet, the shorter way. With a ``query`` (the scene's
    :class:`~pets_usd.generate.scene_query.SceneQuery`) the surface is the scene's, and the turn
    goes the longer way where the shorter one puts a paw joint inside furniture; None where both do
    (the pet is too close to it to turn on the spot).

    Example:
        >>> from pets_usd.core.species.template import default_cat
        >>> from pets_usd.generate.sampling import standing_start
        >>> sk = default_cat().skeleton
        >>> pose, a0 = standing_start(sk, np.eye(4))
        >>> root, so3 = turn_clip(sk, pose, a0, np.pi / 2, 30.0, np.random.default_rng(0))
        >>> np.allclose(root[0], pose), round(float(yaw_of(root[-1, :3, :3])), 3), len(root) / 30.0 < 1.0
        (True, 1.571, True)
    """
    pose, articulation = check_pose("turn_clip", skeleton, pose, articulation)
    feet = ground_points(skeleton, pose, articulation)
    height = surface_under(query, skeleton, pose, feet)
    heading = float(yaw_of(pose[:3, :3]))
    ways = turn_ways(float(yaw) - heading)
    phase, rig = rng.integers(2**62), None

    def turned(delta):
        nonlocal rig
        rig, builder = builder_at(skeleton, pose, feet, height, fps, np.random.default_rng(phase), rig)
        builder.turn(heading + delta, wrap=False)
        return eased_and_solved(skeleton, rig, builder.keys(), pose, articulation, feet)

    if query is None:
        return turned(ways[0])
    best = fewest_paws_inside(query, skeleton, (turned(d) for d in ways))
    return best[1:] if best[0] == 0 else None
