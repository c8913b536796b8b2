import numpy as np
import trimesh

from pets_usd.core.species.bones import gaussian_bones, skinning_weights
from pets_usd.core.species.template import default_cat


def test_template_mesh_is_watertight_cat_sized():
    cat = default_cat()
    assert 10_000 <= cat.num_vertices <= 30_000
    mesh = trimesh.Trimesh(cat.points, cat.faces, process=False)
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    lo, hi = cat.points.min(0), cat.points.max(0)
    assert abs(lo[1]) < 1e-6  # stands on y = 0
    assert 0.3 < hi[1] < 0.45 and 0.12 < hi[0] - lo[0] < 0.25
    assert cat.uvs.shape == (cat.num_vertices, 2) and 0 <= cat.uvs.min() and cat.uvs.max() <= 1
    # normals point outwards and agree with the faces' winding
    fn = mesh.face_normals
    assert np.mean(np.einsum("ij,ij->i", fn, cat.normals[cat.faces].mean(1)) > 0) > 0.99


def test_weights_sparse_normalised_and_follow_bones():
    cat = default_cat()
    assert cat.joint_indices.shape == cat.joint_weights.shape == (cat.num_vertices, 4)
    np.testing.assert_allclose(cat.joint_weights.sum(1), 1, atol=1e-5)
    assert (np.diff(cat.joint_weights, axis=1) <= 1e-7).all()  # sorted, dominant first
    dom = cat.dominant_joint()
    names = cat.skeleton.names
    # vertices of the lowest, front-left paw belong to the left front leg
    left_front = cat.points[:, 0] > 0.03
    low_front = (cat.points[:, 1] < 0.02) & (cat.points[:, 2] > 0.05) & left_front
    assert {names[j] for j in np.unique(dom[low_front])} <= {"L_hand", "L_wrist"}
    assert len(cat.limb_vertex_ids()) > 1000 and len(cat.paw_vertex_ids()) > 200


def test_softmax_temperature_and_residual():
    cat = default_cat()
    bones = gaussian_bones(cat.skeleton)
    pts = cat.points[:200]
    _, sharp = skinning_weights(pts, bones, temperature=0.1)
    _, soft = skinning_weights(pts, bones, temperature=10.0)
    assert sharp[:, 0].mean() > soft[:, 0].mean()
    residual = np.zeros((len(pts), 25))
    residual[:, 16] = 1e6
    idx, _ = skinning_weights(pts, bones, residual=residual)
    assert (idx[:, 0] == 16).all()
