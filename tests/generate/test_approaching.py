"""The synth's short walk the sampler plays to take a standing pet the last way to its spot: only from
a standstill, beyond the arrival distance and within the corpus's shortest walk; it stops on the
spot at the planner's pace without the corpus's end creep, paws on the floor; it refuses a
spot on another surface and a walk through furniture; and in the chained motion only when
``approaches="synth"``."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Usd

from pets_usd.core.geometry.rotations import yaw_of
from pets_usd.core.kinematics.skinning import joint_world_positions
from pets_usd.core.motion import BEHAVIOURS
from pets_usd.core.species.template import default_cat
from pets_usd.generate.approaching import APPROACH_SPEED, LEAD_OUT, SAME_SURFACE, approach_clip, approach_reach, approach_to
from pets_usd.generate.goals import ARRIVE
from pets_usd.generate.sampling import sample_motions, standing_start
from pets_usd.generate.scene_query import SceneQuery
from pets_usd.generate.synth_clips import EASE_FRAMES, frames_with_paw_inside
from pets_usd.generate.turning import STILL_SPEED
from pets_usd.usd.scene import read_scene_geometry
from tests.generate.helpers import check_config_choice, check_sampler_plays, small_model, standing_pet, walking_roots
from tests.generate.test_goals import SOFA, furnished_stage

FPS = 30.0
# the legs are solved analytically onto the surface: soles within 1 mm of it
SOLE_TOL = 1e-3
# walk_path's set-off and stopping ramps are v = sqrt(accel x distance) with accel 2 (its default):
# a constant acceleration of accel / 2
ACCEL = 0.5 * 2.0





def test_a_standing_pet_approaches_a_spot_only_between_arrival_and_the_shortest_walk():
    still = walking_roots(0.0, FPS)
    reach = approach_reach()
    assert reach == pytest.approx(1.0)  # the corpus's min_walk, for the template cat
    assert approach_to(still, np.array([0.0, 0.0, reach - 0.01]), FPS)
    assert approach_to(still, np.array([-(ARRIVE + 0.01), 0.0, 0.0]), FPS)  # behind counts too
    assert not approach_to(still, np.array([0.0, 0.0, reach + 0.01]), FPS)  # the model walks that far
    assert not approach_to(still, np.array([ARRIVE - 0.01, 0.0, 0.0]), FPS)  # already there
    assert not approach_to(still, None, FPS)
    assert not approach_to(walking_roots(2 * STILL_SPEED, FPS), np.array([0.0, 0.0, 0.5]), FPS)  # a walking pet walks on
    assert approach_to(walking_roots(0.5 * STILL_SPEED, FPS), np.array([0.0, 0.0, 0.5]), FPS)  # a creeping one is standing
    # a pet four times the template's (body scale 4) arrives within 4 x ARRIVE and walks up to 2 m
    assert approach_to(still, np.array([0.0, 0.0, 1.9]), FPS, body_scale=4.0)
    assert not approach_to(still, np.array([0.0, 0.0, 3.0 * ARRIVE]), FPS, body_scale=4.0)


def test_an_approach_stops_on_its_spot_at_the_planners_pace_with_its_paws_on_the_floor():
    sk = default_cat().skeleton
    pose, a0 = standing_pet(sk)
    length = 0.6
    root, so3 = approach_clip(sk, pose, a0, np.array([0.0, 0.0, length]), FPS, np.random.default_rng(0))
    np.testing.assert_allclose(root[0], pose, atol=1e-12)
    np.testing.assert_allclose(so3[0], a0, atol=1e-12)
    np.testing.assert_allclose(root[-1, [0, 2], 3], [0.0, length], atol=1e-3)
    assert float(yaw_of(root[-1, :3, :3])) == pytest.approx(0.0, abs=1e-6)  # straight ahead: no turn
    # no faster than the planner's pace, and no slower than its two constant-acceleration ramps
    # (each costs v / 2a over the distance at v)
    seconds = (len(root) - 1) / FPS
    assert length / APPROACH_SPEED - 1 / FPS <= seconds <= length / APPROACH_SPEED + APPROACH_SPEED / ACCEL + 1 / FPS
    # the first 0.1 m at a constant ACCEL takes sqrt(2 x 0.1 / ACCEL) s: not the corpus profile's 2.1 s
    first = np.argmax(root[:, 2, 3] > 0.1) / FPS
    assert first <= np.sqrt(2 * 0.1 / ACCEL) + 1 / FPS
    paws = list(sk.paw_joints)
    soles = (np.asarray(joint_world_positions(sk, so3, root))[:, paws, 1] - sk.rest_positions[paws, 1])[EASE_FRAMES:]
    assert soles.min() > -SOLE_TOL
    assert (np.abs(soles) < SOLE_TOL).sum(1).min() >= 2  # at least two paws stand in every frame


def test_an_approach_to_a_spot_behind_turns_in_place_first_and_ends_facing_the_way_it_went():
    sk = default_cat().skeleton
    pose, a0 = standing_pet(sk)
    root, _ = approach_clip(sk, pose, a0, np.array([0.0, 0.0, -0.5]), FPS, np.random.default_rng(0))
    np.testing.assert_allclose(root[-1, [0, 2], 3], [0.0, -0.5], atol=1e-3)
    assert abs(float(yaw_of(root[-1, :3, :3]))) == pytest.approx(np.pi, abs=1e-3)
    # the turn is on the spot: the root has not moved off it when it faces the spot
    yaws = np.abs(np.unwrap([float(yaw_of(r[:3, :3])) for r in root]))
    faced = int(np.argmax(yaws > np.pi - 0.05))
    assert np.hypot(*root[faced, [0, 2], 3]) < 0.05 * sk.body_scale


def test_an_approach_refuses_another_surface_and_a_walk_through_furniture(sofa_room):
    sk = default_cat().skeleton
    query = SceneQuery(sofa_room, sk.body_length)
    pose, a0 = standing_pet(sk, 1.5, -0.9)
    top = SOFA[0][1] + 0.5 * SOFA[1][1]
    # the sofa's seat in front of it: a jump, not a step
    assert approach_clip(sk, pose, a0, np.array([1.5, top, -0.2]), FPS, np.random.default_rng(0), query) is None
    # a spot over open floor, a step higher than the walkable one: on another surface
    pose, a0 = standing_pet(sk, -1.0, -1.0)
    for rise, walks in ((SAME_SURFACE - 0.01, True), (SAME_SURFACE + 0.01, False)):
        step = approach_clip(sk, pose, a0, np.array([-1.0, rise, -0.4]), FPS, np.random.default_rng(0), query)
        assert (step is not None) is walks
    # across the sofa's corner (x 0.7, z -0.4) from its side to its front, heading that way
    start, spot = np.array([0.45, 0.1]), np.array([0.95, -0.65])
    bearing = float(np.arctan2(*(spot - start)))
    pose, a0 = standing_pet(sk, *start, bearing)
    assert frames_with_paw_inside(query, sk, pose[None], a0[None]) == 0
    straight = approach_clip(sk, pose, a0, np.array([spot[0], 0.0, spot[1]]), FPS, np.random.default_rng(0))
    assert frames_with_paw_inside(query, sk, *straight) > 0  # without the scene it walks through
    assert approach_clip(sk, pose, a0, np.array([spot[0], 0.0, spot[1]]), FPS, np.random.default_rng(0), query) is None
    # along the sofa's top to 5 cm from its end (x 2.3), facing it: the forepaws would stand over the edge
    pose, a0 = standing_start(sk, np.array([[0, 0, 1, 1.6], [0, 1, 0, top], [-1, 0, 0, 0.0], [0, 0, 0, 1.0]]))
    assert approach_clip(sk, pose, a0, np.array([2.25, top, 0.0]), FPS, np.random.default_rng(0), query) is None
    assert approach_clip(sk, pose, a0, np.array([2.0, top, 0.0]), FPS, np.random.default_rng(0), query) is not None
    # beside the sofa's near side (z -0.4), facing along it (-X), the spot 0.6 m behind: turning in place
    # either way swings a paw into the sofa (found by a search along it), so it walks on LEAD_OUT first
    pose, a0 = standing_pet(sk, 1.5, -0.52, -np.pi / 2)
    spot = np.array([2.1, 0.0, -0.57])
    root, so3 = approach_clip(sk, pose, a0, spot, FPS, np.random.default_rng(0), query)
    assert frames_with_paw_inside(query, sk, root, so3) == 0
    np.testing.assert_allclose(root[-1, [0, 2], 3], spot[[0, 2]], atol=1e-3)
    assert root[:, 0, 3].min() == pytest.approx(1.5 - LEAD_OUT, abs=0.02)
    # in open floor the scene changes nothing
    pose, a0 = standing_pet(sk, -1.0, -1.0)
    clear = approach_clip(sk, pose, a0, np.array([-1.0, 0.0, -0.4]), FPS, np.random.default_rng(0), query)
    free = approach_clip(sk, pose, a0, np.array([-1.0, 0.0, -0.4]), FPS, np.random.default_rng(0))
    assert frames_with_paw_inside(query, sk, *clear) == 0
    np.testing.assert_allclose(clear[0], free[0], atol=1e-9)


def test_the_sampler_walks_a_standing_pet_to_a_near_spot_only_when_asked(sofa_room):
    goal = np.array([-1.0, 0.0, -0.4])  # 0.6 m ahead
    check_sampler_plays(sofa_room, "approaches", "model", "teleport", goal,
                        lambda sk, pose, a0: approach_clip(sk, pose, a0, goal, FPS, np.random.default_rng(1)))


def test_the_planner_marks_its_waypoints_on_the_way_as_not_stops_and_the_sampler_walks_on(tmp_path):
    """A goal 2.5 m off across open floor: the planner's first waypoint is a clip's walk along the
    route, which the pet walks on past (stop False; an approach would stop it there, and set it off
    again from a standstill); the last, the goal's spot, is a stop."""
    from pets_usd.generate.direction import Beat
    from pets_usd.generate.goals import GoalPlanner, ResolvedGoal
    from tests.generate.test_goals import _affordances

    _, query, aff = _affordances(furnished_stage(tmp_path / "room.usda"))
    here = aff.nodes[aff.nearest_node(np.array([-1.0, 0.0, -1.5]))]
    node = aff.nearest_node(np.array([-1.0, 0.0, 1.0]))
    spot = aff.nodes[node]
    planner = GoalPlanner(aff, [ResolvedGoal(Beat(tuple(spot)), spot.copy(), int(node), "goal")], clip_seconds=64 / 30,
                          query=query)
    pose = np.eye(4)
    pose[:3, 3] = here
    point, label, yaw, stop = planner(0, 0, pose)
    assert BEHAVIOURS[label] == "walk" and yaw is None and not stop
    assert np.hypot(*(point - spot)[[0, 2]]) > 2 * ARRIVE  # a point on the way, not the spot
    pose[:3, 3] = spot + [0.0, 0.0, -0.5]  # within an approach of the spot
    point, label, _, stop = planner(0, 1, pose)
    assert stop and np.allclose(point, planner._states[0].goals[0].position)
    # the sampler does not stop a standing pet at a waypoint on the way, however near
    model, cat = small_model(), default_cat()
    start = np.eye(4)
    start[:3, 3] = (-1.0, 0.0, -1.0)
    goal = np.array([-1.0, 0.0, -0.4])

    def on_the_way(sample, clip, root_pose):
        return goal, BEHAVIOURS.index("walk"), None, False

    scene = read_scene_geometry(Usd.Stage.Open(str(tmp_path / "room.usda")))
    walked = sample_motions(model, scene, cat, start, 61, 1, 0, goals=on_the_way)[0]
    own = sample_motions(model, scene, cat, start, 61, 1, 0, goals=on_the_way, approaches="model")[0]
    np.testing.assert_allclose(walked.root, own.root, atol=1e-12)


def test_a_take_off_is_walked_to_facing_the_landing(tmp_path):
    """The planner's goal before a jump is its take-off, a stop, with the heading towards the landing;
    the approach walks its last LEAD_IN along that heading, so the jump need not turn on the spot
    beside what it jumps onto (room 27: a take-off turn swung a hind paw into the furniture behind)."""
    from pets_usd.generate.direction import Beat
    from pets_usd.generate.goals import GoalPlanner, ResolvedGoal
    from tests.generate.test_goals import _affordances

    _, query, aff = _affordances(furnished_stage(tmp_path / "room.usda"))
    here = aff.nodes[aff.nearest_node(np.array([SOFA[0][0], 0.0, -1.4]))]
    node = aff.nearest_node(np.array([SOFA[0][0], 0.45, 0.0]))
    spot = aff.nodes[node]
    planner = GoalPlanner(aff, [ResolvedGoal(Beat(tuple(spot)), spot.copy(), int(node), "goal", jumps=True)],
                          clip_seconds=64 / 30, query=query)
    pose = np.eye(4)
    pose[:3, 3] = here
    take_off, label, heading, stop = planner(0, 0, pose)
    assert BEHAVIOURS[label] == "walk" and stop and heading is not None
    assert take_off[1] < 0.05 and -0.4 - 0.3 < take_off[2] < -0.4  # on the floor, before the sofa's front
    assert abs(heading) < 0.5  # the landing lies ahead (+Z), on the sofa
    sk = default_cat().skeleton
    # from the side, 0.5 m off, facing along the sofa (a take-off 12.5 cm from the sofa's front, faced,
    # has the forepaws' toes in it: with the scene that approach is refused, and the model walks there)
    pose, a0 = standing_pet(sk, take_off[0] - 0.5, take_off[2], np.pi / 2)
    root, _ = approach_clip(sk, pose, a0, take_off, FPS, np.random.default_rng(0), heading=heading)
    np.testing.assert_allclose(root[-1, [0, 2], 3], take_off[[0, 2]], atol=1e-3)
    assert float(yaw_of(root[-1, :3, :3])) == pytest.approx(heading, abs=1e-2)
    plain, _ = approach_clip(sk, pose, a0, take_off, FPS, np.random.default_rng(0))
    assert float(yaw_of(plain[-1, :3, :3])) == pytest.approx(np.pi / 2, abs=1e-2)  # without: the way it went (+X)


def test_the_config_refuses_an_unknown_approach_source_and_the_cli_default_is_the_configs():
    check_config_choice("approaches", "model", "teleport")
