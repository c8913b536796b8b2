import numpy as np
import pytest
from pxr import Sdf, Usd, UsdGeom, UsdSkel

from pets_usd.core.geometry.rotations import axis_angle_to_matrix
from pets_usd.core.kinematics.skinning import pose_points
from pets_usd.core.species.template import default_cat
from pets_usd.usd.animation import read_animation, write_animation
from pets_usd.usd.asset import write_cat_asset
from pets_usd.usd.schema import Provenance, read_provenance
from pets_usd.usd.shot import write_shot
from pets_usd.usd.stage import StageFrame
from tests.foundation_helpers import random_motion, usd_skinned_world_points


@pytest.fixture(scope="module")
def asset(tmp_path_factory):
    path = tmp_path_factory.mktemp("asset") / "cat.usda"
    return write_cat_asset(default_cat(), path)


def _compose(tmp_path, anim, asset, frame):
    scene = tmp_path / "room.usda"
    stage = Usd.Stage.CreateNew(str(scene))
    UsdGeom.Xform.Define(stage, "/Room")
    stage.SetDefaultPrim(stage.GetPrimAtPath("/Room"))
    UsdGeom.SetStageUpAxis(stage, frame.up_axis)
    UsdGeom.SetStageMetersPerUnit(stage, frame.meters_per_unit)
    stage.Save()
    return write_shot(tmp_path / "shot.usda", scene, asset, {"sample_0": anim}, frame, 30.0, 0, 59)


@pytest.mark.parametrize("frame", [StageFrame("Y", 1.0), StageFrame("Z", 0.01)], ids=["y_m", "z_cm"])
def test_motion_round_trip_through_usd(tmp_path, asset, frame, usd_assert_valid):
    motion = random_motion(60)
    prov = Provenance(model_id="test", seed=7, source="unit", start_pose=motion.root[0])
    anim = write_animation(motion, tmp_path / "anim.usda", default_cat().skeleton, frame=frame, provenance=prov)
    usd_assert_valid(anim)
    shot = _compose(tmp_path, anim, asset, frame)
    usd_assert_valid(shot)
    back = read_animation(shot)
    assert back.fps == 30.0 and back.num_frames == 60 and back.labels == motion.labels
    np.testing.assert_allclose(back.root, motion.root, atol=1e-6)
    np.testing.assert_allclose(axis_angle_to_matrix(back.so3), axis_angle_to_matrix(motion.so3), atol=1e-6)
    stage = Usd.Stage.Open(str(shot))
    anim_prim = stage.GetPrimAtPath("/Shot/Cat/Motion")
    assert anim_prim.IsA(UsdSkel.Animation)
    got = read_provenance(anim_prim)
    assert got.seed == 7 and got.model_id == "test"
    np.testing.assert_allclose(got.start_pose, motion.root[0])


def test_constant_channels_are_defaults_and_layer_has_only_overs_on_asset(tmp_path):
    """Sparse authoring: joint translations and scales (constant) are one default each; rotations
    and the moving root are sampled at every frame; a single behaviour label is a default."""
    motion = random_motion(5)
    motion.labels = ["walk"] * 5
    path = write_animation(motion, tmp_path / "anim.usda", default_cat().skeleton)
    layer = Sdf.Layer.FindOrOpen(str(path))
    assert layer.GetPrimAtPath("/Cat").specifier == Sdf.SpecifierOver
    assert layer.GetPrimAtPath("/Cat/Skel").specifier == Sdf.SpecifierOver
    assert layer.ListTimeSamplesForPath("/Cat/Motion.rotations") == [0, 1, 2, 3, 4]
    assert layer.ListTimeSamplesForPath("/Cat.xformOp:translate") == [0, 1, 2, 3, 4]
    for name in ("translations", "scales", "pets:behavior"):
        assert layer.ListTimeSamplesForPath(f"/Cat/Motion.{name}") == []
        assert layer.GetAttributeAtPath(f"/Cat/Motion.{name}").default is not None
    np.testing.assert_array_equal(np.asarray(layer.GetAttributeAtPath("/Cat/Motion.translations").default),
                                  default_cat().skeleton.local_rest_translations().astype(np.float32))
    stage = Usd.Stage.Open(layer)
    assert stage.GetTimeCodesPerSecond() == 30 and stage.GetEndTimeCode() == 4
    assert UsdGeom.GetStageUpAxis(stage) == "Y" and UsdGeom.GetStageMetersPerUnit(stage) == 1
    assert stage.GetPrimAtPath("/Cat/Motion").GetAttribute("pets:behavior").Get(3) == "walk"


def _dense_reference(motion, skeleton, path):
    """The same motion with every channel time-sampled at every frame (Usd API), the layout before sparse authoring."""
    from pxr import Gf, Vt

    from pets_usd.core.geometry.rotations import axis_angle_to_quaternion, matrix_to_quaternion

    stage = Usd.Stage.CreateNew(str(path))
    root = stage.OverridePrim("/Cat")
    xf = UsdGeom.Xformable(root)
    t_op, o_op = xf.AddTranslateOp(), xf.AddOrientOp(UsdGeom.XformOp.PrecisionDouble)
    UsdSkel.BindingAPI.Apply(stage.OverridePrim("/Cat/Skel")).CreateAnimationSourceRel().SetTargets([Sdf.Path("/Cat/Motion")])
    anim = UsdSkel.Animation.Define(stage, "/Cat/Motion")
    anim.CreateJointsAttr(Vt.TokenArray(skeleton.joint_paths))
    tr, ro, sc = anim.CreateTranslationsAttr(), anim.CreateRotationsAttr(), anim.CreateScalesAttr()
    quats = axis_angle_to_quaternion(motion.so3).astype(np.float32)[..., [1, 2, 3, 0]]
    rest = Vt.Vec3fArray.FromNumpy(skeleton.local_rest_translations().astype(np.float32))
    ones = Vt.Vec3hArray.FromNumpy(np.ones((skeleton.num_joints, 3), np.float16))
    for i in range(motion.num_frames):
        t = Usd.TimeCode(i)
        tr.Set(rest, t)
        sc.Set(ones, t)
        ro.Set(Vt.QuatfArray.FromNumpy(quats[i]), t)
        t_op.Set(Gf.Vec3d(*motion.root[i, :3, 3].tolist()), t)
        o_op.Set(Gf.Quatd(*matrix_to_quaternion(motion.root[i, :3, :3]).tolist()), t)
    stage.SetDefaultPrim(root)
    stage.Save()
    return path


@pytest.mark.parametrize("still", [False, True], ids=["moving", "still_pet"])
def test_sparse_layer_resolves_like_the_dense_one_through_usdskel(tmp_path, asset, still):
    """UsdSkel computes the same joint-local transforms and root transform from the sparse layer as
    from every channel sampled at every frame, at every frame and between frames."""
    sk = default_cat().skeleton
    motion = random_motion(12)
    if still:  # a pet that holds one pose in one place: every channel is constant
        motion.root[:] = motion.root[0]
        motion.so3[:] = motion.so3[0]
    sparse = write_animation(motion, tmp_path / "sparse.usda", sk)
    dense = _dense_reference(motion, sk, tmp_path / "dense.usda")
    if still:
        assert Sdf.Layer.FindOrOpen(str(sparse)).ListTimeSamplesForPath("/Cat/Motion.rotations") == []
    assert sparse.stat().st_size < dense.stat().st_size
    queries = []
    for layer in (sparse, dense):
        stage = Usd.Stage.Open(str(layer))
        cache = UsdSkel.Cache()
        anim_query = cache.GetAnimQuery(UsdSkel.Animation(stage.GetPrimAtPath("/Cat/Motion")))
        queries.append((stage, anim_query, UsdGeom.Xformable(stage.GetPrimAtPath("/Cat"))))
    for t in [*range(12), 3.5, 10.25]:
        (_, qa, xa), (_, qb, xb) = queries
        la, lb = qa.ComputeJointLocalTransforms(t), qb.ComputeJointLocalTransforms(t)
        np.testing.assert_array_equal(np.array(la), np.array(lb))  # identical floats: the same values authored
        np.testing.assert_array_equal(np.array(xa.ComputeLocalToWorldTransform(t)), np.array(xb.ComputeLocalToWorldTransform(t)))
    # read back through a shot spanning the motion (a still pet's frames are the shot's time range)
    shot = write_shot(tmp_path / "shot.usda", None, asset, {"sample_0": sparse}, StageFrame("Y", 1.0), 30.0, 0, 11)
    back = read_animation(shot)
    assert back.num_frames == 12
    np.testing.assert_allclose(back.root, motion.root, atol=1e-6)
    np.testing.assert_allclose(axis_angle_to_matrix(back.so3), axis_angle_to_matrix(motion.so3), atol=1e-6)


def test_skinned_shot_on_z_up_cm_stage_lands_where_canonical_says(tmp_path, asset):
    """UsdSkel's skinning of the composed Z-up centimetre shot equals our posed mesh in stage units."""
    frame = StageFrame("Z", 0.01)
    cat = default_cat()
    motion = random_motion(3, scale=0.2)
    anim = write_animation(motion, tmp_path / "anim.usda", cat.skeleton, frame=frame)
    shot = _compose(tmp_path, anim, asset, frame)
    stage = Usd.Stage.Open(str(shot))
    for t in range(3):
        usd_world = usd_skinned_world_points(stage, "/Shot/Cat", t)
        ours = pose_points(cat.skeleton, cat.points, cat.joint_indices, cat.joint_weights, motion.so3[t], motion.root[t])
        ours_stage = (frame.canonical_to_stage() @ np.c_[ours, np.ones(len(ours))].T).T[:, :3]
        assert np.abs(usd_world - ours_stage).max() < 1e-5 * 45  # 1e-5 of body length, in cm


def test_same_motion_same_bytes(tmp_path):
    sk = default_cat().skeleton
    a = write_animation(random_motion(20), tmp_path / "a.usda", sk)
    b = write_animation(random_motion(20), tmp_path / "b.usda", sk)
    assert a.read_bytes() == b.read_bytes()
