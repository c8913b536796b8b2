"""Goals on a stage: resolving a direction's beats to reachable spots, and planning per-clip waypoints.

:func:`resolve_direction` turns every beat of a :class:`~pets_usd.generate.direction.Direction`
into a spot on the scene's affordances (:mod:`pets_usd.generate.affordances`) — a point in stage
units snapped onto the surface under it, or a prim's top surface found through
``UsdGeom.BBoxCache`` (a PointInstancer instance as ``PATH[INDEX]``; any upAxis/metersPerUnit) —
and checks that each is reachable from the one before. A bad goal raises
:class:`~pets_usd.core.errors.InputError` in one line naming the goal, the reason (off the stage,
inside furniture, no route, a prim that does not exist or has no top surface) and the nearest
reachable spot, before anything is written.

:class:`GoalPlanner` is the ``goals(sample_index, clip_index, root_pose)`` callable the sampler
asks before each clip: it routes (A*) from where the pet is to the current beat's spot and hands
out the point one clip further along the route (a clip is the model's T frames, 64 = 2.13 s; a
walking cat covers 0.5-1 m/s), stopping at a jump's landing; it holds a spot for waits and
arrival behaviours, then moves to the next beat. With no direction it wanders: seeded random
reachable goals, one after another.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace

import numpy as np

from pets_usd.core.errors import ConfigError, InputError
from pets_usd.core.motion import BEHAVIOURS
from pets_usd.generate.affordances import JUMP, Affordances
from pets_usd.generate.direction import Beat, Direction

__all__ = ["ARRIVAL_BEHAVIOURS", "ARRIVE", "GoalPlanner", "ResolvedGoal", "ShotPlan", "WanderConfig", "plan_shot", "prim_top",
           "resolve_direction", "route_seconds"]

WALK_SPEED = 0.75  # m/s for a 0.45 m cat: the middle of the 0.5-1 m/s walk
TROT_SPEED = 1.4
ARRIVAL_BEHAVIOURS = ("idle", "sit", "lie", "groom")
ARRIVE = 0.15  # metres (x body scale) within which a goal counts as reached
#: How far (metres x body scale) the planner may move a goal's spot so the pet stands on it with its
#: whole footprint (:meth:`GoalPlanner._footing`): half the arrival distance, so a pet at the moved spot
#: is still at the goal.
FOOTING_SHIFT = 0.5 * ARRIVE
_INSTANCE = re.compile(r"^(?P<path>/.*?)\[(?P<index>\d+)\]$")


def route_seconds(affordances: Affordances, route: list[int], speed: float, jump_seconds: float) -> float:
    """Seconds along a node ``route``: its walk steps at ``speed`` (m/s), and ``jump_seconds`` for each
    jump (the planner gives a jump a clip of its own, whatever its length).

    Example:
        >>> from pets_usd.generate.affordances import build_affordances
        >>> from pets_usd.generate.scene_query import SceneQuery
        >>> from pets_usd.usd.scene import SceneMesh
        >>> floor = SceneMesh(np.array([[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1.0]]), np.array([[0, 2, 1], [0, 3, 2]]))
        >>> aff = build_affordances(SceneQuery(floor, 0.45))
        >>> route = aff.route(aff.nearest_node(np.array([-0.5, 0, 0])), aff.nearest_node(np.array([0.5, 0, 0])))
        >>> round(route_seconds(aff, route, 0.5, 1.6), 1)
        2.0
    """
    if len(route) < 2:
        return 0.0
    steps = np.linalg.norm(np.diff(affordances.nodes[route], axis=0), axis=1)
    jumps = affordances.route_edge_kinds(route) == JUMP
    return float(steps[~jumps].sum() / speed + jumps.sum() * jump_seconds)


@dataclass(frozen=True)
class ResolvedGoal:
    """A beat resolved on the scene (canonical frame).

    Attributes:
        beat: the beat as given.
        position: [3] the spot (on its surface), or None for a beat that stays where the pet is.
        node: the affordance node of the spot (None with ``position``).
        label: the goal as the user wrote it, for messages.
        jumps: routed with jumps (a goal the user gave, a wandering goal off a raised surface);
            False: walked to (wandering).
    """

    beat: Beat
    position: np.ndarray | None
    node: int | None
    label: str
    jumps: bool = True


def _stage_point(p_canonical: np.ndarray, frame) -> str:
    from pets_usd.generate.sampling import _format_stage_point

    return _format_stage_point(np.asarray(p_canonical, dtype=np.float64), frame)


def _to_canonical(p_stage, frame) -> np.ndarray:
    return (frame.stage_to_canonical() @ np.append(np.asarray(p_stage, dtype=np.float64), 1.0))[:3]


def prim_top(stage, text: str, frame, affordances: Affordances, time=None) -> tuple[np.ndarray | None, str]:
    """The top surface spot [3] (canonical) of a prim, or (None, reason).

    On failure :attr:`prim_top.where` holds the prim's world position (canonical) when it has
    one, for the nearest-spot hint.

    ``text`` is a prim path, or ``PATH[INDEX]`` for instance INDEX of a PointInstancer. The prim's
    world bounds (``UsdGeom.BBoxCache``, default and render purposes) give its footprint and height
    range; among the surfaces inside the footprint above its base, the top one is the highest of
    those at least half as large as the largest (a sofa's seat, not its back; a shelf's top
    board); the spot is the cell of it nearest its middle.
    """
    from pxr import Usd, UsdGeom

    m = _INSTANCE.match(text)
    path, index = (m["path"], int(m["index"])) if m else (text, None)
    try:
        prim = stage.GetPrimAtPath(path)
    except Exception:  # malformed path
        prim = None
    prim_top.where = None
    if not prim:
        return None, f"prim {path} does not exist in the scene"
    time = Usd.TimeCode.EarliestTime() if time is None else Usd.TimeCode(time)
    if prim.IsA(UsdGeom.Xformable):
        t = UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(time).ExtractTranslation()
        prim_top.where = _to_canonical([t[0], t[1], t[2]], frame)
    cache = UsdGeom.BBoxCache(time, [UsdGeom.Tokens.default_, UsdGeom.Tokens.render], useExtentsHint=False)
    if index is not None:
        if not prim.IsA(UsdGeom.PointInstancer):
            return None, f"prim {path} is not a PointInstancer (PATH[INDEX] names an instance)"
        count = len(UsdGeom.PointInstancer(prim).GetProtoIndicesAttr().Get(time) or [])
        if index >= count:
            return None, f"PointInstancer {path} has {count} instances, not {index + 1}"
        box = cache.ComputePointInstanceWorldBound(UsdGeom.PointInstancer(prim), index)
    else:
        box = cache.ComputeWorldBound(prim)
    rng = box.ComputeAlignedRange()
    if rng.IsEmpty():
        return None, f"prim {text} has no geometry (no top surface)"
    lo_s, hi_s = np.array(rng.GetMin()), np.array(rng.GetMax())
    corners = np.array([[x, y, z] for x in (lo_s[0], hi_s[0]) for y in (lo_s[1], hi_s[1]) for z in (lo_s[2], hi_s[2])])
    can = np.array([_to_canonical(c, frame) for c in corners])
    lo, hi = can.min(0), can.max(0)
    prim_top.where = 0.5 * (lo + hi)
    cfg = affordances.config
    tol = cfg.step
    n = affordances.nodes
    inside = (n[:, 0] >= lo[0]) & (n[:, 0] <= hi[0]) & (n[:, 2] >= lo[2]) & (n[:, 2] <= hi[2])
    inside &= (n[:, 1] <= hi[1] + tol) & (n[:, 1] >= lo[1] - tol)
    if hi[1] - lo[1] > cfg.step:  # not a flat prim: leave out the floor under and around it
        inside &= n[:, 1] > lo[1] + cfg.step
    if not inside.any():
        return None, f"prim {text} has no top surface the pet can stand on"
    regions, counts = np.unique(affordances.node_region[inside], return_counts=True)
    big = regions[counts >= 0.5 * counts.max()]
    heights = np.array([np.median(n[inside & (affordances.node_region == r), 1]) for r in big])
    top = big[np.argmax(heights)]
    ids = np.flatnonzero(inside & (affordances.node_region == top))
    mid = n[ids].mean(0)
    return n[ids[np.argmin(np.linalg.norm(n[ids][:, [0, 2]] - mid[[0, 2]], axis=1))]].copy(), ""


def _locate(point: np.ndarray, affordances: Affordances, query) -> tuple[int | None, str]:
    """The node of a goal point (canonical), or (None, reason): off the stage / inside furniture."""
    lo, hi = affordances.bounds
    cfg = affordances.config
    if point[0] < lo[0] or point[0] > hi[0] or point[2] < lo[2] or point[2] > hi[2] or point[1] < lo[1] - cfg.step:
        return None, "off the stage"
    node = affordances.node_at(point, cfg.step)
    if node is not None:
        return node, ""
    if query._inside(point):
        return None, "inside furniture"
    # a point above a surface drops onto it (the highest standable cell under it)
    n = affordances.nodes
    col = np.flatnonzero((np.hypot(n[:, 0] - point[0], n[:, 2] - point[2]) <= 1.5 * cfg.cell) & (n[:, 1] <= point[1] + cfg.step))
    below = query.support_height(point[None, [0, 2]], np.array([point[1] + cfg.step]))[0]
    if len(col):
        best = col[np.argmax(n[col, 1])]
        if np.isfinite(below) and abs(n[best, 1] - below) <= cfg.step:
            return int(best), ""
    if np.isfinite(below):
        return None, "inside furniture or without room for the pet (no standable surface there)"
    return None, "off the stage (no surface under it)"


def resolve_direction(direction: Direction, affordances: Affordances, query, stage, frame, start_pose: np.ndarray,
                      scene_label: str, time=None) -> list[ResolvedGoal]:
    """Resolve and check every beat (see the module docstring).

    Args:
        direction: the beats.
        affordances: the scene's surfaces and graph.
        query: the scene's :class:`~pets_usd.generate.scene_query.SceneQuery`.
        stage: the scene stage (for ``goal_prim``).
        frame: the stage's :class:`~pets_usd.usd.stage.StageFrame` (goal points are in its units).
        start_pose: canonical start pose [4, 4].
        scene_label: the scene file, for messages.

    Raises:
        InputError: ``<direction source>: <goal>: <reason>; nearest reachable spot: X,Y,Z``.
    """
    source = direction.source or scene_label
    if affordances.num_nodes == 0:
        raise InputError(scene_label, "the scene has no surface a pet can stand on")
    current = affordances.nearest_node(start_pose[:3, 3])
    reach = affordances.reachable_from(current)
    out = []
    for i, beat in enumerate(direction.beats):
        label = beat.describe()
        prefix = f"beat {i + 1} ({label})" if len(direction.beats) > 1 else label
        if not beat.has_target:
            out.append(ResolvedGoal(beat, None, None, label))
            continue
        if beat.goal_prim is not None:
            point, why = prim_top(stage, beat.goal_prim, frame, affordances, time)
            node = None if point is None else affordances.node_at(point, 1e-6)
            point = prim_top.where if point is None else point
        else:
            point = _to_canonical(beat.goal, frame)
            node, why = _locate(point, affordances, query)
        if node is None:
            near = _nearest_hint(affordances, reach, point, frame)
            raise InputError(source, f"{prefix}: {why}{near}")
        if not reach[node]:
            near = _nearest_hint(affordances, reach, affordances.nodes[node], frame)
            whence = "the start" if not out or all(g.node is None for g in out) else "the previous goal"
            raise InputError(source, f"{prefix}: no route from {whence} (jumps reach {affordances.config.jump_up:.2g} m up, "
                                     f"{affordances.config.jump_down:.2g} m down){near}")
        out.append(ResolvedGoal(beat, affordances.nodes[node].copy(), int(node), label))
        reach = affordances.reachable_from(int(node))
    return out


def _nearest_hint(affordances: Affordances, reach: np.ndarray, point, frame) -> str:
    if point is None or not reach.any():
        return ""
    node = affordances.nearest_node(point, among=reach)
    return f"; nearest reachable spot: {_stage_point(affordances.nodes[node], frame)}"


# ---------------------------------------------------------------------- planning


@dataclass(frozen=True)
class WanderConfig:
    """How a wandering pet (no direction given) picks its goals.

    The rests are the training corpus's own (96 clips of its training rooms, still = slower than
    a slow walk, session 11): its cats rest 3.1-4.5 s between two walks (middle half) and every
    clip starts still (median 3.4 s), so a wandering cat rests as the cats it learnt from. Its
    walks are longer than the corpus's bouts (0.8-1.9 m, middle half), which the model steps
    through worse: with those as ``distance``, the bedroom's raw planted share while moving fell
    from 0.78 to 0.63 and 8 % of its runs glided.

    Attributes:
        distance: (min, max) metres (x body scale) from the pet to its next goal.
        rest: (min, max) seconds it stays at each goal before it picks the next one, drawn
            uniformly. A rest is a whole number of chained clips, the nearest to the seconds
            drawn; 0 (under half a clip) leaves only the one clip an arrival behaviour (sit,
            lie, ...) settles in.
        rest_first: the shot starts with a rest too (False: it sets off at once).

    Example:
        >>> WanderConfig(rest=(0.0, 0.0)).rest
        (0.0, 0.0)
        >>> WanderConfig(rest=(5.0, 2.0))
        Traceback (most recent call last):
            ...
        pets_usd.core.errors.ConfigError: rest 5,2: expected seconds MIN,MAX with 0 <= MIN <= MAX <= 60
    """

    distance: tuple[float, float] = (1.0, 4.0)
    rest: tuple[float, float] = (3.1, 4.5)
    rest_first: bool = True

    def __post_init__(self):
        (d0, d1), (r0, r1) = self.distance, self.rest
        if not 0 < d0 <= d1 <= 100:
            raise ConfigError("distance", f"{d0:g},{d1:g}", "metres MIN,MAX with 0 < MIN <= MAX <= 100")
        if not 0 <= r0 <= r1 <= 60:
            raise ConfigError("rest", f"{r0:g},{r1:g}", "seconds MIN,MAX with 0 <= MIN <= MAX <= 60")


@dataclass
class _State:
    beat: int = 0
    spent: int = 0
    budget: int | None = None
    hold: int | None = None
    arrived: bool = False
    goals: list = field(default_factory=list)
    rng: np.random.Generator | None = None
    last: np.ndarray | None = None
    label: str | None = None
    rest: str | None = None  # the arrival behaviour of the last beat held (kept once the direction is played out)
    stop: bool = True  # the last goal given is a spot the pet stops at (not a waypoint it walks on past)
    heading: float | None = None  # the heading to arrive with at the last goal given (None: the way it goes)


class GoalPlanner:
    """Per-clip goals for the sampler: ``planner(sample_index, clip_index, root_pose [4, 4])`` gives each
    clip's goal as :func:`~pets_usd.generate.sampling.sample_motions` takes it (:meth:`__call__`).

    Args:
        affordances: the scene's surfaces and graph.
        goals: resolved beats (:func:`resolve_direction`); empty = wander.
        clip_seconds: length of one model clip (T / fps): a clip's goal is where to be at its end,
            so waypoints lie one ``clip_seconds`` of walking ahead.
        advance_seconds: how far each chained clip moves the shot on (the sampler keeps
            :func:`~pets_usd.generate.sampling.chain_stride` of each clip's T steps); counts of
            clips (waits, arrival budgets) are in these. None: ``clip_seconds``.
        body_scale: the pet's ``Skeleton.body_scale`` (speeds and tolerances scale with it).
        seed: wandering seed.
        wander: pick new reachable goals when the beats are done (default: only without beats).
        arrive: distance (metres, x body scale) within which a goal counts as reached.
        query: the scene's :class:`~pets_usd.generate.scene_query.SceneQuery`; with it a walking
            waypoint is pulled back along the route until the straight line to it is clear of
            furniture (the model heads straight for its goal and does not steer round what is in
            the way).
        wandering: how wandering goals are picked.
    """

    def __init__(self, affordances: Affordances, goals: list[ResolvedGoal], clip_seconds: float, body_scale: float = 1.0,
                 seed: int = 0, wander: bool | None = None, arrive: float = ARRIVE, advance_seconds: float | None = None,
                 query=None, wandering: WanderConfig = WanderConfig()):
        self.affordances = affordances
        self.query = query
        self.goals = list(goals)
        self.clip_seconds = float(clip_seconds)
        self.advance_seconds = float(clip_seconds if advance_seconds is None else advance_seconds)
        self.scale = float(body_scale)
        self.seed = int(seed)
        self.wander = (not self.goals) if wander is None else bool(wander)
        self.wandering = wandering
        self.arrive = arrive * self.scale
        self._states: dict[int, _State] = {}
        self.log: dict[int, list[tuple[int, np.ndarray | None, str | None]]] = {}

    # -- the sampler's callables ------------------------------------------------------
    def __call__(self, sample_index: int, clip_index: int,
                 root_pose: np.ndarray) -> tuple[np.ndarray, int, float | None, bool] | None:
        """The clip's goal: (canonical position [3], behaviour id of :data:`BEHAVIOURS`, the heading to arrive
        with (radians: a jump's take-off faces its landing; None: the way the pet goes), whether the
        pet stops there), or None (no goal). A goal the pet walks on past is a waypoint along the
        route, one clip ahead; the others are spots it stops at (a beat's, a jump's take-off or landing)."""
        goal, label = self._next(sample_index, clip_index, np.asarray(root_pose, dtype=np.float64))
        self.log.setdefault(sample_index, []).append((clip_index, None if goal is None else goal.copy(), label))
        if goal is None:
            return None
        st = self._states[sample_index]
        return goal, BEHAVIOURS.index(label) if label in BEHAVIOURS else 0, st.heading, st.stop

    def behavior(self, sample_index: int, clip_index: int, root_pose: np.ndarray) -> str | None:
        """The behaviour label wanted at the end of the clip the last ``__call__`` planned for this sample."""
        st = self._states.get(sample_index)
        return None if st is None else st.label

    # -- planning ------------------------------------------------------------------------
    def _speed(self, behavior: str | None) -> float:
        return (TROT_SPEED if behavior == "trot" else WALK_SPEED) * self.scale

    def _state(self, s: int, clip: int) -> _State:
        if clip == 0 or s not in self._states:
            st = _State(goals=list(self.goals), rng=np.random.default_rng([self.seed, s, 0x77616E64]))
            if self.wander and not self.goals and self.wandering.rest_first:
                st.goals.append(ResolvedGoal(Beat(wait=self._rest_seconds(st)), None, None, "wander rest"))
            self._states[s] = st
        return self._states[s]

    def _rest_seconds(self, st: _State) -> float:
        """A wandering rest: seconds drawn from :attr:`WanderConfig.rest`, as the nearest whole number of clips."""
        return round(float(st.rng.uniform(*self.wandering.rest)) / self.advance_seconds) * self.advance_seconds

    def _next(self, s: int, clip: int, pose: np.ndarray) -> tuple[np.ndarray | None, str | None]:
        st = self._state(s, clip)
        st.stop, st.heading = True, None
        pos = pose[:3, 3]
        for _ in range(len(st.goals) + 2):
            if st.beat >= len(st.goals):
                if not self.wander:  # the direction is played out: stay at the last spot, as the last beat left it
                    st.label = (st.rest or "idle") if st.last is not None else None
                    return (None if st.last is None else st.last.copy()), st.label
                st.goals.append(self._wander_goal(st, pos))
            g = st.goals[st.beat]
            beat = g.beat
            if g.position is None:  # stay here: a wait or a behaviour in place
                if st.hold is None:
                    st.hold = max(1, self._clips(beat.wait)) if (beat.wait or beat.behavior) else 0
                    st.last = pos.copy()
                if st.hold > 0:
                    st.hold -= 1
                    st.label = beat.behavior or "idle"
                    st.rest = st.label if st.label in ARRIVAL_BEHAVIOURS else None
                    return st.last.copy(), st.label
                self._advance(st)
                continue
            if not st.arrived:
                if st.budget is None:
                    route = self._route(pos, g)
                    if self.query is not None:
                        g = st.goals[st.beat] = self._footing(g, route)
                    seconds = (route_seconds(self.affordances, route, self._speed(beat.behavior), self.advance_seconds)
                               if route else float(np.linalg.norm(pos - g.position)) / self._speed(beat.behavior))
                    st.budget = math.ceil(seconds / self.advance_seconds) + 3
                dist = float(np.linalg.norm(pos - g.position))
                if dist > self.arrive and st.spent < st.budget:
                    st.spent += 1
                    point, label, st.stop, st.heading = self._waypoint(pos, g)
                    st.label = label
                    st.last = g.position.copy()
                    return point, label
                st.arrived = True
                post = beat.behavior in ARRIVAL_BEHAVIOURS
                st.rest = beat.behavior if post else None
                st.hold = self._clips(beat.wait) if beat.wait else (1 if post else 0)
            if st.hold > 0:
                st.hold -= 1
                st.label = beat.behavior if beat.behavior in ARRIVAL_BEHAVIOURS else "idle"
                st.last = g.position.copy()
                return g.position.copy(), st.label
            self._advance(st)
        return (None if st.last is None else st.last.copy()), st.label

    def _clips(self, seconds: float) -> int:
        """Chained clips that cover ``seconds`` (a whole number of clips' seconds gives that number)."""
        return math.ceil(seconds / self.advance_seconds - 1e-6)

    @staticmethod
    def _advance(st: _State) -> None:
        st.beat += 1
        st.spent, st.budget, st.hold, st.arrived = 0, None, None, False

    def _route(self, pos: np.ndarray, g: ResolvedGoal) -> list[int] | None:
        # wandering walks (the model does not land jumps yet: no jump_up reached its top in session 5),
        # except down off a raised surface
        return self.affordances.route(self.affordances.nearest_node(pos), g.node, walk_only=not g.jumps)

    def _waypoint(self, pos: np.ndarray, g: ResolvedGoal) -> tuple[np.ndarray, str, bool, float | None]:
        """The point one clip along the route to ``g`` (a jump's landing ends it), the clip's label,
        whether the pet stops there (``g``'s spot, a jump's take-off or landing; not a point on the
        way), and the heading to arrive with (a take-off's: towards its landing; else None)."""
        aff = self.affordances
        route = self._route(pos, g)
        gait = g.beat.behavior if g.beat.behavior in ("walk", "trot") else "walk"
        if not route or len(route) < 2:
            return g.position.copy(), gait, True, None
        pts = aff.nodes[route]
        pts[-1] = g.position  # the spot it stops at (:meth:`_footing`)
        kinds = aff.route_edge_kinds(route)
        step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        budget = self._speed(g.beat.behavior) * self.clip_seconds
        travelled = 0.0
        for k, (d, kind) in enumerate(zip(step, kinds)):
            if kind == JUMP:
                land = self._landing(pts, kinds, k)
                if travelled < 0.3 * budget:  # close to the take-off: this clip jumps
                    return pts[land].copy(), "jump_up" if pts[k + 1, 1] > pts[k, 1] else "jump_down", True, None
                face = pts[land] - pts[k]
                return pts[k].copy(), gait, True, float(np.arctan2(face[0], face[2]))  # walk to the take-off first
            if travelled + d >= budget:  # the point on this edge one clip of walking along the route
                break
            travelled += d
        point = self._in_sight(pos, pts, kinds, budget)
        return point, gait, bool(np.allclose(point, pts[-1])), None

    def _footing(self, g: ResolvedGoal, route: list[int] | None) -> ResolvedGoal:
        """``g`` with its spot moved, by at most :data:`FOOTING_SHIFT`, to the nearest spot where the pet
        arriving along ``route`` has its whole footprint on the spot's surface
        (:meth:`~pets_usd.generate.scene_query.SceneQuery.check_start`), when it has not there: a spot
        at a surface's edge left paws over it, and the clean-up dropped the pet off a seat it had
        reached. Unchanged where no such spot is near."""
        if g.position is None or not route:
            return g
        pts = self.affordances.nodes[route]
        back = pts[0]
        for q in pts[::-1]:  # the heading it arrives with: from the route 0.3 m before the spot
            back = q
            if np.hypot(*(q[[0, 2]] - g.position[[0, 2]])) >= 0.3 * self.scale:
                break
        d = g.position - back
        if np.hypot(d[0], d[2]) < 1e-6:
            return g
        yaw = float(np.arctan2(d[0], d[2]))
        reach = FOOTING_SHIFT * self.scale
        grid = np.linspace(-reach, reach, 7)
        offsets = np.array([(x, z) for x in grid for z in grid if np.hypot(x, z) <= reach + 1e-9])
        offsets = offsets[np.argsort(np.hypot(offsets[:, 0], offsets[:, 1]), kind="stable")]
        tol = self.affordances.config.step
        for dx, dz in offsets:
            spot = g.position + np.array([dx, 0.0, dz])
            check = self.query.check_start(spot, yaw)
            if check.ok and abs(check.support_height - g.position[1]) <= tol:
                if dx == 0.0 and dz == 0.0:
                    return g
                return replace(g, position=np.array([spot[0], check.support_height, spot[2]]))
        return g

    def _landing(self, pts: np.ndarray, kinds, k: int) -> int:
        """The route point a jump from ``pts[k]`` (route step ``k`` a jump) lands on: the farthest
        of the walk steps after its landing cell (on the rim of the surface) that stays within
        :attr:`~pets_usd.generate.affordances.AffordanceConfig.jump_reach` of the take-off, so the
        pet lands inside the surface, towards its goal, rather than on its edge."""
        reach = self.affordances.config.jump_reach
        land = k + 1
        while (land + 1 < len(pts) and kinds[land] != JUMP
               and np.hypot(*(pts[land + 1, [0, 2]] - pts[k, [0, 2]])) <= reach):
            land += 1
        return land

    def _along(self, pts: np.ndarray, kinds, distance: float) -> np.ndarray:
        """The point ``distance`` along a route's walk edges (its end, or the take-off of a jump)."""
        travelled = 0.0
        for k in range(len(pts) - 1):
            d = float(np.linalg.norm(pts[k + 1] - pts[k]))
            if kinds[k] == JUMP:
                return pts[k].copy()
            if travelled + d >= distance:
                return pts[k] + (distance - travelled) / max(d, 1e-9) * (pts[k + 1] - pts[k])
            travelled += d
        return pts[-1].copy()

    def _in_sight(self, pos: np.ndarray, pts: np.ndarray, kinds, budget: float) -> np.ndarray:
        """The farthest of the points at 1, 3/4, 1/2, 1/4 of ``budget`` along the route that a straight
        walk from ``pos`` reaches without meeting furniture (none clear: the first)."""
        first = self._along(pts, kinds, budget)
        if self.query is None:
            return first
        for share in (1.0, 0.75, 0.5, 0.25):
            point = first if share == 1.0 else self._along(pts, kinds, share * budget)
            if self._clear(pos, point):
                return point
        return first

    def _clear(self, pos: np.ndarray, point: np.ndarray) -> bool:
        """No face between ``pos`` and ``point`` at paw and body height above ``point``'s surface, on
        the centre line and half a body width to each side."""
        d = np.array([point[0] - pos[0], 0.0, point[2] - pos[2]])
        length = float(np.linalg.norm(d))
        if length < 1e-6:
            return True
        d /= length
        side = np.array([d[2], 0.0, -d[0]])
        s = self.scale
        origins = np.array([[pos[0], point[1] + h * s, pos[2]] + w * s * side
                            for h in (0.06, 0.16) for w in (-0.06, 0.0, 0.06)])
        _, dist = self.query.first_hits(origins, np.tile(d, (len(origins), 1)), max_distance=length)
        return bool(np.all(dist >= length))

    def _wander_goal(self, st: _State, pos: np.ndarray) -> ResolvedGoal:
        """A seeded random spot :attr:`WanderConfig.distance` away that the pet reaches by walking, with a
        random arrival behaviour and a rest there; on a raised surface (a seat, a bed: more ground than
        it holds lies lower than a step below it, by a route with jumps), a spot on that lower ground,
        reached by jumping down."""
        aff = self.affordances
        here = aff.nearest_node(pos)
        walk = aff.reachable_from(here, walk_only=True)
        lower = aff.reachable_from(here) & (aff.nodes[:, 1] < aff.nodes[here, 1] - aff.config.step)
        down = bool(lower.sum() > walk.sum())
        ids = np.flatnonzero(lower if down else walk)
        d = np.linalg.norm(aff.nodes[ids] - pos, axis=1)
        near, far = self.wandering.distance
        ring = ids[(d >= near * self.scale) & (d <= far * self.scale)]
        pick = int(st.rng.choice(ring if len(ring) else ids))
        behavior = str(st.rng.choice(np.array(["idle", "sit", "lie", "groom", "walk", "trot"])))
        beat = Beat(goal=None, behavior=behavior, wait=self._rest_seconds(st))
        return ResolvedGoal(beat, aff.nodes[pick].copy(), pick, f"wander {pick}", jumps=down)


# ---------------------------------------------------------------------- one call for generate()


@dataclass
class ShotPlan:
    """What :func:`plan_shot` made for a generation.

    Attributes:
        planner: the per-clip goals callable (None when neither directed nor wandering).
        goals: the resolved beats (empty when wandering).
        shot_goals: the beats as :class:`pets_usd.usd.shot.ShotGoal` for ``/Shot/Goals`` (stage units).
        affordances: the scene's affordances.
        from_cache: whether the affordances came from the cache.
    """

    planner: GoalPlanner | None
    goals: list[ResolvedGoal]
    shot_goals: list
    affordances: Affordances | None
    from_cache: bool = False


def plan_shot(stage, scene_label: str, query, skeleton, start_pose: np.ndarray, direction: Direction | None,
              frame, clip_seconds: float, seed: int, wander: bool = True, scene_key: str | None = None,
              time=None, advance_seconds: float | None = None, wandering: WanderConfig = WanderConfig()) -> ShotPlan:
    """Affordances (cached under ``scene_key``), the direction resolved and checked, and its planner.

    Raises:
        InputError: a bad goal (see :func:`resolve_direction`); nothing has been written.
    """
    from pets_usd.generate.affordances import cached_affordances
    from pets_usd.usd.shot import ShotGoal

    directed = direction is not None and len(direction.beats) > 0
    if not directed and not wander:
        return ShotPlan(None, [], [], None)
    aff, hit = cached_affordances(query, scene_key, skeleton.body_scale)
    if aff.num_nodes == 0:
        if directed:
            raise InputError(scene_label, "the scene has no surface a pet can stand on, so goals cannot be reached")
        return ShotPlan(None, [], [], aff, hit)
    goals = resolve_direction(direction, aff, query, stage, frame, start_pose, scene_label, time) if directed else []
    planner = GoalPlanner(aff, goals, clip_seconds, skeleton.body_scale, seed, wander=None if directed else True,
                          advance_seconds=advance_seconds, query=query, wandering=wandering)
    shot_goals, where = [], start_pose[:3, 3]
    for i, g in enumerate(goals):
        where = g.position if g.position is not None else where
        # a point goal is authored where it was placed (a TD's edit survives a round trip); a prim
        # goal where its top surface was found
        p = np.asarray(g.beat.goal, dtype=np.float64) if g.beat.goal is not None else \
            (frame.canonical_to_stage() @ np.append(where, 1.0))[:3]
        shot_goals.append(ShotGoal(tuple(float(v) for v in p), i, g.beat.behavior or "", float(g.beat.wait),
                                   g.beat.goal_prim or "", g.position is None))
    return ShotPlan(planner, goals, shot_goals, aff, hit)
