"""The synth's rests the sampler plays where the planner asks for one. A lie: the body lowered onto the
surface under the pet (a sofa's top, not the floor beneath it), clips that join exactly, a get-up before
the model walks on, and the model's own clips only when ``lies="model"`` or where the pet is not there
yet. A sit: the body pitched up with the paws where they stood, read as a sit, and the model's own
clips with ``sits="model"``."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Usd

from pets_usd.core.errors import ConfigError
from pets_usd.core.kinematics.legs import LIE_LOWERING, STAND_CROUCH
from pets_usd.core.kinematics.skinning import joint_world_positions
from pets_usd.core.motion import BEHAVIOURS
from pets_usd.core.species.template import default_cat
from pets_usd.generate.evaluate_scene import paws_inside
from pets_usd.generate.goal_metrics import behaviour_at_end
from pets_usd.generate.resting import RestEpisode, rest_frames, rest_rig
from pets_usd.generate.sampling import sample_motions, standing_start
from pets_usd.generate.scene_query import SceneQuery
from pets_usd.generate.synth_clips import EASE_FRAMES
from pets_usd.model.locomotion import paw_positions
from pets_usd.synth.behaviours import LIE_DOWN_S, LIE_UP_S, SIT_DOWN_S, SIT_UP_S, CatRig
from pets_usd.usd.scene import read_scene_geometry
from tests.generate.helpers import check_config_choice, small_model
from tests.generate.test_goals import SOFA, furnished_stage

TOP = SOFA[0][1] + SOFA[1][1] / 2  # 0.45 m
FPS = 30.0
# the legs are solved analytically onto the surface: soles within 1 mm of it
SOLE_TOL = 1e-3
# the 8 eased frames lower the body 1.5 cm while the leg angles blend two solutions: a few mm
EASE_SOLE_TOL = 3e-3


@pytest.fixture(scope="module")
def sofa_room(tmp_path_factory):
    path = furnished_stage(tmp_path_factory.mktemp("resting") / "room.usda")
    return read_scene_geometry(Usd.Stage.Open(str(path)))


def _soles(sk, root, so3):
    joints = np.asarray(joint_world_positions(sk, so3, root))
    paws = list(sk.paw_joints)
    return joints[:, paws, 1] - sk.rest_positions[paws, 1]


def _standing(sk, x, y, z):
    pose = np.eye(4)
    pose[:3, 3] = (x, y, z)
    return standing_start(sk, pose)


def test_a_lie_on_a_top_lowers_the_body_onto_it_and_its_clips_join(sofa_room):
    """On the sofa the body goes down LIE_LOWERING onto the top (0.45 m), soles on the top, over
    LIE_DOWN_S; the next clip starts on the frame the last one ended on. The surface is searched
    from above the paws: searched from the root (which stands below its surface by the crouch) it
    found the floor, and the cat sank 0.45 m into the sofa."""
    sk = default_cat().skeleton
    query = SceneQuery(sofa_room, sk.body_length)
    pose, a0 = _standing(sk, SOFA[0][0], TOP, 0.0)
    lie = RestEpisode("lie", pose, a0, seed=3)
    root, so3 = rest_frames(sk, lie, 48, FPS, query)
    np.testing.assert_allclose(root[0], pose)
    np.testing.assert_allclose(so3[0], a0)
    assert len(root) == 49
    down = int(round(LIE_DOWN_S * FPS))
    np.testing.assert_allclose(root[down:, 1, 3], TOP - (STAND_CROUCH + LIE_LOWERING) * sk.body_scale, atol=1e-9)
    soles = _soles(sk, root, so3)
    np.testing.assert_allclose(soles[EASE_FRAMES:], TOP, atol=SOLE_TOL)
    # while easing, the leg angles blend the given ones with the solved ones (both on the top at
    # frame 0): off it by under EASE_SOLE_TOL
    np.testing.assert_allclose(soles[:EASE_FRAMES], TOP, atol=EASE_SOLE_TOL)
    more, more_so3 = rest_frames(sk, lie.after(48), 48, FPS, query)
    np.testing.assert_allclose(more[0], root[-1], atol=1e-12)
    np.testing.assert_allclose(more_so3[0], so3[-1], atol=1e-12)


def test_getting_up_goes_on_from_where_the_lie_got_to_and_ends_standing(sofa_room):
    sk = default_cat().skeleton
    query = SceneQuery(sofa_room, sk.body_length)
    pose, a0 = _standing(sk, 0.0, 0.0, -1.0)
    lie = RestEpisode("lie", pose, a0, seed=1)
    root, so3 = rest_frames(sk, lie, 96, FPS, query)
    up, up_so3 = rest_frames(sk, lie.after(96), 0, FPS, query, get_up=True)
    np.testing.assert_allclose(up[0], root[-1], atol=1e-12)
    np.testing.assert_allclose(up_so3[0], so3[-1], atol=1e-12)
    assert len(up) - 1 == int(round(LIE_UP_S * FPS))
    np.testing.assert_allclose(up[-1, :3, 3], pose[:3, 3], atol=1e-9)  # standing where it lay down
    np.testing.assert_allclose(_soles(sk, up, up_so3), 0.0, atol=SOLE_TOL)


def _on_the_floor(sofa_room):
    """The small untrained model, the template cat, its skeleton, the room's query, and the cat standing
    on the floor 1 m in front of the sofa with that spot as its rest's."""
    cat = default_cat()
    pose, _ = _standing(cat.skeleton, 0.0, 0.0, -1.0)
    return small_model(), cat, cat.skeleton, SceneQuery(sofa_room, cat.skeleton.body_length), pose, pose[:3, 3].copy()


def _planner_lying_at(spot, lie_clips, behaviour="lie"):
    def planner(sample, clip, root_pose):
        return spot, BEHAVIOURS.index(behaviour if clip < lie_clips else "walk")
    return planner


def test_the_sampler_lies_where_it_is_asked_and_gets_up_when_the_planner_moves_on(sofa_room):
    """Three lie clips, then walk clips to the same spot: the motion reads as a lie at the end of the
    lie (with an untrained model, which does not lower the body, it does not), and the get-up ends
    at the standing height before the model goes on."""
    model, cat, sk, query, pose, spot = _on_the_floor(sofa_room)
    keep = 12  # chain_stride of the small model's 16 steps
    lay = 3 * keep + 1  # longer than the lowering, so the get-up starts from the full lie
    frames = lay + int(round(LIE_UP_S * FPS)) + 2 * keep
    seams = []
    loaf = sample_motions(model, sofa_room, cat, pose, frames, 1, 0, query=query, goals=_planner_lying_at(spot, 3),
                          seams=seams)[0]
    own = sample_motions(model, sofa_room, cat, pose, frames, 1, 0, query=query, goals=_planner_lying_at(spot, 3),
                         lies="model")[0]
    assert loaf.num_frames == own.num_frames == frames
    assert behaviour_at_end(_head(loaf, lay), sk, query, window=0.3) == "lie"
    assert behaviour_at_end(_head(own, lay), sk, query, window=0.3) != "lie"
    standing = pose[1, 3]
    up = lay - 1 + int(round(LIE_UP_S * FPS))
    assert loaf.root[up, 1, 3] == pytest.approx(standing, abs=1e-9)
    # where the segments join: three lie clips, the get-up, then the model's clips
    assert seams[0].tolist() == [keep, 2 * keep, 3 * keep, up, up + keep][: len(seams[0])] and len(seams[0]) >= 4
    with pytest.raises(ConfigError, match="lies"):
        sample_motions(model, sofa_room, cat, pose, frames, 1, 0, goals=_planner_lying_at(spot, 3), lies="nap")


def _head(motion, frames):
    from pets_usd.core.motion import Motion

    return Motion(motion.fps, motion.root[:frames], motion.so3[:frames])


def test_a_pet_not_yet_at_its_spot_walks_on_instead_of_lying(sofa_room):
    """The planner labels a clip ``lie`` once it counts the pet arrived, which includes running out of
    clips; a lie farther than the arrival distance from its spot would freeze the pet short of it."""
    model = small_model()
    cat = default_cat()
    query = SceneQuery(sofa_room, cat.skeleton.body_length)
    pose, _ = _standing(cat.skeleton, 0.0, 0.0, -1.0)
    far = pose[:3, 3] + np.array([0.6, 0.0, 0.0])
    m = sample_motions(model, sofa_room, cat, pose, 25, 1, 0, query=query, goals=_planner_lying_at(far, 9))[0]
    assert behaviour_at_end(m, cat.skeleton, query, window=0.3) != "lie"


def test_the_config_refuses_an_unknown_lie_source_and_the_cli_default_is_the_configs():
    check_config_choice("lies", "model", "nap")


def test_a_pet_with_a_paw_in_furniture_does_not_lie_down_there(sofa_room):
    """Standing against the sofa's side with its forepaws in the sofa's box, a lie would hold them there
    for every frame it lasts (96 frames of one procedural goal, session 16): the model plays on."""
    model = small_model()
    cat = default_cat()
    sk = cat.skeleton
    query = SceneQuery(sofa_room, sk.body_length)
    pose = np.eye(4)
    pose[:3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]  # facing +X, the sofa's side (x = 0.7) ahead
    pose[:3, 3] = (SOFA[0][0] - SOFA[1][0] / 2 - 0.12, 0.0, 0.0)
    start, a0 = standing_start(sk, pose)
    assert paws_inside(query, paw_positions(start[None], a0[None], sk)).any()  # the set-up: a paw in the sofa
    clear = start.copy()
    clear[0, 3] -= 0.3
    for where, lies in ((start, False), (clear, True)):
        m = sample_motions(model, sofa_room, cat, where, 37, 1, 0, query=query,
                           goals=_planner_lying_at(where[:3, 3].copy(), 9))[0]
        assert (behaviour_at_end(m, sk, query, window=0.3) == "lie") is lies


def test_a_sit_pitches_the_body_up_on_the_paws_where_they_stood_and_stands_up_there(sofa_room):
    """On the sofa's top the body pitches up to the rig's sit pitch over SIT_DOWN_S, the paws' ground
    points stay where the pet stood (soles on the top), and the get-up ends where it sat down."""
    from pets_usd.generate.synth_clips import ground_points

    sk = default_cat().skeleton
    query = SceneQuery(sofa_room, sk.body_length)
    pose, a0 = _standing(sk, SOFA[0][0], TOP, 0.0)
    sit = RestEpisode("sit", pose, a0, seed=2)
    rig = rest_rig(sk, default_cat())
    root, so3 = rest_frames(sk, sit, 48, FPS, query, rig=rig)
    np.testing.assert_allclose(root[0], pose)
    down = int(round(SIT_DOWN_S * FPS))
    pitch = np.arcsin(root[:, 1, 2])  # the body's forward axis above the horizontal
    np.testing.assert_allclose(pitch[down:], CatRig(sk, template=default_cat()).sit_pitch(), atol=1e-9)
    feet = np.stack([ground_points(sk, r, a) for r, a in zip(root, so3)])
    still = np.repeat(feet[:1, :, [0, 2]], len(feet), 0)
    np.testing.assert_allclose(feet[EASE_FRAMES:, :, [0, 2]], still[EASE_FRAMES:], atol=SOLE_TOL)
    np.testing.assert_allclose(feet[:EASE_FRAMES, :, [0, 2]], still[:EASE_FRAMES], atol=EASE_SOLE_TOL)  # leg angles blend
    np.testing.assert_allclose(_soles(sk, root, so3)[EASE_FRAMES:], TOP, atol=SOLE_TOL)
    up, up_so3 = rest_frames(sk, sit.after(48), 0, FPS, query, get_up=True, rig=rig)
    np.testing.assert_allclose(up[0], root[-1], atol=1e-12)
    assert len(up) - 1 == int(round(SIT_UP_S * FPS))
    np.testing.assert_allclose(up[-1], pose, atol=1e-9)


def test_the_sampler_sits_where_it_is_asked_unless_the_model_plays_the_sits(sofa_room):
    """Three sit clips at the pet's spot read as a sit (``sits="synth"``, the default); with
    ``sits="model"`` the untrained model plays them and does not sit. The rest expert is the model's
    business: without one, the model plays a sit as any other clip."""
    model, cat, sk, query, pose, spot = _on_the_floor(sofa_room)
    keep = 12
    frames = 3 * keep + 1
    synth = sample_motions(model, sofa_room, cat, pose, frames, 1, 0, query=query,
                           goals=_planner_lying_at(spot, 3, "sit"))[0]
    own = sample_motions(model, sofa_room, cat, pose, frames, 1, 0, query=query,
                         goals=_planner_lying_at(spot, 3, "sit"), sits="model")[0]
    assert behaviour_at_end(synth, sk, query, window=0.3) == "sit"
    assert behaviour_at_end(own, sk, query, window=0.3) != "sit"
    check_config_choice("sits", "model", "perch")


def test_a_clip_that_reaches_its_rest_spot_is_cut_where_it_arrives():
    """Walking onto a spot it is to sit or lie at, the clip ends at the first frame within the planner's
    arrival distance, so the rest starts there rather than a whole clip later (sits and lies had
    arrived too late to settle before the shot ended). A clip that starts there (a rest refused for a
    paw in furniture) or arrives only at its last frame is not cut."""
    from pets_usd.generate.goals import ARRIVE
    from pets_usd.generate.sampling import _arrival_frame

    world = np.repeat(np.eye(4)[None], 13, 0)
    world[:, 2, 3] = np.linspace(0.0, 0.6, 13)  # 5 cm a frame towards z = 0.6
    goal = np.array([0.0, 0.0, 0.62])  # within ARRIVE (0.15 m) from z = 0.47 on: frame 10, z = 0.5
    first = int(np.flatnonzero(goal[2] - world[:, 2, 3] <= ARRIVE)[0])
    assert _arrival_frame(world, goal, 1.0) == first == 10
    assert _arrival_frame(world, np.array([0.0, 0.0, 0.05]), 1.0) is None  # there from the first frame
    assert _arrival_frame(world, np.array([0.0, 0.0, 0.6 + ARRIVE - 0.01]), 1.0) is None  # only the last
    assert _arrival_frame(world, np.array([0.0, 0.0, 2.0]), 1.0) is None  # not reached
