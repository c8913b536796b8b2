import numpy as np
import torch
from scipy.spatial.transform import Rotation

from pets_usd.core.kinematics.skinning import forward_kinematics, skin_points, skinning_transforms
from pets_usd.core.species.quad import quad_skeleton


def reference_fk(rest, parents, so3):
    """Independent FK: scipy rotations, explicit loop, Lab4D's convention."""
    out = []
    for i, p in enumerate(parents):
        local = np.eye(4)
        local[:3, :3] = Rotation.from_rotvec(so3[i]).as_matrix()
        local[:3, 3] = rest[i] - (rest[p] if p >= 0 else 0)
        out.append(local if p < 0 else out[p] @ local)
    return np.stack(out)


def test_fk_matches_reference():
    s = quad_skeleton()
    rng = np.random.default_rng(1)
    for _ in range(5):
        so3 = rng.normal(0, 0.7, (25, 3))
        np.testing.assert_allclose(forward_kinematics(s.rest_positions, s.parents, so3),
                                   reference_fk(s.rest_positions, s.parents, so3), atol=1e-12)


def test_rest_pose_is_identity_skinning():
    s = quad_skeleton()
    xf = skinning_transforms(s.rest_positions, s.parents, np.zeros((25, 3)))
    np.testing.assert_allclose(xf, np.broadcast_to(np.eye(4), xf.shape), atol=1e-12)


def test_dqs_equals_lbs_for_single_influence_and_preserves_volume():
    rng = np.random.default_rng(2)
    pts = rng.normal(size=(50, 3))
    idx = np.zeros((50, 2), dtype=np.int32)
    idx[:, 1] = 1
    w = np.tile([[1.0, 0.0]], (50, 1))
    rest = np.array([[0.0, 0, 0], [0, 1, 0]])
    xf = skinning_transforms(rest, [-1, 0], np.array([[0.3, 0.2, 0.1], [0, 0, 1.2]]))
    np.testing.assert_allclose(skin_points(pts, idx, w, xf, "dqs"), skin_points(pts, idx, w, xf, "lbs"), atol=1e-12)
    # a 50/50 blend of a 180-degree twist collapses under LBS but not under DQS
    w2 = np.tile([[0.5, 0.5]], (50, 1))
    xf2 = skinning_transforms(rest, [-1, 0], np.array([[0, 0, 0], [0, np.pi * 0.9, 0]]))
    ring = np.stack([np.cos(np.linspace(0, 6, 50)), np.full(50, 1.0), np.sin(np.linspace(0, 6, 50))], 1)
    r_lbs = np.linalg.norm(skin_points(ring, idx, w2, xf2, "lbs")[:, [0, 2]], axis=1)
    r_dqs = np.linalg.norm(skin_points(ring, idx, w2, xf2, "dqs")[:, [0, 2]], axis=1)
    assert r_lbs.mean() < 0.5 and abs(r_dqs.mean() - 1) < 1e-6


def test_torch_and_numpy_agree_and_gradients_flow():
    s = quad_skeleton()
    so3 = torch.randn(3, 25, 3, dtype=torch.float64, requires_grad=True)
    pts = np.random.default_rng(0).normal(size=(20, 3)) * 0.1
    idx = np.random.default_rng(1).integers(0, 25, (20, 4)).astype(np.int32)
    w = np.full((20, 4), 0.25)
    xf = skinning_transforms(s.rest_positions, s.parents, so3)
    out = skin_points(pts, idx, w, xf, "dqs")
    out.sum().backward()
    assert so3.grad is not None and torch.isfinite(so3.grad).all()
    ref = skin_points(pts, idx, w, skinning_transforms(s.rest_positions, s.parents, so3.detach().numpy()), "dqs")
    np.testing.assert_allclose(out.detach().numpy(), ref, atol=1e-12)
