"""Property-based tests of the SE(3), rotation and skinning maths."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pets_usd.core.geometry.rotations import (
    axis_angle_to_matrix,
    matrix_to_axis_angle,
    matrix_to_quaternion,
    matrix_to_rot6d,
    quaternion_to_matrix,
    rot6d_to_matrix,
)
from pets_usd.core.geometry.se3 import invert_rigid, make_rigid, transform_points
from pets_usd.core.kinematics.skinning import skin_points, skinning_transforms
from pets_usd.core.species.quad import quad_skeleton

finite = st.floats(-4.0, 4.0, allow_nan=False, allow_infinity=False)
vec3 = arrays(np.float64, 3, elements=finite)
SKEL = quad_skeleton()


@given(vec3)
def test_rotation_is_orthonormal_and_round_trips(aa):
    r = axis_angle_to_matrix(aa)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-10)
    assert abs(np.linalg.det(r) - 1) < 1e-10
    np.testing.assert_allclose(axis_angle_to_matrix(matrix_to_axis_angle(r)), r, atol=1e-8)
    np.testing.assert_allclose(quaternion_to_matrix(matrix_to_quaternion(r)), r, atol=1e-10)
    np.testing.assert_allclose(rot6d_to_matrix(matrix_to_rot6d(r)), r, atol=1e-10)


@given(vec3, vec3, arrays(np.float64, (5, 3), elements=finite))
def test_rigid_inverse_undoes_transform(aa, t, pts):
    m = make_rigid(axis_angle_to_matrix(aa), t)
    np.testing.assert_allclose(invert_rigid(m) @ m, np.eye(4), atol=1e-10)
    np.testing.assert_allclose(transform_points(invert_rigid(m), transform_points(m, pts)), pts, atol=1e-9)


@settings(max_examples=30, deadline=None)
@given(arrays(np.float64, (25, 3), elements=st.floats(-2, 2)), vec3, vec3)
def test_skinning_is_equivariant_to_a_rigid_root(so3, aa, t):
    """Skinning then moving the whole body equals moving every joint transform first (DQS and LBS)."""
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(30, 3)) * 0.1
    idx = rng.integers(0, 25, (30, 3)).astype(np.int32)
    w = rng.random((30, 3)) + 0.1
    w /= w.sum(1, keepdims=True)
    xf = skinning_transforms(SKEL.rest_positions, SKEL.parents, so3)
    root = make_rigid(axis_angle_to_matrix(aa), t)
    for method in ("dqs", "lbs"):
        a = transform_points(root, skin_points(pts, idx, w, xf, method))
        b = skin_points(pts, idx, w, root @ xf, method)
        np.testing.assert_allclose(a, b, atol=1e-9)


@settings(max_examples=30, deadline=None)
@given(arrays(np.float64, (25, 3), elements=st.floats(-2, 2)))
def test_dqs_of_rigid_parts_keeps_distances(so3):
    """A vertex bound to one joint moves rigidly: distances to that joint's other vertices are kept."""
    rng = np.random.default_rng(1)
    pts = rng.normal(size=(10, 3)) * 0.1
    idx = np.full((10, 2), 7, dtype=np.int32)
    w = np.tile([[0.6, 0.4]], (10, 1))
    out = skin_points(pts, idx, w, skinning_transforms(SKEL.rest_positions, SKEL.parents, so3), "dqs")
    d0 = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    d1 = np.linalg.norm(out[:, None] - out[None], axis=-1)
    np.testing.assert_allclose(d1, d0, atol=1e-9)
