"""Behaviour choice from what the room affords, and collision-free paths on support surfaces.

At each decision the planner lists what the cat *can* do where it stands: walk or trot
to a reachable spot of its surface (A* over the surface's free grid, then shortcut and
rounded), jump up onto a higher surface within reach, jump down to a lower one, turn,
sit, lie, groom, idle; it draws one with weights that favour moving between surfaces,
and builds it with :class:`~pets_usd.synth.behaviours.ClipBuilder`.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, fields

import numpy as np

from pets_usd.core.geometry.rotations import turn_ways, wrap_angle
from pets_usd.synth.behaviours import JUMP_TWIST, WALK_TWIST
from pets_usd.synth.gait import GALLOP, STALK, TROT, WALK
from pets_usd.synth.surfaces import STAND_PAW_RECT, TURN_BODY_RECT, SurfaceMap, surface_map

JUMP_UP_RANGE = (0.2, 1.0)  # height gain (metres) a cat jumps up in one go here
JUMP_DOWN_RANGE = (0.2, 1.25)
JUMP_REACH = (0.35, 1.1)  # horizontal take-off to landing distance (metres)
GAIT_ACCEL = {"gallop": 6.0}  # m/s^2 a cat speeds up and corners with (walks, trots and stalks: 2)


@dataclass(frozen=True)
class PlannerConfig:
    """Weights of behaviours (relative), their speeds (m/s), walk lengths (m) and durations (seconds).

    Locomotion dominates (a cat in a room mostly goes somewhere): walks of 1 m or more, trots
    and gallops of 1.5 / 2 m or more on the floor, slow crouched stalks, walks along an edge
    of a piece of furniture; a jump is preceded by a hesitation (a still crouch, looking) with
    probability ``hesitate``. A walk sets off roughly forwards (its goal within 0.7 rad of
    the heading) with probability ``set_off_ahead``; otherwise its goal is anywhere reachable
    and the cat first turns towards it, so goals to the side and behind appear in the data.
    ``end_creep`` keeps :meth:`~pets_usd.synth.behaviours.ClipBuilder.walk_path`'s profile that
    creeps the first and last 0.1 m of each walk for 2.1 s, which the shipped checkpoint's corpus
    has (``pets-usd synth --no-end-creep``: set-offs and stops of constant acceleration).
    """

    w_walk: float = 5.0
    w_trot: float = 2.5
    w_gallop: float = 1.2
    w_stalk: float = 1.0
    w_edge: float = 2.0
    w_jump_up: float = 6.0
    w_jump_down: float = 4.0
    w_turn: float = 0.3
    w_idle: float = 0.4
    w_sit: float = 0.5
    w_lie: float = 0.25
    w_groom: float = 0.3
    walk_speed: tuple[float, float] = (0.5, 0.9)
    trot_speed: tuple[float, float] = (1.1, 1.8)
    gallop_speed: tuple[float, float] = (2.2, 3.0)
    stalk_speed: tuple[float, float] = (0.15, 0.3)
    min_walk: float = 1.0
    min_trot: float = 1.5
    min_gallop: float = 2.0
    hesitate: float = 0.4
    hesitation: tuple[float, float] = (0.4, 1.0)
    hold: tuple[float, float] = (0.6, 1.8)
    set_off_ahead: float = 0.4
    end_creep: bool = True

    def __post_init__(self) -> None:
        from pets_usd.core.config import check_at_least

        for name in BEHAVIOUR_WEIGHTS:
            check_at_least(f"w_{name}", getattr(self, f"w_{name}"), 0.0)


#: The behaviours :class:`PlannerConfig` weighs (its ``w_<name>`` fields).
BEHAVIOUR_WEIGHTS = tuple(f.name[2:] for f in fields(PlannerConfig) if f.name.startswith("w_"))


class RoomPlanner:
    """Per-room cache of surface maps and grids, and the path / jump searches."""

    def __init__(self, room, cell: float = 0.05, scale: float = 1.0):
        self.room = room
        self.cell = cell
        self.scale = float(scale)
        self.maps: dict[str, SurfaceMap] = {s.name: surface_map(room, s, scale=self.scale) for s in room.surfaces}
        self._grids: dict[str, tuple] = {}

    def grid(self, name: str):
        if name not in self._grids:
            self._grids[name] = self.maps[name].grid(self.cell)
        return self._grids[name]

    # ----------------------------------------------------------------- poses
    def random_pose(self, rng, name: str, tries: int = 200):
        """A random valid (xz, yaw) on surface ``name``, or None."""
        m = self.maps[name]
        s = m.surface
        for _ in range(tries):
            xz = s.to_world(np.array([rng.uniform(s.lo[0], s.hi[0]), rng.uniform(s.lo[1], s.hi[1])]))
            yaw = rng.uniform(-np.pi, np.pi)
            if m.pose_ok(xz[None], np.array([yaw]), paw_rect=STAND_PAW_RECT)[0]:
                return xz, float(yaw)
        return None

    # ----------------------------------------------------------------- paths
    def path(self, name: str, start: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
        """A collision-free rounded path [P, 2] on surface ``name`` from ``start`` to ``goal``, or None."""
        free, xs, zs = self.grid(name)
        if not free.any():
            return None
        surf = self.maps[name].surface
        si, gi = self._cell(surf.to_local(start), xs, zs), self._cell(surf.to_local(goal), xs, zs)
        if si is None or gi is None or not free[gi]:
            return None
        free = free.copy()
        free[si] = True
        cells = _astar(free, si, gi)
        if cells is None:
            return None
        pts = np.array([[xs[i], zs[j]] for i, j in cells])
        pts[0], pts[-1] = surf.to_local(start), surf.to_local(goal)
        pts = _shortcut(pts, free, xs, zs, self.cell)  # in the surface's own frame, where the grid lies
        pts = _smooth_path(surf.to_world(pts))
        pts[0], pts[-1] = start, goal
        # every pose along the path must fit (paws on, body clear), heading along the path
        dense = _resample(pts, 0.03)
        dd = np.gradient(dense, axis=0)
        heading = np.arctan2(dd[:, 0], dd[:, 1])
        arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))]
        ends = (arc < 0.1) | (arc > arc[-1] - 0.1)  # paws settle at home where the walk starts and stops
        m = self.maps[name]
        if not (m.pose_ok(dense[~ends], heading[~ends]).all()
                and m.pose_ok(dense[ends], heading[ends], paw_rect=STAND_PAW_RECT).all()):
            return None
        return pts

    def edge_path(self, rng, name: str, start: np.ndarray, inset: float = 0.12) -> np.ndarray | None:
        """A walk along an edge of surface ``name``: to the far end of a line ``inset`` (x scale) inside its
        longer side nearest the cat, or None when that does not fit."""
        s = self.maps[name].surface
        loc = s.to_local(start)
        (x0, z0), (x1, z1) = s.lo, s.hi
        d = inset * self.scale + 0.085 * self.scale
        if x1 - x0 >= z1 - z0:  # long axis x: run along z = z0 + d or z1 - d
            z = z0 + d if abs(loc[1] - z0) < abs(loc[1] - z1) else z1 - d
            far = x1 - 0.3 if loc[0] < (x0 + x1) / 2 else x0 + 0.3
            line = [loc, np.array([loc[0], z]), np.array([far, z])]
        else:
            x = x0 + d if abs(loc[0] - x0) < abs(loc[0] - x1) else x1 - d
            far = z1 - 0.3 if loc[1] < (z0 + z1) / 2 else z0 + 0.3
            line = [loc, np.array([x, loc[1]]), np.array([x, far])]
        if np.linalg.norm(line[2] - line[1]) < 0.5:
            return None
        goal = s.to_world(line[2])
        path = self.path(name, start, goal)
        return path

    def _cell(self, xz, xs, zs):
        i = int(round((xz[0] - xs[0]) / self.cell))
        j = int(round((xz[1] - zs[0]) / self.cell))
        if 0 <= i < len(xs) and 0 <= j < len(zs):
            return (i, j)
        return None

    def random_goal(self, rng, name: str, start: np.ndarray, min_dist: float, tries: int = 20,
                    ahead_of: float | None = None):
        """A reachable goal at least ``min_dist`` away with its path, or None.

        With ``ahead_of`` (a heading), goals are drawn within 0.7 rad of it, so the cat sets
        off without turning on the spot.
        """
        free, xs, zs = self.grid(name)
        surf = self.maps[name].surface
        cells = np.argwhere(free)
        if ahead_of is not None and len(cells):
            d = surf.to_world(np.stack([xs[cells[:, 0]], zs[cells[:, 1]]], -1)) - start
            off = wrap_angle(np.arctan2(d[:, 0], d[:, 1]) - ahead_of)
            cells = cells[np.abs(off) < 0.7]
        if len(cells) == 0:
            return None
        for _ in range(tries):
            i, j = cells[rng.integers(len(cells))]
            goal = surf.to_world(np.array([xs[i], zs[j]]))
            if np.linalg.norm(goal - start) < min_dist:
                continue
            p = self.path(name, start, goal)
            if p is not None:
                return p
        return None

    def turn_to(self, name: str, xz: np.ndarray, yaw: float, target: float, threshold: float = WALK_TWIST) -> int | None:
        """Direction (+1 anticlockwise, -1 clockwise, 0 no turn in place) to face ``target`` from ``yaw``.

        A turn in place is needed when the headings differ by more than ``threshold``; it is
        allowed when every heading swept fits on surface ``name``. Shorter way first; None if
        neither way fits.
        """
        ways = turn_ways(target - yaw)
        if abs(ways[0]) <= threshold:
            return 0
        m = self.maps[name]
        for d in ways:
            yaws = yaw + np.linspace(0, d, max(3, int(abs(d) / 0.15)))
            if m.pose_ok(np.repeat(np.asarray(xz)[None], len(yaws), 0), yaws, paw_rect=STAND_PAW_RECT,
                         body_rect=TURN_BODY_RECT).all():
                return int(np.sign(d))
        return None

    # ----------------------------------------------------------------- jumps
    def jump_options(self, rng, name: str, start: np.ndarray, up: bool, tries: int = 40, yaw0: float = 0.0):
        """Candidate jumps from surface ``name``: list of (approach path or None, take-off xz, landing xz, surface).

        Jumps start where the cat stands when that works, else cross an edge of the higher
        surface roughly at right angles: a jump up lands 22 to 40 cm inside an edge of the
        target, a jump down takes off 20 to 30 cm inside an edge of the current surface, and
        the spot off the edge is 0.3 to 0.7 m from it. Take-off and landing poses must fit, the ballistic
        arc must clear every box, and the take-off spot must be reachable on foot.
        """
        here = self.maps[name]
        h0 = here.surface.height
        lo, hi = JUMP_UP_RANGE if up else JUMP_DOWN_RANGE
        targets = [m for m in self.maps.values()
                   if m.surface.name != name and lo <= (m.surface.height - h0) * (1 if up else -1) <= hi]
        out = []
        for m in targets:
            edge_rect = m.surface if up else here.surface
            found = False
            for i in range(tries // 2):  # first: jump from where the cat stands, mostly ahead
                ang = yaw0 + rng.uniform(-0.35, 0.35) if i % 2 == 0 else rng.uniform(-np.pi, np.pi)
                land = start + rng.uniform(*JUMP_REACH) * np.array([np.sin(ang), np.cos(ang)])
                yaw = np.array([ang])
                if (m.surface.contains(land) and m.pose_ok(land[None], yaw, paw_rect=STAND_PAW_RECT)[0]
                        and here.pose_ok(start[None], yaw, paw_rect=STAND_PAW_RECT)[0]
                        and self.arc_clear(start, land, h0, m.surface.height)):
                    out.append((None, start.copy(), land, m.surface))
                    found = True
                    break
            if found:
                continue
            for _ in range(tries):
                side = int(rng.integers(4))
                normal = np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]])[side]
                x0, z0 = edge_rect.lo
                x1, z1 = edge_rect.hi
                depth = rng.uniform(0.22, 0.4) if up else rng.uniform(0.2, 0.3)
                along = rng.uniform(0.0, 1.0)
                if side < 2:
                    x = x0 + depth if side == 0 else x1 - depth
                    p = np.array([x, z0 + along * (z1 - z0)])
                else:
                    z = z0 + depth if side == 2 else z1 - depth
                    p = np.array([x0 + along * (x1 - x0), z])
                p, normal = edge_rect.to_world(p), edge_rect.direction(normal)  # the edge rectangle may be turned
                ang = np.arctan2(normal[0], normal[1]) + rng.uniform(-0.3, 0.3)
                direction = np.array([np.sin(ang), np.cos(ang)])
                # the spot off the edge is 0.3 to 0.7 m from it, so the body clears the furniture there
                dist = float(np.clip(depth + rng.uniform(0.3, 0.7), *JUMP_REACH))
                if up:  # p is the landing point, the jump heads into the target (against the normal)
                    direction, ang = -direction, ang + np.pi
                    land, take = p, p - dist * direction
                else:
                    take, land = p, p + dist * direction
                if not (here.surface.contains(take) and m.surface.contains(land)):
                    continue
                yaw = np.array([ang])
                if not (here.pose_ok(take[None], yaw, paw_rect=STAND_PAW_RECT)[0]
                        and m.pose_ok(land[None], yaw, paw_rect=STAND_PAW_RECT)[0]):
                    continue
                if not self.arc_clear(take, land, h0, m.surface.height):
                    continue
                if np.linalg.norm(take - start) < 0.05:
                    approach = None
                else:
                    approach = self._run_up(name, start, take, ang)
                    if approach is None:
                        continue
                out.append((approach, take, land, m.surface))
                break
        return out

    def _run_up(self, name: str, start: np.ndarray, take: np.ndarray, yaw: float, length: float = 0.3):
        """A path to ``take`` whose last ``length`` metres run straight along ``yaw`` (no turn before the jump)."""
        d = np.array([np.sin(yaw), np.cos(yaw)])
        pre = take - length * d
        m = self.maps[name]
        if np.linalg.norm(pre - start) > 0.1 and m.surface.contains(pre):
            head = self.path(name, start, pre)
            if head is not None:
                straight = pre[None] + np.linspace(0, length, 16)[1:, None] * d[None]
                if m.pose_ok(straight[:-3], np.full(len(straight) - 3, yaw)).all():
                    # smoothed across the join, so the walk does not corner sharply where the run-up starts
                    return _smooth_path(np.vstack([head, straight[1:]]), sigma=0.05)
        return self.path(name, start, take)

    def arc_clear(self, take, land, h0: float, h1: float, radius: float = 0.22, fps: float = 30.0) -> bool:
        """Whether the jump's ballistic path (:func:`~pets_usd.synth.behaviours.jump_arc`) clears every box.

        At each sample the cat is a column of ``radius`` around the root from its lowest point
        (the paws: the arc in flight, the support during push and absorb) up 0.35 m.
        """
        from pets_usd.synth.behaviours import jump_arc

        d = land - take
        dist = float(np.linalg.norm(d))
        arc = jump_arc(h0, h1, dist, fps * 2)
        t, s, y = arc["t"], arc["s"], arc["y"]
        low = np.where(t < arc["t_push"], h0, np.where(t < arc["t_push"] + arc["t_flight"], y, h1))
        xz = take[None] + s[:, None] * (d / max(dist, 1e-9))[None]
        radius, column = radius * self.scale, 0.35 * self.scale
        for _, b in self.room.boxes():
            q = b.to_local(xz)
            dx = np.maximum(np.maximum(b.lo[0] - q[:, 0], q[:, 0] - b.hi[0]), 0)
            dz = np.maximum(np.maximum(b.lo[2] - q[:, 1], q[:, 1] - b.hi[2]), 0)
            near = np.hypot(dx, dz) < radius
            hit = near & (b.hi[1] > low + 0.015) & (b.lo[1] < low + column)
            if hit.any():
                return False
        return True


def _heading(path: np.ndarray) -> float:
    """Heading (yaw) of a path's first 8 cm."""
    d = path[min(len(path) - 1, 4)] - path[0]
    return float(np.arctan2(d[0], d[1]))


def _astar(free: np.ndarray, start, goal):
    nx, nz = free.shape
    moves = [(-1, 0, 1.0), (1, 0, 1.0), (0, -1, 1.0), (0, 1, 1.0), (-1, -1, 1.414), (-1, 1, 1.414), (1, -1, 1.414), (1, 1, 1.414)]
    g = {start: 0.0}
    came = {}
    heap = [(0.0, start)]
    gx, gz = goal
    while heap:
        _, cur = heapq.heappop(heap)
        if cur == goal:
            path = [cur]
            while cur in came:
                cur = came[cur]
                path.append(cur)
            return path[::-1]
        ci, cj = cur
        base = g[cur]
        for di, dj, c in moves:
            ni, nj = ci + di, cj + dj
            if 0 <= ni < nx and 0 <= nj < nz and free[ni, nj]:
                ng = base + c
                if ng < g.get((ni, nj), np.inf):
                    g[(ni, nj)] = ng
                    came[(ni, nj)] = cur
                    heapq.heappush(heap, (ng + np.hypot(ni - gx, nj - gz), (ni, nj)))
    return None


def _line_free(a, b, free, xs, zs, cell) -> bool:
    n = int(np.ceil(np.linalg.norm(b - a) / (cell / 2))) + 1
    for u in np.linspace(0, 1, n):
        p = a + u * (b - a)
        i = int(round((p[0] - xs[0]) / cell))
        j = int(round((p[1] - zs[0]) / cell))
        if not (0 <= i < len(xs) and 0 <= j < len(zs) and free[i, j]):
            return False
    return True


def _shortcut(pts, free, xs, zs, cell):
    out = [pts[0]]
    i = 0
    while i < len(pts) - 1:
        j = len(pts) - 1
        while j > i + 1 and not _line_free(pts[i], pts[j], free, xs, zs, cell):
            j -= 1
        out.append(pts[j])
        i = j
    return np.array(out)


def _chaikin(pts, iterations: int):
    for _ in range(iterations):
        if len(pts) < 3:
            return pts
        q = 0.75 * pts[:-1] + 0.25 * pts[1:]
        r = 0.25 * pts[:-1] + 0.75 * pts[1:]
        mid = np.stack([q, r], 1).reshape(-1, 2)
        pts = np.vstack([pts[:1], mid[1:-1], pts[-1:]])
    return pts


def _smooth_path(pts, step: float = 0.02, sigma: float = 0.1):
    """Resample a polyline [P, 2] every ``step`` metres and smooth it with a Gaussian of ``sigma`` metres.

    The ends stay in place (odd reflection), so the curvature is bounded by about 1 / sigma.
    """
    dense = _resample(pts, step)
    if len(dense) < 3:
        return dense
    k = int(np.ceil(3 * sigma / step))
    w = np.exp(-0.5 * (np.arange(-k, k + 1) * step / sigma) ** 2)
    w /= w.sum()
    out = dense.copy()
    for dim in range(2):
        x = dense[:, dim]
        pad_l = 2 * x[0] - x[1 : k + 1][::-1]
        pad_r = 2 * x[-1] - x[-k - 1 : -1][::-1]
        if len(pad_l) < k or len(pad_r) < k:
            return dense
        out[:, dim] = np.convolve(np.r_[pad_l, x, pad_r], w, mode="valid")
    out[0], out[-1] = dense[0], dense[-1]
    return out


def _resample(pts, step):
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    arc = np.r_[0.0, np.cumsum(seg)]
    s = np.linspace(0, arc[-1], max(2, int(arc[-1] / step) + 1))
    return np.stack([np.interp(s, arc, pts[:, 0]), np.interp(s, arc, pts[:, 1])], -1)


def choose_and_build(builder, planner: RoomPlanner, rng, config: PlannerConfig, frames_left: int, banned=()) -> str:
    """Pick one behaviour the current spot affords (not in ``banned``) and append it; returns its name."""
    st = builder.state
    name = st.surface.name
    fps = builder.fps
    options = {
        "walk": config.w_walk,
        "trot": config.w_trot if st.surface.name == "floor" else 0.0,
        "gallop": config.w_gallop if st.surface.name == "floor" else 0.0,
        "stalk": config.w_stalk,
        "edge": config.w_edge if st.surface.name != "floor" else 0.0,
        "jump_up": config.w_jump_up,
        "jump_down": config.w_jump_down * (2.0 if name != "floor" else 0.0),
        "turn": config.w_turn,
        "idle": config.w_idle,
        "sit": config.w_sit,
        "lie": config.w_lie,
        "groom": config.w_groom,
    }
    last = builder.segments[-1].labels[-1] if builder.segments else None
    if last in ("idle", "sit", "lie", "groom"):  # after resting, a cat usually moves on
        for k in ("walk", "trot", "gallop", "stalk", "edge", "jump_up", "jump_down"):
            options[k] *= 3.0
        for k in ("idle", "sit", "lie", "groom"):
            options[k] *= 0.3
    if frames_left < 1.6 * fps:
        options["jump_up"] = options["jump_down"] = 0.0
    for k in banned:
        options[k] = 0.0
    while True:
        keys = [k for k, w in options.items() if w > 0]
        if not keys:
            builder.idle(1.0)
            return "idle"
        w = np.array([options[k] for k in keys])
        pick = keys[int(rng.choice(len(keys), p=w / w.sum()))]
        if _build(pick, builder, planner, rng, config):
            return pick
        options[pick] = 0.0


def _build(pick, b, planner: RoomPlanner, rng, config: PlannerConfig) -> bool:
    st = b.state
    name = st.surface.name
    scale = planner.scale
    if pick in ("walk", "trot", "gallop", "stalk"):
        gait, speeds, min_dist = {
            "walk": (WALK, config.walk_speed, config.min_walk),
            "trot": (TROT, config.trot_speed, config.min_trot),
            "gallop": (GALLOP, config.gallop_speed, config.min_gallop),
            "stalk": (STALK, config.stalk_speed, 0.5 * config.min_walk),
        }[pick]
        surf = planner.maps[name].surface
        if name != "floor":  # furniture is small: walk what there is
            min_dist = min(min_dist, 0.5 * max(surf.size))
        forwards = rng.random() < config.set_off_ahead
        for attempt in range(4):
            ahead = st.yaw if forwards and attempt < 2 else None
            path = planner.random_goal(rng, name, st.xz, min_dist * scale ** 0.5, ahead_of=ahead)
            if path is None:
                continue
            turn = planner.turn_to(name, st.xz, st.yaw, _heading(path))
            if turn is not None:
                # speeds follow dynamic similarity: v ~ sqrt(g h), so sqrt(scale) times the template's
                b.walk_path(path, gait.scaled(scale), rng.uniform(*speeds) * scale ** 0.5, turn_dir=turn,
                            accel=GAIT_ACCEL.get(pick, 2.0), end_creep=config.end_creep)
                return True
        return False
    if pick == "edge":
        path = planner.edge_path(rng, name, st.xz)
        if path is None:
            return False
        turn = planner.turn_to(name, st.xz, st.yaw, _heading(path))
        if turn is None:
            return False
        b.walk_path(path, WALK.scaled(scale), rng.uniform(*config.walk_speed) * scale ** 0.5, turn_dir=turn,
                    end_creep=config.end_creep)
        return True
    if pick in ("jump_up", "jump_down"):
        opts = planner.jump_options(rng, name, st.xz, up=(pick == "jump_up"), yaw0=st.yaw)
        for k in rng.permutation(len(opts)):
            approach, take, land, surf = opts[k]
            d = land - take
            if approach is None:
                turn = planner.turn_to(name, st.xz, st.yaw, float(np.arctan2(d[0], d[1])), JUMP_TWIST)
                if turn is None:
                    continue
                if rng.random() < config.hesitate:
                    b.idle(rng.uniform(*config.hesitation))
                b.jump(land, surf, pick, turn_dir=turn)
                return True
            turn = planner.turn_to(name, st.xz, st.yaw, _heading(approach))
            if turn is None:
                continue
            end_yaw = _heading(approach[::-1]) + np.pi
            turn2 = planner.turn_to(name, take, end_yaw, float(np.arctan2(d[0], d[1])), JUMP_TWIST)
            if turn2 is None:
                continue
            b.walk_path(approach, WALK.scaled(scale), rng.uniform(*config.walk_speed) * scale ** 0.5, turn_dir=turn,
                        end_creep=config.end_creep)
            if rng.random() < config.hesitate:  # stop at the edge, look, then go
                b.idle(rng.uniform(*config.hesitation))
            b.jump(land, surf, pick, turn_dir=turn2)
            return True
        return False
    if pick == "turn":
        m = planner.maps[name]
        for _ in range(10):
            delta = rng.choice([-1, 1]) * rng.uniform(0.6, 2.8)
            yaws = st.yaw + np.linspace(0, delta, 12)
            if m.pose_ok(np.repeat(st.xz[None], 12, 0), yaws, paw_rect=STAND_PAW_RECT, body_rect=TURN_BODY_RECT).all():
                b.turn(st.yaw + delta)
                return True
        return False
    hold = rng.uniform(*config.hold)
    if pick == "idle":
        b.idle(hold)
    elif pick == "sit":
        b.sit(hold)
    elif pick == "groom":
        b.sit(hold, groom=True)
    elif pick == "lie":
        b.lie(hold * 1.3)
    return True
