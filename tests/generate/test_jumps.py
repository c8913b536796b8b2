"""The ballistic jump the sampler plays for the planner's jumps: it starts on the pose it is given,
eases from it, lands with all four paws on the top surface (not over its rim), and reaches the
chained motion only when ``jumps="ballistic"``."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Usd

from pets_usd.core.errors import ConfigError
from pets_usd.core.kinematics.skinning import joint_world_positions
from pets_usd.core.motion import BEHAVIOURS
from pets_usd.core.species.template import default_cat
from pets_usd.generate.jumps import EASE_FRAMES, PAW_LENGTH, jump_clip
from pets_usd.generate.sampling import GenerateConfig, sample_motions, standing_start
from pets_usd.generate.scene_query import SceneQuery
from pets_usd.generate.synth_clips import ground_points
from pets_usd.usd.scene import read_scene_geometry
from tests.generate.helpers import GENERATE_COMMAND, check_config_choice, small_model
from tests.generate.test_goals import SOFA

TOP = SOFA[0][1] + SOFA[1][1] / 2  # 0.45 m
RIM_Z = SOFA[0][2] - SOFA[1][2] / 2  # the sofa's near edge, z = -0.4
# the legs are solved analytically onto the surface: soles within 1 mm of it (the goal scorer's
# landing tolerance is 3 cm)
SOLE_TOL = 1e-3



def _start(sk, z=-0.9):
    pose = np.eye(4)
    pose[:3, 3] = (SOFA[0][0], 0.0, z)  # on the floor, facing +Z: the sofa's near edge ahead
    return standing_start(sk, pose)


def _soles(sk, root, so3):
    joints = np.asarray(joint_world_positions(sk, so3, root))
    paws = list(sk.paw_joints)
    return joints[:, paws], joints[:, paws, 1] - sk.rest_positions[paws, 1]


def test_a_jump_to_the_rim_lands_all_four_paws_on_the_top(sofa_room):
    sk = default_cat().skeleton
    query = SceneQuery(sofa_room, sk.body_length)
    pose, a0 = _start(sk)
    rim = np.array([SOFA[0][0], TOP, RIM_Z + 0.02])  # where the affordances put a landing: on the rim
    root, so3 = jump_clip(sk, pose, a0, rim, "jump_up", 30.0, np.random.default_rng(0), query)
    np.testing.assert_allclose(root[0], pose)
    np.testing.assert_allclose(so3[0], a0)
    paws, soles = _soles(sk, root[-1:], so3[-1:])
    np.testing.assert_allclose(soles[0], TOP, atol=SOLE_TOL)
    # each paw has the top under it: the landing moved in past the rim (hind paws 0.17 m behind the origin)
    under = query.support_height(paws[0][:, [0, 2]], np.full(4, TOP + 0.05))
    np.testing.assert_allclose(under, TOP, atol=SOLE_TOL)
    # and a paw's length of top behind each paw's ground point (facing +Z): the model's next clip shifts
    # the paws a centimetre or two, and a hind paw on the very rim stepped off it
    heels = ground_points(sk, root[-1], so3[-1])[:, [0, 2]] - [0.0, PAW_LENGTH * sk.body_scale]
    np.testing.assert_allclose(query.support_height(heels, np.full(4, TOP + 0.05)), TOP, atol=SOLE_TOL)
    assert root[:, 1, 3].max() > TOP  # a flight above the top, not a climb through the sofa's side


def test_the_jump_eases_from_a_pose_that_is_not_its_own(sofa_room):
    """Frame 0 is the pose given, and the seam does not pop: the first step is no larger than the
    second. The ease's share of the steps grows as smoothstep's increments (0.04, then 0.11 of the
    difference over 8 frames) while the crouch starts from rest; without the ease the first step
    would carry the whole difference (over 3 cm here)."""
    sk = default_cat().skeleton
    query = SceneQuery(sofa_room, sk.body_length)
    pose, a0 = _start(sk)
    pose[1, 3] += 0.03
    spine = [sk.names.index(n) for n in ("spine1", "spine2", "spine3", "spine4")]
    a0[spine, 1] += 0.3  # a turn's lateral bend
    landing = np.array([SOFA[0][0], TOP, -0.1])
    root, so3 = jump_clip(sk, pose, a0, landing, "jump_up", 30.0, np.random.default_rng(0), query)
    np.testing.assert_allclose(root[0], pose)
    np.testing.assert_allclose(so3[0], a0)
    joints = np.asarray(joint_world_positions(sk, so3[: EASE_FRAMES + 1], root[: EASE_FRAMES + 1]))
    assert np.linalg.norm(joints[EASE_FRAMES] - joints[0], axis=-1).max() > 0.03  # the poses differ
    steps = np.linalg.norm(np.diff(joints, axis=0), axis=-1).max(1)
    assert steps[0] <= steps[1]


def test_the_sampler_plays_the_planners_jump_only_when_asked(sofa_room):
    model = small_model()
    cat = default_cat()
    query = SceneQuery(sofa_room, cat.skeleton.body_length)
    pose, _ = _start(cat.skeleton)
    top = np.array([SOFA[0][0], TOP, -0.1])

    def planner(sample, clip, root_pose):
        return top, BEHAVIOURS.index("jump_up" if clip == 0 else "idle")

    frames = 61
    jumped = sample_motions(model, sofa_room, cat, pose, frames, 1, 0, query=query, goals=planner)[0]
    own = sample_motions(model, sofa_room, cat, pose, frames, 1, 0, query=query, goals=planner, jumps="model")[0]
    assert jumped.num_frames == own.num_frames == frames
    start, a0 = standing_start(cat.skeleton, pose)
    root, _ = jump_clip(cat.skeleton, start, a0, top, "jump_up", 30.0, np.random.default_rng(0), query)
    n = len(root)  # the jump's root does not depend on the draws (they sway the tail)
    np.testing.assert_allclose(jumped.root[:n], root, atol=1e-9)
    _, soles = _soles(cat.skeleton, jumped.root[n - 1:n], jumped.so3[n - 1:n])
    np.testing.assert_allclose(soles[0], TOP, atol=SOLE_TOL)  # it landed on the top
    assert np.abs(own.root[:n, :3, 3] - root[:, :3, 3]).max() > 0.1
    with pytest.raises(ConfigError, match="jumps"):
        sample_motions(model, sofa_room, cat, pose, frames, 1, 0, goals=planner, jumps="hop")


def test_the_config_refuses_an_unknown_jump_source_and_the_cli_default_is_the_configs():
    from pets_usd.cli.main import build_parser

    check_config_choice("jumps", "model", "hop")
    assert build_parser().parse_args(GENERATE_COMMAND).no_rest_expert is not GenerateConfig().rest_expert
    assert build_parser().parse_args(GENERATE_COMMAND + ["--no-rest-expert"]).no_rest_expert is True


def test_a_jump_to_near_the_far_edge_lands_back_from_it(sofa_room):
    """The planner lands a jump as far along the route as the jump reaches, which on a small seat can be
    near its far edge: landing there facing on, the forepaws (0.13 m ahead) would be over it. The spot
    moves back along the jump until all four paws stand on the top."""
    sk = default_cat().skeleton
    query = SceneQuery(sofa_room, sk.body_length)
    pose, a0 = _start(sk)
    far = np.array([SOFA[0][0], TOP, -RIM_Z - 0.05])  # 5 cm from the far edge (z = 0.4)
    root, so3 = jump_clip(sk, pose, a0, far, "jump_up", 30.0, np.random.default_rng(0), query)
    paws, soles = _soles(sk, root[-1:], so3[-1:])
    np.testing.assert_allclose(soles[0], TOP, atol=SOLE_TOL)
    under = query.support_height(paws[0][:, [0, 2]], np.full(4, TOP + 0.05))
    np.testing.assert_allclose(under, TOP, atol=SOLE_TOL)
    assert root[-1, 2, 3] < far[2]  # it moved back


def test_a_jump_down_from_a_top_takes_off_from_the_top(sofa_room):
    """Until session 16 the take-off surface was searched from the root, which stands below its
    surface by the crouch: from the sofa it found the floor, and the cat sank 0.47 m through the seat
    in its first 7 frames instead of crouching on it. While the root is over the sofa it now stays
    above the top less the stance and the jump's crouch."""
    from pets_usd.core.kinematics.legs import STAND_CROUCH
    from pets_usd.synth.behaviours import JUMP_CROUCH

    sk = default_cat().skeleton
    query = SceneQuery(sofa_room, sk.body_length)
    pose = np.eye(4)
    pose[:3, :3] = [[-1, 0, 0], [0, 1, 0], [0, 0, -1]]  # facing -Z, the sofa's near edge ahead
    pose[:3, 3] = (SOFA[0][0], TOP, 0.0)
    pose, a0 = standing_start(sk, pose)
    root, so3 = jump_clip(sk, pose, a0, np.array([SOFA[0][0], 0.0, -1.0]), "jump_down", 30.0,
                          np.random.default_rng(0), query)
    over = root[:, 2, 3] > RIM_Z + 0.05
    lowest = TOP - (STAND_CROUCH + JUMP_CROUCH) * sk.body_scale
    assert over[:10].all() and root[over, 1, 3].min() >= lowest - 1e-6
    _, soles = _soles(sk, root[-1:], so3[-1:])
    np.testing.assert_allclose(soles[0], 0.0, atol=SOLE_TOL)  # it lands on the floor


def test_a_take_off_turn_that_would_step_into_furniture_goes_the_other_way_round(shared_data, tmp_path):
    """On the real bedroom's bench beside the bed (a spot and heading the goal evaluation's jumps
    took off from, session 18), the shorter turn to face the bed puts paws inside it."""
    from pets_usd.core.geometry.rotations import yaw_of
    from pets_usd.generate.synth_clips import (builder_at, eased_and_solved, frames_with_paw_inside, scene_surface,
                                               surface_under)
    from pets_usd.ingest.meshes import import_mesh

    path = import_mesh(shared_data / "rooms" / "van-gogh-room.mesh.ply", tmp_path / "bedroom.usda", up="z")
    cat = default_cat()
    sk = cat.skeleton
    query = SceneQuery(read_scene_geometry(Usd.Stage.Open(str(path))), sk.body_length, float(cat.points[:, 1].max()))
    top = np.array([0.8, 0.78, -0.55])  # on the bed
    x, z, yaw = 0.55, 0.10, 0.524
    pose = np.eye(4)
    pose[:3, :3] = [[np.cos(yaw), 0, np.sin(yaw)], [0, 1, 0], [-np.sin(yaw), 0, np.cos(yaw)]]
    pose[:3, 3] = (x, query.support_height(np.array([[x, z]]), np.array([0.7]))[0], z)
    pose, a0 = standing_start(sk, pose)
    assert frames_with_paw_inside(query, sk, pose[None], a0[None]) == 0
    root, so3 = jump_clip(sk, pose, a0, top, "jump_up", 30.0, np.random.default_rng(0), query)
    feet = ground_points(sk, pose, a0)
    rig, builder = builder_at(sk, pose, feet, surface_under(query, sk, pose, feet), 30.0, np.random.default_rng(0))
    builder.jump(root[-1, [0, 2], 3], scene_surface("bed", 0.78), "jump_up")  # the shorter way, to the same landing
    short = frames_with_paw_inside(query, sk, *eased_and_solved(sk, rig, builder.keys(), pose, a0, feet))
    assert frames_with_paw_inside(query, sk, root, so3) < short
    turned = np.unwrap([float(yaw_of(r[:3, :3])) for r in root])
    assert np.ptp(turned) > np.pi  # it went the long way round
