"""Goals on real USD stages: prim tops through PointInstancers and Z-up centimetre stages, bad goals
(one line, nearest reachable spot, nothing written), /Shot/Goals authored and validated, and a moved
goal prim steering the regenerated motion's target."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from pxr import Gf, Usd, UsdGeom, Vt

from pets_usd.core.errors import InputError
from pets_usd.core.species.template import default_cat
from pets_usd.generate.affordances import JUMP, build_affordances
from pets_usd.generate.direction import Beat, Direction, direction_from_shot_goals
from pets_usd.generate.goals import FOOTING_SHIFT, GoalPlanner, ResolvedGoal, WanderConfig, prim_top, route_seconds
from pets_usd.generate.sampling import GenerateConfig, generate
from pets_usd.generate.scene_query import SceneQuery
from pets_usd.model.checkpoint import save_model
from pets_usd.usd.asset import write_cat_asset
from pets_usd.usd.scene import read_scene_geometry
from pets_usd.usd.shot import read_shot_goals
from pets_usd.usd.stage import StageFrame
from pets_usd.usd.validate import validate_layer
from tests.generate.helpers import small_model

# Stage-authored heights are exact in float32 at these magnitudes; 1 mm covers the cm stage's
# float32 points (300 cm * 6e-8 = 2e-5 cm) with a wide margin.
HEIGHT_TOL = 1e-3
# The spot is the cell of the top surface nearest its middle: within one cell (0.05 m) of it.
XZ_TOL = 0.05

SOFA = ((1.5, 0.225, 0.0), (1.6, 0.45, 0.8))  # centre, size (canonical metres): top at 0.45
PILLAR = ((-2.0, 1.0, -2.0), (0.8, 2.0, 0.8))  # top at 2 m: beyond a cat's 1 m jump
STOOLS = [(-1.5, 1.5, 1.0), (0.0, 2.0, 1.0), (1.5, 2.0, 1.4)]  # x, z, height scale of a 0.5 m cube


def furnished_stage(path, up="Y", mpu=1.0):
    """Floor, a sofa-sized box, a pillar, an empty Xform and a PointInstancer of three stools."""
    s = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(s, up)
    UsdGeom.SetStageMetersPerUnit(s, mpu)
    s.SetDefaultPrim(UsdGeom.Xform.Define(s, "/World").GetPrim())
    k = 1 / mpu

    def stage_vec(v, size=False):
        x, y, z = v
        return (x * k, z * k, y * k) if up == "Z" and size else ((x * k, -z * k, y * k) if up == "Z" else (x * k, y * k, z * k))

    def box(name, centre, size):
        c = UsdGeom.Cube.Define(s, f"/World/{name}")
        c.CreateSizeAttr(1.0)
        c.AddTranslateOp().Set(Gf.Vec3d(*stage_vec(centre)))
        c.AddScaleOp().Set(Gf.Vec3f(*stage_vec(size, size=True)))

    box("Floor", (0, -0.05, 0), (6, 0.1, 6))
    box("Sofa", *SOFA)
    box("Pillar", *PILLAR)
    UsdGeom.Xform.Define(s, "/World/Marker")
    inst = UsdGeom.PointInstancer.Define(s, "/World/Stools")
    proto = UsdGeom.Xform.Define(s, "/World/Stools/Protos/Stool")
    cube = UsdGeom.Cube.Define(s, "/World/Stools/Protos/Stool/Seat")
    cube.CreateSizeAttr(1.0)
    cube.AddTranslateOp().Set(Gf.Vec3d(*stage_vec((0, 0.25, 0))))
    cube.AddScaleOp().Set(Gf.Vec3f(*stage_vec((0.5, 0.5, 0.5), size=True)))
    inst.CreatePrototypesRel().SetTargets([proto.GetPath()])
    inst.CreateProtoIndicesAttr(Vt.IntArray([0, 0, 0]))
    inst.CreatePositionsAttr(Vt.Vec3fArray([Gf.Vec3f(*stage_vec((x, 0, z))) for x, z, _ in STOOLS]))
    # instance scales are unitless: only their axes follow the stage's up axis
    inst.CreateScalesAttr(Vt.Vec3fArray([Gf.Vec3f(*((1, 1, h) if up == "Z" else (1, h, 1))) for _, _, h in STOOLS]))
    s.Save()
    return path


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    d = tmp_path_factory.mktemp("goals")
    write_cat_asset(default_cat(), d / "cat.usda")
    save_model(small_model(), d / "ckpt")
    return d


def _affordances(path):
    stage = Usd.Stage.Open(str(path))
    query = SceneQuery(read_scene_geometry(stage))
    return stage, query, build_affordances(query)


@pytest.mark.parametrize("up, mpu", [("Y", 1.0), ("Z", 0.01)])
def test_goal_prim_on_point_instancer_instance_and_box(tmp_path, up, mpu):
    stage, _, aff = _affordances(furnished_stage(tmp_path / "room.usda", up, mpu))
    frame = StageFrame.from_stage(stage)
    for i, (x, z, h) in enumerate(STOOLS):
        p, why = prim_top(stage, f"/World/Stools[{i}]", frame, aff)
        assert why == "" and p is not None
        assert abs(p[1] - 0.5 * h) < HEIGHT_TOL, (i, p)
        assert np.hypot(p[0] - x, p[2] - z) <= XZ_TOL, (i, p)
    p, _ = prim_top(stage, "/World/Sofa", frame, aff)
    assert abs(p[1] - 0.45) < HEIGHT_TOL and np.hypot(p[0] - SOFA[0][0], p[2] - SOFA[0][2]) <= XZ_TOL
    # the same spot in the stage's own units and axes
    stage_p = (frame.canonical_to_stage() @ np.append(p, 1.0))[:3]
    up_i = 2 if up == "Z" else 1
    assert abs(stage_p[up_i] - 0.45 / mpu) < HEIGHT_TOL / mpu


def test_prim_top_reasons(tmp_path):
    stage, _, aff = _affordances(furnished_stage(tmp_path / "room.usda"))
    frame = StageFrame.from_stage(stage)
    assert "does not exist" in prim_top(stage, "/World/Nope", frame, aff)[1]
    assert "no geometry" in prim_top(stage, "/World/Marker", frame, aff)[1]
    assert "has 3 instances" in prim_top(stage, "/World/Stools[7]", frame, aff)[1]
    assert "not a PointInstancer" in prim_top(stage, "/World/Sofa[0]", frame, aff)[1]


BAD_GOALS = [
    ({"goal": [9, 0, 9]}, "goal 9,0,9: off the stage"),
    ({"goal": [1.5, 0.2, 0.0]}, "goal 1.5,0.2,0: inside furniture"),
    ({"goal_prim": "/World/Pillar"}, "goal prim /World/Pillar: no route from the start"),
    ({"goal_prim": "/World/Nope"}, "goal prim /World/Nope: prim /World/Nope does not exist"),
    ({"goal_prim": "/World/Marker"}, "goal prim /World/Marker: prim /World/Marker has no geometry (no top surface)"),
]


@pytest.mark.parametrize("beat, message", BAD_GOALS, ids=[m.split(":")[1].strip() for _, m in BAD_GOALS])
def test_bad_goal_gives_one_line_reason_and_writes_nothing(workdir, tmp_path, beat, message):
    room = furnished_stage(tmp_path / "room.usda")
    out = tmp_path / "out"
    out.mkdir()
    cfg = GenerateConfig(samples=1, seconds=1.0, checkpoint=str(workdir / "ckpt"), use_cache=False)
    with pytest.raises(InputError) as err:
        generate(room, workdir / "cat.usda", out / "shot.usda", cfg, start="0,0,0,0", direction=Direction.from_data([beat]))
    text = str(err.value)
    assert "\n" not in text
    assert message in text, text
    if "does not exist" not in message:  # a prim that does not exist has no place to be near
        assert "nearest reachable spot: " in text
        near = [float(v) for v in text.rsplit("nearest reachable spot: ", 1)[1].split(",")]
        assert near[1] < 1.0  # a spot on the floor or a seat, never the pillar's top
    assert list(out.iterdir()) == []


def test_goals_are_authored_validated_and_regenerated_after_a_move(workdir, tmp_path):
    room = furnished_stage(tmp_path / "room.usda")
    cfg = GenerateConfig(samples=1, seconds=3.0, seed=2, checkpoint=str(workdir / "ckpt"), use_cache=False)
    direction = Direction.from_data([{"goal_prim": "/World/Stools[1]", "behavior": "jump_up"}, {"wait": 1},
                                     {"goal": [-1.0, 0, -0.5], "behavior": "sit"}])
    first = generate(room, workdir / "cat.usda", tmp_path / "shot.usda", cfg, start="0,0,0,0", direction=direction)
    assert validate_layer(first.shot) == []
    goals = read_shot_goals(first.shot)
    assert [g.order for g in goals] == [0, 1, 2]
    assert [g.behavior for g in goals] == ["jump_up", "", "sit"]
    assert goals[0].source_prim == "/World/Stools[1]" and goals[1].in_place and goals[1].wait == 1.0
    assert np.allclose(goals[2].position, first.plan.goals[2].position, atol=XZ_TOL)
    target0 = first.plan.planner.log[0][0][1]
    # a TD moves the first goal onto another stool and regenerates from the shot's goals
    stage = Usd.Stage.Open(str(first.shot))
    moved = (STOOLS[0][0], 0.5, STOOLS[0][1])
    UsdGeom.Xformable(stage.GetPrimAtPath("/Shot/Goals/Goal_00")).GetOrderedXformOps()[0].Set(Gf.Vec3d(*moved))
    stage.GetRootLayer().Save()
    del stage  # release the layer: USD would hand the in-memory copy to the next open
    again = direction_from_shot_goals(read_shot_goals(first.shot), str(first.shot))
    second = generate(room, workdir / "cat.usda", tmp_path / "shot.usda", cfg, start="0,0,0,0", direction=again, force=True)
    assert validate_layer(second.shot) == []
    g0 = second.plan.goals[0].position
    assert np.hypot(g0[0] - moved[0], g0[2] - moved[2]) <= XZ_TOL and abs(g0[1] - 0.5) < HEIGHT_TOL
    regoal = read_shot_goals(second.shot)[0]
    assert np.allclose(regoal.position, moved, atol=1e-9) and regoal.source_prim == ""  # authored as placed
    # the first clip is now steered toward the moved goal, not the old one
    target1 = second.plan.planner.log[0][0][1]
    # both waypoints lie one clip (0.75 m/s x 16/30 s = 0.4 m) along routes 45 degrees apart: 0.31 m
    # apart, far more than the two cells (0.1 m) of snapping either could move by
    assert np.linalg.norm(target1 - target0) > 0.1
    assert np.linalg.norm(target1[[0, 2]] - g0[[0, 2]]) < np.linalg.norm(target0[[0, 2]] - g0[[0, 2]])


def test_cli_goal_flags_and_bad_goal_exit(workdir, tmp_path):
    room = furnished_stage(tmp_path / "room.usda")
    base = [sys.executable, "-m", "pets_usd.cli", "generate", "--scene", room, "--pet", workdir / "cat.usda",
            "--start", "0,0,0,0", "--samples", "1", "--seconds", "1", "--checkpoint", workdir / "ckpt", "--quiet", "--no-cache"]
    ok = subprocess.run([*map(str, base), "-o", str(tmp_path / "a.usda"), "--goal-prim", "/World/Sofa",
                         "--goal=-1,0,-0.5", "--behavior", "lie"], capture_output=True, text=True, timeout=300)
    assert ok.returncode == 0, ok.stderr
    goals = read_shot_goals(tmp_path / "a.usda")
    assert [g.source_prim for g in goals] == ["/World/Sofa", ""] and goals[1].behavior == "lie"
    bad = subprocess.run([*map(str, base), "-o", str(tmp_path / "b.usda"), "--goal", "9,0,9"],
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode != 0
    lines = bad.stderr.strip().splitlines()
    assert len(lines) == 1 and "goal 9,0,9: off the stage" in lines[0] and "Traceback" not in bad.stderr
    assert not (tmp_path / "b.usda").exists()


def test_goal_scorer_on_scripted_motions(tmp_path):
    """A root that walks the graph's route to the goal scores reached with ratio ~1; one that stops
    short does not; standing still reads as idle, not lying."""
    from pets_usd.core.motion import Motion
    from pets_usd.generate.goal_metrics import REACH_TOL, score_goal
    from pets_usd.generate.sampling import standing_start

    stage, query, aff = _affordances(furnished_stage(tmp_path / "room.usda"))
    sk = default_cat().skeleton
    start = aff.nearest_node(np.array([0.0, 0.0, -1.0]))
    goal = aff.nearest_node(np.array([-1.0, 0.0, -0.5]))
    route = aff.route(start, goal)
    pts = aff.nodes[route]
    # resample the route at walking pace (0.75 m/s at 30 fps), standing pose every frame
    seg = np.r_[0, np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))]
    s = np.linspace(0, seg[-1], int(seg[-1] / 0.75 * 30) + 2)
    path = np.stack([np.interp(s, seg, pts[:, k]) for k in range(3)], 1)
    roots, arts = [], []
    for p in path:
        pose = np.eye(4)
        pose[:3, 3] = p
        r, a = standing_start(sk, pose)
        roots.append(r)
        arts.append(a)
    walk = Motion(30.0, np.array(roots), np.array(arts))
    length = aff.route_length(route)
    out = score_goal(walk, aff.nodes[goal], "walk", length, sk, query)
    assert out.reached and out.behaviour_ok and out.distance < 1e-6
    assert out.path_ratio == pytest.approx(1.0, abs=0.05)  # sampled every 0.1 s: corners cut a little
    short = Motion(30.0, walk.root[: len(path) // 2], walk.so3[: len(path) // 2])
    assert not score_goal(short, aff.nodes[goal], "walk", length, sk, query).reached
    # standing still at the goal reads as idle, not as lying
    still = Motion(30.0, np.repeat(walk.root[-1:], 30, 0), np.repeat(walk.so3[-1:], 30, 0))
    assert score_goal(still, aff.nodes[goal], "idle", 0.0, sk, query).success
    assert not score_goal(still, aff.nodes[goal], "lie", 0.0, sk, query).behaviour_ok
    assert REACH_TOL * sk.body_scale == pytest.approx(0.15 * sk.body_length / 0.45)


def test_rests_read_as_the_posture_they_are_nearer_to(tmp_path):
    """The synth library's sit and lie read as the rest from three quarters into their ramp in (the
    labels count the whole ramp as the rest), as standing a quarter in; the thresholds are half the
    template's full postures."""
    from pets_usd.core.easing import smoothstep
    from pets_usd.core.motion import Motion
    from pets_usd.generate.goal_metrics import SIT_PITCH, behaviour_at_end
    from pets_usd.synth.behaviours import CatRig, ClipBuilder
    from pets_usd.synth.furniture import Surface

    _, query, _ = _affordances(furnished_stage(tmp_path / "room.usda"))
    cat = default_cat()
    sk = cat.skeleton
    rig = CatRig(sk, template=cat)
    assert SIT_PITCH == pytest.approx(0.5 * rig.sit_pitch(), abs=0.005)
    assert smoothstep(np.array(0.75)) * rig.sit_pitch() < 0.25  # the threshold before session 14 read it as standing
    floor = Surface("floor", 0.0, (-3, -3), (3, 3), "floor")
    window = 15  # behaviour_at_end's 0.5 s at 30 fps
    for rest, ramp in (("sit", 18), ("lie", 24)):  # the ramps in: 0.6 s and 0.8 s
        b = ClipBuilder(rig, np.random.default_rng(0), floor, np.array([0.0, -1.0]), 0.0)
        b.idle(1.0)
        getattr(b, rest)(1.0)
        m = b.to_motion()
        first = m.labels.index(rest)

        def read(frame: int) -> str:  # the posture whose 0.5 s window is centred on ``frame``
            end = frame + window // 2 + 1
            return behaviour_at_end(Motion(m.fps, m.root[:end], m.so3[:end]), sk, query)

        assert read(first - window) == "idle"
        assert read(first + ramp // 4) == "idle"
        assert read(first + 3 * ramp // 4) == rest
        assert read(first + ramp + 10) == rest


def test_wandering_waypoints_keep_clear_of_furniture(tmp_path):
    """With the scene's query, a walking waypoint is pulled back along the route until the straight walk
    to it meets no furniture (the model heads straight for its goal); without it, it lies one clip of
    walking along the route whatever is in the way."""
    from pets_usd.generate.goals import GoalPlanner

    stage, query, aff = _affordances(furnished_stage(tmp_path / "room.usda"))
    sofa_c, sofa_size = np.array(SOFA[0]), np.array(SOFA[1])
    here = aff.nearest_node(sofa_c + np.array([-sofa_size[0] / 2 - 0.3, -sofa_c[1], 0.0]))  # by the sofa's side
    there = aff.nearest_node(sofa_c + np.array([sofa_size[0] / 2 + 0.4, -sofa_c[1], 0.0]))  # behind it
    pos = aff.nodes[here]
    beyond = dict(blocked=0, clear=0)
    for with_query in (False, True):
        planner = GoalPlanner(aff, [], clip_seconds=64 / 30, query=query if with_query else None)
        route = aff.route(here, there, walk_only=True)
        assert route is not None
        pts, kinds = aff.nodes[route], aff.route_edge_kinds(route)
        point = planner._in_sight(pos, pts, kinds, 0.75 * 64 / 30)
        checker = GoalPlanner(aff, [], clip_seconds=1.0, query=query)
        beyond["clear" if checker._clear(pos, point) else "blocked"] += 1
        if with_query:
            assert checker._clear(pos, point)
    assert beyond == dict(blocked=1, clear=1), "the route's one-clip point should be behind the sofa's corner"


def test_wandering_from_a_raised_surface_jumps_down_and_from_the_floor_walks(workdir, tmp_path):
    """A pet started on the sofa top (more floor lies below than the sofa holds) wanders off it: its first
    goal lies on the floor, routed with a jump down; on the floor its goals stay walk-only. With the
    shipped model the shot ends on the floor (before: wandering walked only, and a pet started on a seat
    stood on it for the whole shot, room 3's 0.2 % moving)."""
    from pets_usd.generate.affordances import JUMP
    from pets_usd.generate.goals import GoalPlanner

    room = furnished_stage(tmp_path / "room.usda")
    _, query, aff = _affordances(room)
    on_sofa = aff.nodes[aff.nearest_node(np.array(SOFA[0]) + [0.0, SOFA[1][1] / 2, 0.0])]
    assert abs(on_sofa[1] - 0.45) < HEIGHT_TOL
    on_floor = aff.nodes[aff.nearest_node(np.array([0.0, 0.0, -1.0]))]
    for spot, raised in ((on_sofa, True), (on_floor, False)):
        planner = GoalPlanner(aff, [], clip_seconds=64 / 30, query=query, wandering=WanderConfig(rest_first=False))
        pose = np.eye(4)
        pose[:3, 3] = spot
        planner(0, 0, pose)
        goal = planner._states[0].goals[0]
        route = aff.route(aff.nearest_node(spot), goal.node, walk_only=not goal.jumps)
        jumps = [int(k) for k in aff.route_edge_kinds(route)].count(JUMP)
        if raised:
            assert goal.position[1] < 0.05 and jumps >= 1
        else:
            assert abs(goal.position[1]) < 0.05 and jumps == 0
    # sets off at once: the jump down, not the first rest, is under test
    cfg = GenerateConfig(samples=1, seconds=8.0, seed=0, use_cache=False, wandering=WanderConfig(rest_first=False))
    res = generate(room, workdir / "cat.usda", tmp_path / "shot.usda", cfg, start=",".join(f"{v:g}" for v in on_sofa))
    root = next(iter(res.motions.values())).root
    standing = root[0, 1, 3] - 0.45  # the standing root height above its surface
    assert abs(root[-1, 1, 3] - standing) < 0.05, (root[0, 1, 3], root[-1, 1, 3])


def test_route_seconds_give_each_jump_a_clip_of_its_own(tmp_path):
    """A route from the floor onto the sofa: its walk steps at the speed given, and each of its jumps
    (one here) the seconds given for it, whatever the jump edge's length."""
    _, _, aff = _affordances(furnished_stage(tmp_path / "room.usda"))
    route = aff.route(aff.nearest_node(np.array([SOFA[0][0], 0.0, -1.5])),
                      aff.nearest_node(np.array([SOFA[0][0], 0.45, 0.0])))
    kinds = aff.route_edge_kinds(route)
    assert int((kinds == JUMP).sum()) == 1
    steps = np.linalg.norm(np.diff(aff.nodes[route], axis=0), axis=1)
    walked = float(steps[kinds != JUMP].sum())
    assert route_seconds(aff, route, 0.5, 0.0) == pytest.approx(walked / 0.5)
    assert route_seconds(aff, route, 0.5, 1.6) - route_seconds(aff, route, 0.5, 0.0) == pytest.approx(1.6)


def test_a_goal_at_a_tops_edge_is_moved_in_until_the_pet_stands_on_it(tmp_path):
    """A spot 0.1 m from the sofa's end, walked to along the top: facing the end, the pet's forepaws
    (0.13 m ahead of its origin) and the body's line would stand over the edge, and the clean-up drops
    a pet whose paws are off a top. The planner moves the spot back, by at most FOOTING_SHIFT, to where
    the whole footprint stands on the top; a spot in the middle stays where it is."""
    _, query, aff = _affordances(furnished_stage(tmp_path / "room.usda"))
    end = SOFA[0][0] + SOFA[1][0] / 2  # x = 2.3
    on_top = aff.nearest_node(np.array([SOFA[0][0], 0.45, 0.0]))
    edge = aff.nearest_node(np.array([end - 0.1, 0.45, 0.0]))
    middle = aff.nearest_node(np.array([SOFA[0][0] + 0.3, 0.45, 0.0]))
    start = aff.nodes[on_top]
    for node, moves in ((edge, True), (middle, False)):
        spot = aff.nodes[node]
        goal = ResolvedGoal(Beat(tuple(spot), None, "sit"), spot.copy(), int(node), "goal")
        planner = GoalPlanner(aff, [goal], clip_seconds=64 / 30, query=query)
        planner(0, 0, _pose_at(start))
        moved = planner._states[0].goals[0].position
        shift = float(np.hypot(*(moved - spot)[[0, 2]]))
        assert (shift > 0) is moves
        assert shift <= FOOTING_SHIFT + 1e-9
        assert query.check_start(moved, np.pi / 2).ok  # facing +X, the way it walked
        assert abs(moved[1] - 0.45) < HEIGHT_TOL
    assert not query.check_start(aff.nodes[edge], np.pi / 2).ok  # the set-up: the edge spot did not fit


def _pose_at(p):
    pose = np.eye(4)
    pose[:3, 3] = p
    return pose
