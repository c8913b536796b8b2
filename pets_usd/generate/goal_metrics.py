"""Scoring directed motions: was the goal reached, with the behaviour asked for, by a short path, and
did a jump land on the top surface?

- *reached*: at the motion's end the root's ground point is within ``0.15 m x body_scale`` of the
  goal (horizontally) and on the goal's surface (support height within a step of it);
- *behaviour*: the label at the end (the motion's labels when it has them, else inferred from the
  root: speed for idle/walk/trot/gallop, body pitch for sit, body lowering for lie, a climb or drop
  of the support height on the way for jump_up/jump_down);
- *path ratio*: root path travelled (sampled every 0.1 s, so gait sway does not count) over the
  shortest route on the reachability graph from the start to the goal;
- *jump landing*: for a goal reached by ``jump_up``, the paws' soles at landing against the top
  surface's height (within 3 cm counts).

:func:`evaluate_goals` samples goals from a scene's affordances, generates toward each with a model
and scores them; the lead runs it on the goal-conditioned checkpoint. Each goal is directed as
``generate --goal X,Y,Z --behavior B`` directs it (jumps on the route, waypoints kept in sight), in a
shot long enough to walk the route at 0.75 m/s with a clip for each jump (the planner gives each
jump a clip of its own; until session 16 a jump counted as walking its length), two clips more to set
off and arrive, and, for an arrival behaviour (sit, lie), two to settle.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from pets_usd.core.kinematics.legs import LIE_LOWERING, STAND_CROUCH
from pets_usd.core.motion import Motion

__all__ = ["GoalOutcome", "behaviour_at_end", "directed_planner", "evaluate_goals", "score_goal", "summarize"]

REACH_TOL = 0.15  # metres for a 0.45 m cat
LAND_TOL = 0.03
# A rest is read from the root as the posture it is nearer to: standing, or the template's full sit
# (nose-up pitch, :meth:`pets_usd.synth.behaviours.CatRig.sit_pitch`, 0.287 rad) or lie
# (:data:`~pets_usd.core.kinematics.legs.LIE_LOWERING` below the standing crouch). Thresholds nearer
# the full postures (0.25 rad, 0.06 m until session 14) read a fifth of the corpus's own sits and
# lies as standing: the half-way ramps in and out, which the labels count as the rest.
SIT_PITCH = 0.5 * 0.287  # radians of nose-up body pitch that read as sitting
LIE_DROP = 0.5 * LIE_LOWERING  # metres (x body scale) the root sits lower than standing when lying


#: The contact figures of :data:`pets_usd.generate.evaluate_scene.SCENE_SUMMARY` reported for directed motions.
CONTACT_FIGURES = ("stance_within_3cm", "paw_inside_frames", "penetration_cm", "paw_floating_cm")


@dataclass(frozen=True)
class GoalOutcome:
    """The score of one directed motion."""

    behavior: str
    reached: bool
    distance: float
    behaviour_ok: bool
    path_ratio: float
    landing_error: float | None = None

    @property
    def success(self) -> bool:
        return self.reached and self.behaviour_ok


def _support(query, xyz: np.ndarray, search: float) -> np.ndarray:
    return query.support_height(xyz[:, [0, 2]], xyz[:, 1] + search)


def behaviour_at_end(motion: Motion, skeleton, query, window: float = 0.5) -> str:
    """The behaviour over the last ``window`` seconds: the motion's labels, else inferred from the root."""
    n = max(2, int(round(window * motion.fps)))
    if motion.labels:
        tail = motion.labels[-n:]
        return max(set(tail), key=tail.count)
    s = skeleton.body_scale
    root = motion.root[-n:]
    pos = root[:, :3, 3]
    speed = np.linalg.norm(np.diff(pos[:, [0, 2]], axis=0), axis=1).mean() * motion.fps / s
    fwd = root[:, :3, 2]
    pitch = float(np.median(np.arcsin(np.clip(fwd[:, 1], -1, 1))))
    ground = _support(query, pos, 0.3 * s)
    drop = float(np.nanmedian(ground - pos[:, 1])) / s - STAND_CROUCH if np.isfinite(ground).any() else 0.0
    if speed < 0.1:
        if drop > LIE_DROP:
            return "lie"
        if pitch > SIT_PITCH:
            return "sit"
        return "idle"
    return "walk" if speed < 1.0 else ("trot" if speed < 2.2 else "gallop")


def _jumped(motion: Motion, query, skeleton, up: bool) -> bool:
    s = skeleton.body_scale
    pos = motion.root[:, :3, 3]
    ground = _support(query, pos, 0.3 * s)
    ground = ground[np.isfinite(ground)]
    if len(ground) < 2:
        return False
    change = np.diff(ground)
    return bool((change > 0.06 * s).any() if up else (change < -0.06 * s).any())


def _landing_error(motion: Motion, skeleton, height: float) -> float | None:
    """|sole height - surface height| (median over paws) at the first frame after the last climb
    where the root is back within a step of ``height`` and the root's vertical speed is ~0."""
    from pets_usd.core.kinematics.skinning import joint_world_positions

    y = motion.root[:, 1, 3]
    vy = np.gradient(y) * motion.fps
    near = np.flatnonzero((np.abs(y + STAND_CROUCH * skeleton.body_scale - height) < 0.06 * skeleton.body_scale)
                          & (np.abs(vy) < 0.2))
    below = np.flatnonzero(y < height - 0.1 * skeleton.body_scale)
    if len(below) == 0 or not (near > below[-1]).any():
        return None
    f = int(near[near > below[-1]][0])
    paws = list(skeleton.paw_joints)
    joints = np.asarray(joint_world_positions(skeleton, motion.so3[f:f + 1], motion.root[f:f + 1]))[0]
    sole = joints[paws, 1] - skeleton.rest_positions[paws, 1]
    return float(np.median(np.abs(sole - height)))


def score_goal(motion: Motion, goal: np.ndarray, behavior: str | None, route_length: float, skeleton, query) -> GoalOutcome:
    """Score one motion directed to ``goal`` [3] (canonical, on its surface); see the module docstring."""
    s = skeleton.body_scale
    end = motion.root[-1, :3, 3]
    dist = float(np.hypot(end[0] - goal[0], end[2] - goal[2]))
    ground = _support(query, end[None], 0.3 * s)[0]
    on_surface = bool(np.isfinite(ground) and abs(ground - goal[1]) <= 0.06 * s)
    reached = dist <= REACH_TOL * s and on_surface
    want = behavior or "idle"
    if want in ("jump_up", "jump_down"):
        ok = _jumped(motion, query, skeleton, want == "jump_up")
    elif want in ("walk", "trot", "gallop", "stalk"):
        ok = True  # a gait on the way: arriving is what counts (the gait itself is the motion issue's)
    else:
        ok = behaviour_at_end(motion, skeleton, query) == want
    step = max(1, int(round(0.1 * motion.fps)))
    pts = motion.root[::step, :3, 3]
    pts = np.concatenate([pts, motion.root[-1:, :3, 3]])
    travelled = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    ratio = travelled / route_length if route_length > 1e-6 else float("inf") if travelled > REACH_TOL * s else 1.0
    landing = _landing_error(motion, skeleton, float(goal[1])) if want == "jump_up" else None
    return GoalOutcome(want, reached, dist, ok, ratio, landing)


def summarize(outcomes: list[GoalOutcome]) -> dict:
    """Rates over outcomes: success (reached with the behaviour), reached, path ratio (median, share
    within 1.5x among the reached), jump landings within 3 cm."""
    if not outcomes:
        return {"goals": 0}
    reached = [o for o in outcomes if o.reached]
    ratios = np.array([o.path_ratio for o in reached]) if reached else np.zeros(0)
    jumps = [o for o in outcomes if o.behavior == "jump_up"]
    landed = [o for o in jumps if o.landing_error is not None and o.landing_error <= LAND_TOL]
    return {
        "goals": len(outcomes),
        "success_rate": float(np.mean([o.success for o in outcomes])),
        "reached_rate": float(len(reached) / len(outcomes)),
        "behaviour_rate": float(np.mean([o.behaviour_ok for o in outcomes])),
        "median_end_distance_m": float(np.median([o.distance for o in outcomes])),
        "path_ratio_median_reached": float(np.median(ratios)) if len(ratios) else None,
        "path_within_1_5x_reached": float(np.mean(ratios <= 1.5)) if len(ratios) else None,
        "jump_up_goals": len(jumps),
        "jump_landing_rate": float(len(landed) / len(jumps)) if jumps else None,
    }


def directed_planner(affordances, node: int, behavior: str, clip_seconds: float, advance_seconds: float,
                     body_scale: float, seed: int, query):
    """The planner ``generate --goal X,Y,Z --behavior B`` makes for one goal on affordance ``node``
    (jumps on its route, waypoints kept in sight); a beat without a goal would be a wandering goal,
    routed by walking only."""
    from pets_usd.generate.direction import Beat
    from pets_usd.generate.goals import GoalPlanner, ResolvedGoal

    position = affordances.nodes[node]
    goal = ResolvedGoal(Beat(tuple(float(v) for v in position), None, behavior), position.copy(), node, "goal")
    return GoalPlanner(affordances, [goal], clip_seconds, body_scale, seed, advance_seconds=advance_seconds, query=query)


def evaluate_goals(scene, template, model, goals: int = 50, seed: int = 0, seam_easing: bool = True,
                   jumps: str = "ballistic", rest_model=None, lies: str = "loaf",
                   sits: str = "synth", turns: str = "synth", approaches: str = "synth") -> tuple[dict, list[GoalOutcome]]:
    """Sample ``goals`` spots from ``scene``'s affordances, generate toward each from a seeded start, score.

    Args:
        scene: a scene stage path or ``Usd.Stage``.
        template: the pet (:class:`pets_usd.core.species.template.CatTemplate`).
        model: a loaded motion model.
        goals: how many goals.
        seed: draws the starts, goals, behaviours and the model's noise.
        seam_easing: :attr:`~pets_usd.generate.sampling.GenerateConfig.seam_easing`.
        jumps: :attr:`~pets_usd.generate.sampling.GenerateConfig.jumps`.
        rest_model: the model's rest expert (:func:`~pets_usd.generate.sampling.sample_motions`).
        lies: :attr:`~pets_usd.generate.sampling.GenerateConfig.lies`.
        sits: :attr:`~pets_usd.generate.sampling.GenerateConfig.sits`.
        turns: :attr:`~pets_usd.generate.sampling.GenerateConfig.turns`.
        approaches: :attr:`~pets_usd.generate.sampling.GenerateConfig.approaches`.

    Returns:
        (:func:`summarize` of the outcomes, the outcomes). The summary's ``"contact"`` holds the
        motion issue's contact figures over the directed motions (stance paws within 3 cm of a
        surface, frames with a paw inside furniture, penetration and paw floating: what
        ``eval-scene`` measures, :func:`~pets_usd.generate.evaluate_scene.measure_motion`).
    """
    from pets_usd.generate.affordances import build_affordances
    from pets_usd.generate.evaluate_scene import SCENE_SUMMARY, measure_motion
    from pets_usd.generate.goals import ARRIVAL_BEHAVIOURS, WALK_SPEED, route_seconds
    from pets_usd.generate.sampling import sample_motions
    from pets_usd.generate.scene_query import SceneQuery
    from pets_usd.usd.asset import open_stage
    from pets_usd.usd.scene import read_scene_geometry

    stage = open_stage(scene) if not hasattr(scene, "GetPseudoRoot") else scene
    mesh = read_scene_geometry(stage)
    sk = template.skeleton
    query = SceneQuery(mesh, sk.body_length, float(template.points[:, 1].max()))
    aff = build_affordances(query, body_scale=sk.body_scale)
    rng = np.random.default_rng([seed, 0x676F616C])
    from pets_usd.generate.sampling import chain_stride

    stride = chain_stride(model.cfg)
    clip_s, advance_s = model.cfg.num_steps / model.cfg.fps, stride / model.cfg.fps
    outcomes, records = [], []
    measure_rng = np.random.default_rng([seed, 0x636F6E74])
    starts = query.candidate_starts(max(4, goals // 5), rng)
    for k in range(goals):
        st = starts[k % len(starts)]
        here = aff.nearest_node(st[:3])
        reach = np.flatnonzero(aff.reachable_from(here))
        # half the goals on raised surfaces (seats, beds, tables) when there are any
        raised = reach[aff.nodes[reach, 1] > aff.nodes[here, 1] + aff.config.step]
        pool = raised if len(raised) and rng.random() < 0.5 else reach
        node = int(rng.choice(pool))
        up = aff.nodes[node, 1] > aff.nodes[here, 1] + aff.config.step
        behavior = "jump_up" if up else str(rng.choice(["walk", "sit", "lie"]))
        route = aff.route(here, node)
        length = aff.route_length(route)
        planner = directed_planner(aff, node, behavior, clip_s, advance_s, sk.body_scale, seed, query)
        start = np.eye(4)
        c, sn = np.cos(st[3]), np.sin(st[3])
        start[:3, :3] = [[c, 0, sn], [0, 1, 0], [-sn, 0, c]]
        start[:3, 3] = st[:3]
        # the walk at 0.75 m/s (x body scale), a clip for each jump, and two clips more, then two clips to
        # settle into an arrival behaviour
        seconds = max(3 * clip_s, route_seconds(aff, route, WALK_SPEED * sk.body_scale, advance_s) + 2 * clip_s)
        seconds += 2 * advance_s if behavior in ARRIVAL_BEHAVIOURS else 0.0
        frames = int(round(seconds * model.cfg.fps)) + 1
        joins: list = []
        motion = sample_motions(model, mesh, template, start, frames, 1, seed + k, query=query, goals=planner,
                                ease_seams=seam_easing, jumps=jumps, rest_model=rest_model, lies=lies, sits=sits,
                                turns=turns, approaches=approaches, seams=joins)[0]
        outcomes.append(score_goal(motion, aff.nodes[node], behavior, length, sk, query))
        records.append(measure_motion(f"goal_{k}", motion.root, motion.so3, motion.fps, template, query, mesh, measure_rng,
                                      None, model.cfg.num_steps, seams=joins[0]))
    summary = summarize(outcomes)
    summary["contact"] = {name: SCENE_SUMMARY[name][1](records) for name in CONTACT_FIGURES}
    return summary, outcomes


def outcomes_as_rows(outcomes: list[GoalOutcome]) -> list[dict]:
    return [asdict(o) for o in outcomes]
