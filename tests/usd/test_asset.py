import numpy as np
import pytest
from pxr import Usd, UsdSkel

from pets_usd.core.errors import OutputExistsError
from pets_usd.core.kinematics.skinning import skin_points, skinning_transforms
from pets_usd.core.species.template import default_cat
from pets_usd.usd.asset import read_cat_asset, write_cat_asset


@pytest.fixture(scope="module")
def cat():
    return default_cat()


@pytest.mark.parametrize("method", ["dqs", "lbs"])
def test_asset_validates_and_usdskel_skinning_matches_ours(tmp_path, cat, method, usd_assert_valid):
    path = write_cat_asset(cat, tmp_path / "cat.usda", skinning=method)
    usd_assert_valid(path)
    stage = Usd.Stage.Open(str(path))
    assert stage.GetDefaultPrim().GetPath() == "/Cat"
    skel = UsdSkel.Skeleton(stage.GetPrimAtPath("/Cat/Skel"))
    cache = UsdSkel.Cache()
    root = UsdSkel.Root(stage.GetPrimAtPath("/Cat"))
    cache.Populate(root, Usd.TraverseInstanceProxies())
    skel_query = cache.GetSkelQuery(skel)
    skinning = cache.GetSkinningQuery(stage.GetPrimAtPath("/Cat/Geom/Body"))
    assert skinning.GetSkinningMethod() == {"dqs": "dualQuaternion", "lbs": "classicLinear"}[method]
    rng = np.random.default_rng(3)
    s = cat.skeleton
    for _ in range(10):
        so3 = rng.normal(0, 0.5, (25, 3))
        xf = skinning_transforms(s.rest_positions, s.parents, so3)
        from pxr import Gf, Vt

        usd_xf = Vt.Matrix4dArray([Gf.Matrix4d(m.T.tolist()) for m in xf])
        points = Vt.Vec3fArray.FromNumpy(cat.points.astype(np.float32))
        assert skinning.ComputeSkinnedPoints(usd_xf, points, Usd.TimeCode.Default())
        ours = skin_points(cat.points, cat.joint_indices, cat.joint_weights, xf, method)
        err = np.abs(np.asarray(points, dtype=np.float64) - ours).max()
        assert err < 1e-5 * s.body_length, err
    assert skel_query.GetJointOrder()[7] == s.joint_paths[7]


def test_asset_round_trip(tmp_path, cat):
    path = write_cat_asset(cat, tmp_path / "cat.usdc")
    back = read_cat_asset(path)
    np.testing.assert_allclose(back.points, cat.points, atol=1e-6)
    np.testing.assert_array_equal(back.faces, cat.faces)
    np.testing.assert_array_equal(back.joint_indices, cat.joint_indices)
    np.testing.assert_allclose(back.joint_weights, cat.joint_weights, atol=1e-6)
    np.testing.assert_allclose(back.skeleton.rest_positions, cat.skeleton.rest_positions, atol=1e-12)
    assert back.skeleton.names == cat.skeleton.names and back.skeleton.limb_joints == cat.skeleton.limb_joints


def test_asset_is_deterministic_and_never_overwrites(tmp_path, cat):
    a = write_cat_asset(cat, tmp_path / "a.usda")
    b = write_cat_asset(cat, tmp_path / "b.usda")
    assert a.read_bytes() == b.read_bytes()
    with pytest.raises(OutputExistsError):
        write_cat_asset(cat, a)
    write_cat_asset(cat, a, force=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.usda", "b.usda"]
