"""The synth's turn in place the sampler plays before a standing pet walks to a goal behind it: only
from a standstill and beyond the corpus's turn-while-walking, onto its heading with the paws on the
floor, the other way round where the shorter way steps into furniture, and in the chained motion
only when ``turns="synth"``."""

from __future__ import annotations

import numpy as np
import pytest

from pets_usd.core.geometry.rotations import yaw_of
from pets_usd.core.kinematics.skinning import joint_world_positions
from pets_usd.core.species.template import default_cat
from pets_usd.generate.scene_query import SceneQuery
from pets_usd.generate.synth_clips import EASE_FRAMES, builder_at, eased_and_solved, frames_with_paw_inside, ground_points
from pets_usd.generate.turning import STILL_SPEED, TURN_IN_PLACE, turn_clip, turn_to_set_off
from tests.generate.helpers import check_config_choice, check_sampler_plays, standing_pet, walking_roots

FPS = 30.0
# the legs are solved analytically onto the surface: soles within 1 mm of it
SOLE_TOL = 1e-3
# beside the sofa's near side (z = -0.4), heading 70 deg: turning the shorter way (-137 deg) to -66 deg
# swings a paw into the sofa (found by a search over spots and headings along it)
BESIDE_SOFA = (1.571, -0.535, 1.227, -1.151)  # x, z, heading, target heading





def test_a_standing_pet_turns_in_place_only_for_a_goal_behind_it():
    still = walking_roots(0.0, FPS)
    behind = np.array([0.0, 0.0, -1.0])
    assert turn_to_set_off(still, behind, FPS) == pytest.approx(np.pi)
    side = TURN_IN_PLACE + 0.05  # just past what the corpus's walks turn into while setting off
    assert turn_to_set_off(still, np.array([np.sin(side), 0.0, np.cos(side)]), FPS) == pytest.approx(side)
    within = TURN_IN_PLACE - 0.05
    assert turn_to_set_off(still, np.array([np.sin(within), 0.0, np.cos(within)]), FPS) is None
    assert turn_to_set_off(still, np.array([0.0, 0.0, -0.2]), FPS) is None  # near: stepped to, not faced
    # a walking pet turns as it walks; one creeping slower than STILL_SPEED is standing
    assert turn_to_set_off(walking_roots(2 * STILL_SPEED, FPS), behind, FPS) is None
    assert turn_to_set_off(walking_roots(0.5 * STILL_SPEED, FPS), behind, FPS) == pytest.approx(np.pi)
    assert turn_to_set_off(still[:1], behind, FPS) == pytest.approx(np.pi)  # the first frame of a shot
    with pytest.raises(ValueError, match="turn_to_set_off"):
        turn_to_set_off(np.zeros((0, 4, 4)), behind, FPS)


def test_a_turn_in_place_ends_on_its_heading_where_it_stood_with_its_paws_on_the_floor():
    sk = default_cat().skeleton
    pose, a0 = standing_pet(sk)
    root, so3 = turn_clip(sk, pose, a0, 2.5, FPS, np.random.default_rng(0))
    np.testing.assert_allclose(root[0], pose, atol=1e-12)
    np.testing.assert_allclose(so3[0], a0, atol=1e-12)
    assert float(yaw_of(root[-1, :3, :3])) == pytest.approx(2.5, abs=1e-6)
    assert np.abs(root[:, [0, 2], 3] - pose[[0, 2], 3]).max() < 0.05 * sk.body_scale  # it turns on the spot
    yaws = np.unwrap([float(yaw_of(r[:3, :3])) for r in root])
    assert np.all(np.diff(yaws) >= -1e-6)  # the shorter way: anticlockwise, never back
    paws = list(sk.paw_joints)
    # past the frames that ease the leg angles from the pose given (a blend of two leg solutions,
    # as a jump's and a rest's first frames are)
    soles = (np.asarray(joint_world_positions(sk, so3, root))[:, paws, 1] - sk.rest_positions[paws, 1])[EASE_FRAMES:]
    assert soles.min() > -SOLE_TOL  # no paw below the floor; the standing ones on it
    assert (np.abs(soles) < SOLE_TOL).sum(1).min() >= 2  # at least two paws stand in every frame
    # 2.5 rad at the corpus's turn rate (3 rad/s, paced 1.5x): 1.25 s
    assert len(root) == pytest.approx(1.25 * FPS, abs=1)


def test_a_turn_that_would_step_into_furniture_goes_the_other_way_round(sofa_room):
    sk = default_cat().skeleton
    query = SceneQuery(sofa_room, sk.body_length)
    x, z, yaw, target = BESIDE_SOFA
    pose, a0 = standing_pet(sk, x, z, yaw)
    assert frames_with_paw_inside(query, sk, pose[None], a0[None]) == 0
    feet = ground_points(sk, pose, a0)
    rig, builder = builder_at(sk, pose, feet, 0.0, FPS, np.random.default_rng(0))
    builder.turn(target)  # the shorter way
    assert frames_with_paw_inside(query, sk, *eased_and_solved(sk, rig, builder.keys(), pose, a0, feet)) > 0
    root, so3 = turn_clip(sk, pose, a0, target, FPS, np.random.default_rng(0), query)
    assert frames_with_paw_inside(query, sk, root, so3) == 0
    yaws = np.unwrap([float(yaw_of(r[:3, :3])) for r in root])
    assert yaws[-1] - yaws[0] == pytest.approx(target - yaw + 2 * np.pi, abs=1e-6)  # the longer way
    # a turn no way round keeps clear of: against the sofa, facing along it, to face into it
    pose, a0 = standing_pet(sk, 1.5, -0.4 - 0.5 * sk.body_length * 0.4, np.pi / 2)
    blocked = turn_clip(sk, pose, a0, 0.0, FPS, np.random.default_rng(0), query)
    assert blocked is None or frames_with_paw_inside(query, sk, *blocked) == 0


def test_the_sampler_turns_a_standing_pet_in_place_only_when_asked(sofa_room):
    check_sampler_plays(sofa_room, "turns", "model", "spin", np.array([-1.0, 0.0, -2.5]),  # behind it
                        lambda sk, pose, a0: turn_clip(sk, pose, a0, np.pi, FPS, np.random.default_rng(0)))


def test_the_config_refuses_an_unknown_turn_source_and_the_cli_default_is_the_configs():
    check_config_choice("turns", "model", "spin")
