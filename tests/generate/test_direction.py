"""Direction files (JSON/YAML) round-trip and fail in one line naming the file and the beat; the planner
chains a long shot's beats in order with a pet that follows it, and wanders reproducibly without any."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pets_usd.core.errors import InputError
from pets_usd.generate.affordances import build_affordances
from pets_usd.generate.direction import Beat, Direction
from pets_usd.generate.goals import WALK_SPEED, GoalPlanner, WanderConfig, resolve_direction
from pets_usd.generate.scene_query import SceneQuery
from pets_usd.synth.rooms import generate_room, read_surfaces, room_to_stage
from pets_usd.usd.scene import read_scene_geometry
from pets_usd.usd.stage import StageFrame

BEATS = [{"goal_prim": "/World/sofa", "behavior": "jump_up"}, {"wait": 2}, {"goal": [1, 0, 2], "behavior": "lie"},
         {"behavior": "groom"}, {"goal": [0.5, 0, -1.25], "wait": 1.5}]


@pytest.mark.parametrize("suffix", [".json", ".yaml", ".yml"])
def test_direction_file_round_trips(tmp_path, suffix):
    d = Direction.from_data(BEATS)
    path = d.write(tmp_path / f"shot{suffix}")
    back = Direction.from_file(path)
    assert back == d and back.to_data() == d.to_data()
    assert back.beats[0] == Beat(None, "/World/sofa", "jump_up", 0.0)
    assert back.beats[1].wait == 2.0 and back.beats[2].goal == (1.0, 0.0, 2.0)
    with pytest.raises(Exception):
        d.write(path)  # never overwritten without force
    d.write(path, force=True)


BAD = [
    ('[{"goal": [1, 0]}]', "beat 1: goal [1, 0] is not three numbers"),
    ('[{"wait": 1}, {"behavior": "fly"}]', "beat 2: behaviour 'fly' is not one of"),
    ('[{"goal": [1, 0, 2], "goal_prim": "/A"}]', "beat 1: give goal or goal_prim, not both"),
    ('[{"wait": -2}]', "beat 1: wait -2 is not a number of seconds >= 0"),
    ('[{"goto": [1, 0, 2]}]', "beat 1: unknown key 'goto'"),
    ('[{"goal_prim": "World/sofa"}]', "beat 1: goal_prim 'World/sofa' is not an absolute prim path"),
    ('[{}]', "beat 1: empty beat"),
    ('[]', "a direction is a non-empty list of beats"),
    ('[{"goal": [1, 0, 2]}', "not valid JSON (line 1"),
]


@pytest.mark.parametrize("text, message", BAD, ids=[m.split(":")[0] + str(i) for i, (_, m) in enumerate(BAD)])
def test_bad_direction_files_fail_in_one_line_naming_file_and_beat(tmp_path, text, message):
    path = tmp_path / "beats.json"
    path.write_text(text)
    with pytest.raises(InputError) as err:
        Direction.from_file(path)
    line = str(err.value)
    assert "\n" not in line and line.startswith(str(path) + ": ") and message in line, line


def test_bad_yaml_and_missing_file(tmp_path):
    path = tmp_path / "beats.yaml"
    path.write_text("- goal: [1, 0, 2\n- wait: 2\n")
    with pytest.raises(InputError, match=r"beats.yaml: not valid YAML at line \d"):
        Direction.from_file(path)
    with pytest.raises(InputError, match="cannot read the direction file"):
        Direction.from_file(tmp_path / "none.json")


def test_waypoints_from_flags_keep_their_order():
    d = Direction.from_goals([("goal_prim", "/World/sofa"), ("goal", "1,0,2"), ("goal_prim", "/World/bed")], "sit")
    assert [b.describe() for b in d.beats] == ["goal prim /World/sofa", "goal 1,0,2", "goal prim /World/bed"]
    assert [b.behavior for b in d.beats] == [None, None, "sit"]
    with pytest.raises(InputError, match="goal '1,0': expected X,Y,Z"):
        Direction.from_goals([("goal", "1,0")])


# ---------------------------------------------------------------------- the planner over a long shot


@pytest.fixture(scope="module")
def room():
    r = generate_room(np.random.default_rng(5))
    stage = room_to_stage(r)
    query = SceneQuery(read_scene_geometry(stage))
    return r, stage, query, build_affordances(query)


def _follow(planner, clips: int, start: np.ndarray, sample: int = 0) -> list:
    """A pet that reaches every waypoint by the end of the clip (the ideal model)."""
    pose = np.eye(4)
    pose[:3, 3] = start
    out = []
    for c in range(clips):
        goal = planner(sample, c, pose)
        out.append((None, None) if goal is None else (goal[0].copy(), planner.behavior(sample, c, pose)))
        if goal is not None:
            pose[:3, 3] = goal[0]
    return out


def test_long_shot_chains_five_beats_in_order(room):
    _, stage, query, aff = room
    tables = [s for s in read_surfaces(stage) if "table" in s.name]
    t0, t1 = tables[0], tables[1]
    beats = [{"goal": [float(t0.centre[0]), t0.height, float(t0.centre[1])], "behavior": "jump_up"},
             {"wait": 3}, {"goal": [0.0, 0.0, 0.0], "behavior": "lie"},
             {"goal": [float(t1.centre[0]), t1.height, float(t1.centre[1])], "behavior": "sit"},
             {"goal": [0.5, 0.0, -0.5], "behavior": "trot"}]
    start = aff.nodes[aff.nearest_node(np.array([-0.5, 0.0, 0.5]))]
    pose = np.eye(4)
    pose[:3, 3] = start
    goals = resolve_direction(Direction.from_data(beats), aff, query, stage, StageFrame.from_stage(stage), pose, "room")
    clip_s = 64 / 30
    clips = math.ceil(60 / clip_s)  # a 60 s shot
    planner = GoalPlanner(aff, goals, clip_s)
    trail = _follow(planner, clips, start)
    # each goal is reached in order (the follower stands within the planner's arrival distance of
    # it), with its behaviour on arrival
    visits = []
    for k, g in enumerate(goals):
        if g.position is None:
            continue
        hit = [i for i, (p, _) in enumerate(trail) if p is not None and np.linalg.norm(p - g.position) <= planner.arrive]
        assert hit, f"beat {k + 1} never reached"
        visits.append(hit[0])
    assert visits == sorted(visits)
    labels = [lab for _, lab in trail]
    assert "jump_up" in labels[:visits[0] + 1]  # the table top is reached by a jump
    # the 3 s wait holds the spot for ceil(3 / 2.13) = 2 clips
    assert trail[visits[0] + 1][0] is not None and np.allclose(trail[visits[0] + 1][0], goals[0].position)
    # arrival behaviours follow the arrival clip; jumps are labelled only on the clips that jump
    assert labels[visits[1] + 1] == "lie" and labels[visits[2] + 1] == "sit"
    assert labels[-1] == "idle"  # played out: the pet stays at the last goal
    for (p, lab), prev in zip(trail, [start] + [p for p, _ in trail[:-1]]):
        if lab in ("jump_up", "jump_down"):
            assert abs(p[1] - prev[1]) > aff.config.step
    # a waypoint is never more than one clip's walk (or trot) ahead, except a jump's landing
    pts = [start] + [p for p, _ in trail]
    for a, (b, lab) in zip(pts[:-1], trail):
        step = np.linalg.norm(b[[0, 2]] - a[[0, 2]])
        if lab not in ("jump_up", "jump_down"):
            # one clip of route (+ a cell of snapping): 0.75 m/s x 2.13 s, trot 1.4 m/s
            assert step <= 1.4 * clip_s + 2 * aff.config.cell, (lab, step)


def test_wandering_is_seeded_and_reachable(room):
    _, _, _, aff = room
    start = aff.nodes[aff.nearest_node(np.zeros(3))]
    reach = aff.reachable_from(aff.nearest_node(start))
    a = _follow(GoalPlanner(aff, [], 64 / 30, seed=4), 12, start)
    b = _follow(GoalPlanner(aff, [], 64 / 30, seed=4), 12, start)
    c = _follow(GoalPlanner(aff, [], 64 / 30, seed=5), 12, start)
    pa = np.array([p for p, _ in a])
    assert np.array_equal(pa, np.array([p for p, _ in b]))
    assert not np.array_equal(pa, np.array([p for p, _ in c]))
    ids = [aff.node_at(p, 1e-6) for p in pa]
    assert all(i is not None and reach[i] for i in ids)
    assert np.ptp(pa[:, [0, 2]], axis=0).max() > WALK_SPEED  # it explores, not stands still


def test_a_played_out_direction_keeps_its_last_arrival_behaviour(room):
    _, stage, query, aff = room
    start = aff.nodes[aff.nearest_node(np.array([-0.5, 0.0, 0.5]))]
    pose = np.eye(4)
    pose[:3, 3] = start
    frame = StageFrame.from_stage(stage)

    def last_labels(beats):
        goals = resolve_direction(Direction.from_data(beats), aff, query, stage, frame, pose, "room")
        return [lab for _, lab in _follow(GoalPlanner(aff, goals, 64 / 30), 12, start)][-3:]

    # "walk there, then lie down": the cat stays lying, it does not stand up to idle
    assert last_labels([{"goal": [0.5, 0.0, -0.5], "behavior": "lie"}]) == ["lie"] * 3
    # a later beat without an arrival behaviour ends standing
    assert last_labels([{"goal": [0.5, 0.0, -0.5], "behavior": "lie"}, {"goal": [-0.5, 0.0, 0.5]}]) == ["idle"] * 3


def test_the_goal_evaluation_directs_a_raised_goal_with_a_jump(room):
    from pets_usd.generate.goal_metrics import directed_planner

    _, _, query, aff = room
    here = aff.nearest_node(np.array([-0.5, 0.0, 0.5]))
    reach = np.flatnonzero(aff.reachable_from(here))
    raised = reach[aff.nodes[reach, 1] > aff.nodes[here, 1] + aff.config.step]
    assert len(raised), "the test room has a surface to jump onto"
    node = int(raised[0])
    planner = directed_planner(aff, node, "jump_up", 64 / 30, 48 / 30, 1.0, 0, query)
    trail = _follow(planner, 12, aff.nodes[here])
    labels = [lab for _, lab in trail]
    assert "jump_up" in labels  # asked for as a jump, as generate --goal asks
    assert any(p is not None and np.allclose(p, aff.nodes[node]) for p, _ in trail)


def _stays(trail) -> list[int]:
    """Lengths of the runs of consecutive clips that hand out the same spot (arrival clip + rest)."""
    runs, last = [], None
    for p, _ in trail:
        if last is not None and np.array_equal(p, last):
            runs[-1] += 1
        else:
            runs.append(1)
        last = p
    return runs


def test_wandering_rests_at_each_goal_as_configured(room):
    _, _, _, aff = room
    start = aff.nodes[aff.nearest_node(np.zeros(3))]
    clip_s = 64 / 30
    # 4.3 s is two clips of 2.13 s: every goal is held by its arrival clip and two clips of rest
    resting = _follow(GoalPlanner(aff, [], clip_s, seed=4, wandering=WanderConfig(rest=(4.3, 4.3))), 40, start)
    runs = _stays(resting)[:-1]  # the last run may be cut by the shot's end
    assert len(runs) >= 4 and max(runs) == 3 and runs.count(3) >= 4
    # waypoints on the way (1), a goal and its rest (3), or a rest where the walk's budget ran out (2)
    assert max(runs) <= 3
    # no rest: an arrival behaviour settles for one clip, a gait goes on at once
    brisk = _stays(_follow(GoalPlanner(aff, [], clip_s, seed=4, wandering=WanderConfig(rest=(0.0, 0.0))), 40, start))
    assert max(brisk[:-1]) <= 2
    # the default rests as long as the corpus's cats: 3.1-4.5 s, so one or two clips of 2.13 s
    trail = _follow(GoalPlanner(aff, [], clip_s, seed=4), 40, start)
    default = _stays(trail)[:-1]
    assert set(default) - {1} <= {2, 3} and {2, 3} & set(default)
    # ... and, as every clip of the corpus does, the shot starts with one: the first clips stay put
    assert np.array_equal(trail[0][0], start) and trail[0][1] == "idle" and default[0] in (2, 3)
    assert not np.array_equal(_follow(GoalPlanner(aff, [], clip_s, seed=4, wandering=WanderConfig(rest=(0.0, 0.0))),
                                      1, start)[0][0], start)
    assert not np.array_equal(_follow(GoalPlanner(aff, [], clip_s, seed=4, wandering=WanderConfig(rest_first=False)),
                                      1, start)[0][0], start)


def test_a_jump_lands_inside_its_surface_towards_the_goal(room):
    """The affordances' jump edges end on a surface's rim; the jump itself lands as far along the
    route on the top as it reaches from its take-off (``jump_reach``), so the pet does not land on
    the edge with its hind paws over it, and has less left to walk."""
    from pets_usd.generate.affordances import JUMP
    from pets_usd.generate.goal_metrics import directed_planner

    _, _, query, aff = room
    here = aff.nearest_node(np.array([-0.5, 0.0, 0.5]))
    reach = np.flatnonzero(aff.reachable_from(here))
    raised = reach[aff.nodes[reach, 1] > aff.nodes[here, 1] + aff.config.step]
    # the raised spot farthest from its surface's rim along the route: the goal lies inside a top
    deepest, goal = -1.0, None
    for node in raised:
        route = aff.route(here, int(node))
        kinds = aff.route_edge_kinds(route)
        k = int(np.flatnonzero(np.asarray(kinds) == JUMP)[-1])
        depth = np.hypot(*(aff.nodes[node, [0, 2]] - aff.nodes[route[k + 1], [0, 2]]))
        if depth > deepest:
            deepest, goal, rim, take_off = depth, int(node), aff.nodes[route[k + 1]], aff.nodes[route[k]]
    assert deepest > 2 * aff.config.cell, "the test room has a top deeper than its rim"
    planner = directed_planner(aff, goal, "jump_up", 64 / 30, 48 / 30, 1.0, 0, query)
    trail = _follow(planner, 12, aff.nodes[here])
    landing = next(p for p, lab in trail if lab == "jump_up")
    to_goal = lambda p: np.hypot(*(p[[0, 2]] - aff.nodes[goal, [0, 2]]))
    assert to_goal(landing) < to_goal(rim) - aff.config.cell
    assert np.hypot(*(landing[[0, 2]] - take_off[[0, 2]])) <= aff.config.jump_reach
    assert abs(landing[1] - aff.nodes[goal, 1]) <= aff.config.step
