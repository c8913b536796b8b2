"""The last steps to a spot: the synth's short walk, played from the pose the motion model left.

The training corpus's floor walks are at least :attr:`pets_usd.synth.planner.PlannerConfig.min_walk`
(1 m for the template cat) long, and each creeps its first and its last 0.1 m for 2.1 s
(:meth:`pets_usd.synth.behaviours.ClipBuilder.walk_path`'s ``end_creep``). The motion model learned
both: in the real bedroom (session 18, goal seed 0) its near-misses ended 0.15-0.2 m short of their
spot, still creeping; a pet landed from a jump 0.9-1 m from its spot covered 0.03-0.3 m in each of
two clips; a pet 0.22 m from its sit walked 0.16 m away from it. A standing pet
(:func:`pets_usd.generate.turning.standing_still`) whose goal lies beyond the arrival distance and
within :func:`approach_reach` on its own surface so walks there with the synth's walk, without the
end creep, at the planner's pace, turning in place first where the goal is behind, and stops on it.

Conventions: canonical frame (Y up, metres); poses [4, 4] canonical -> world; joint angles [J, 3]
axis-angle in the skeleton's joint order.
"""

from __future__ import annotations

import numpy as np

from pets_usd.core.geometry.rotations import turn_ways, wrap_angle, yaw_of
from pets_usd.generate.affordances import AffordanceConfig
from pets_usd.generate.goals import ARRIVE, WALK_SPEED
from pets_usd.generate.synth_clips import (builder_at, check_pose, eased_and_solved, fewest_paws_inside, ground_points,
                                           surface_under)
from pets_usd.generate.turning import standing_still
from pets_usd.synth.behaviours import WALK_TWIST
from pets_usd.synth.gait import WALK
from pets_usd.synth.planner import PlannerConfig

__all__ = ["APPROACH_SPEED", "INSIDE_SHARE", "LEAD_IN", "LEAD_OUT", "SAME_SURFACE", "approach_clip", "approach_reach", "approach_to"]

#: Walking speed of an approach (m/s for the template cat): the goal planner's pace, which its clip
#: budgets assume (:data:`pets_usd.generate.goals.WALK_SPEED`), within the corpus's 0.5-0.9 m/s walks.
APPROACH_SPEED = WALK_SPEED
#: How far (metres x body scale) a pet that cannot turn in place towards its spot, either way round
#: (a paw would swing into furniture), walks on along its heading before it turns towards the spot:
#: its hind paws (0.17 m behind its root) then clear what stood behind them.
LEAD_OUT = 0.3
#: How far (metres x body scale, at most half the way) an approach given a heading walks along it at
#: the end: more than the 0.16 m over which the synth's walk turns at a corner of its path (its
#: heading is the tangent 0.08 m either side), so the pet arrives on the heading.
LEAD_IN = 0.25
#: Share of an approach's frames that may have a paw joint inside furniture, where no way keeps every
#: paw clear: the motion issue's bar for a shot (2 %), so an approach does not by itself take a shot
#: over it. A pet beside a low strip (a rug's edge, a skirting board) touches it in a frame or two.
INSIDE_SHARE = 0.02
#: Most a goal's surface may lie above or below the one the pet stands on (metres x body scale): the
#: affordances' walkable step. Farther is another surface, reached by a jump.
SAME_SURFACE = AffordanceConfig.step


def approach_reach(body_scale: float = 1.0) -> float:
    """How far (metres) a standing pet's goal may lie for the synth to walk it there: the corpus's
    shortest floor walk, which scales with the square root of the body (dynamic similarity, as the
    corpus's walks do).

    Example:
        >>> approach_reach(), approach_reach(4.0)
        (1.0, 2.0)
    """
    return PlannerConfig().min_walk * float(body_scale) ** 0.5


def approach_to(roots: np.ndarray, goal, fps: float, body_scale: float = 1.0) -> bool:
    """Whether the pet whose motion so far is ``roots`` [F, 4, 4] (its last frame the pose now) walks
    to ``goal`` [3] with the synth: it stands still, and the goal lies farther than the planner's
    arrival distance (:data:`pets_usd.generate.goals.ARRIVE`) and within :func:`approach_reach`,
    horizontally.

    Example:
        >>> still = np.repeat(np.eye(4)[None], 12, 0)
        >>> approach_to(still, np.array([0.0, 0.0, 0.5]), 30.0), approach_to(still, np.array([0.0, 0.0, 3.0]), 30.0)
        (True, False)
    """
    roots = np.asarray(roots, dtype=np.float64).reshape(-1, 4, 4)
    if goal is None or roots.shape[0] == 0:
        return False
    d = np.asarray(goal, dtype=np.float64)[[0, 2]] - roots[-1, [0, 2], 3]
    distance = float(np.hypot(*d))
    if not ARRIVE * body_scale < distance <= approach_reach(body_scale):
        return False
    return standing_still(roots, fps, body_scale)


def approach_clip(skeleton, pose: np.ndarray, articulation: np.ndarray, goal, fps: float, rng: np.random.Generator,
                  query=None, heading: float | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """A short walk from ``pose`` straight to ``goal`` [3]: (root poses [F, 4, 4], joint angles [F, J, 3]).

    With a ``heading`` (radians) it ends facing that way: it walks the last :data:`LEAD_IN` (at most
    half the way) along it (a jump's take-off, faced towards the landing, so the jump need not turn
    on the spot beside what it jumps onto).

    Frame 0 is the given pose (``pose`` [4, 4], ``articulation`` [J, 3]); the pet turns in place first
    where the goal lies more than :data:`~pets_usd.synth.behaviours.WALK_TWIST` off its heading (the
    shorter way), walks at :data:`APPROACH_SPEED` (x the square root of the body scale) and stops with
    its root over the goal. With a ``query`` (the scene's
    :class:`~pets_usd.generate.scene_query.SceneQuery`) the walk is on the scene's surface under the
    pet; it turns the longer way where the shorter one puts a paw joint inside furniture, and where
    both do it walks :data:`LEAD_OUT` on along its heading first and turns towards the goal as it walks;
    of these, the first that keeps every paw clear, else the one with the fewest frames with a paw
    inside. It is None where that is more than :data:`INSIDE_SHARE` of its frames, where the pet would
    end with a paw off the
    surface (a spot at its edge, faced over the edge), or where the goal's height is off that
    surface by more than :data:`SAME_SURFACE` (a step the synth's flat walk does not climb).

    Example:
        >>> from pets_usd.core.species.template import default_cat
        >>> from pets_usd.generate.sampling import standing_start
        >>> sk = default_cat().skeleton
        >>> pose, a0 = standing_start(sk, np.eye(4))
        >>> root, so3 = approach_clip(sk, pose, a0, np.array([0.0, 0.0, 0.6]), 30.0, np.random.default_rng(0))
        >>> np.allclose(root[0], pose), round(float(root[-1, 2, 3]), 3), 1.0 < len(root) / 30.0 < 2.5
        (True, 0.6, True)
    """
    pose, articulation = check_pose("approach_clip", skeleton, pose, articulation)
    goal = np.asarray(goal, dtype=np.float64).reshape(3)
    scale = skeleton.body_scale
    feet = ground_points(skeleton, pose, articulation)
    height = surface_under(query, skeleton, pose, feet)
    if query is not None and abs(goal[1] - height) > SAME_SURFACE * scale:
        return None
    here, there = pose[[0, 2], 3], goal[[0, 2]]
    facing = float(yaw_of(pose[:3, :3]))
    if heading is not None:  # the last stretch along the heading
        lead = min(LEAD_IN * scale, 0.5 * float(np.hypot(*(there - here))))
        there = np.array([there - lead * np.array([np.sin(heading), np.cos(heading)]), there])
    else:
        there = there[None]
    ways = turn_ways(float(np.arctan2(*(there[0] - here))) - facing)
    tries = [(np.vstack([here, there]), 0)]
    if abs(wrap_angle(ways[0])) > WALK_TWIST:  # it turns in place first: either way round, else walks out of the turn
        ahead = here + LEAD_OUT * scale * np.array([np.sin(facing), np.cos(facing)])
        tries = [(tries[0][0], int(np.sign(d))) for d in ways] + [(np.vstack([here, ahead, there]), 0)]
    phase, rig = rng.integers(2**62), None

    def walked(path, turn):
        nonlocal rig
        rig, builder = builder_at(skeleton, pose, feet, height, fps, np.random.default_rng(phase), rig)
        builder.walk_path(path, WALK.scaled(scale), APPROACH_SPEED * scale**0.5, turn_dir=turn, end_creep=False)
        return eased_and_solved(skeleton, rig, builder.keys(), pose, articulation, feet)

    if query is None:
        return walked(*tries[0])

    def ways():
        for path, turn in tries:
            root, so3 = walked(path, turn)
            # every way ends on the same spot: one that ends with a paw off its surface rules them out
            yield (root, so3) if _stands_on(query, skeleton, root[-1], so3[-1], height) else None

    best = fewest_paws_inside(query, skeleton, ways())
    return None if best is None or best[0] > int(INSIDE_SHARE * len(best[1])) else best[1:]


def _stands_on(query, skeleton, pose: np.ndarray, articulation: np.ndarray, height: float) -> bool:
    """Whether every paw's ground point of the pet posed at ``pose`` [4, 4] has the scene's surface under
    it within :data:`SAME_SURFACE` of ``height``: a spot at a surface's edge, walked to facing over
    the edge, leaves paws in the air, and the clean-up of the next clip drops the pet off."""
    feet = ground_points(skeleton, pose, articulation)
    found = query.support_height(feet[:, [0, 2]], np.full(4, height + 0.1 * skeleton.body_scale))
    return bool(np.all(np.abs(found - height) <= SAME_SURFACE * skeleton.body_scale))
