import numpy as np

from pets_usd.core.species.quad import QUAD_NAMES, QUAD_PARENTS, quad_skeleton


def test_quad_topology_and_size():
    s = quad_skeleton()
    assert s.num_joints == 25 and s.names == QUAD_NAMES and tuple(s.parents) == QUAD_PARENTS
    assert abs(s.body_length - 0.45) < 1e-9
    # Y-up, facing +Z: head in front of the tail, above the paws; left (+X) paws are the L_ ones.
    head, tail = s.rest_positions[3], s.rest_positions[16]
    assert head[2] > 0 > tail[2] and head[1] > 0.25
    assert s.rest_positions[list(s.paw_joints), 1].min() > 0
    assert s.rest_positions[QUAD_NAMES.index("L_hand"), 0] > 0 > s.rest_positions[QUAD_NAMES.index("R_hand"), 0]
    assert 0.2 < s.rest_positions[2, 1] < 0.3  # about 25 cm at the shoulder


def test_symmetry_pairs_mirror():
    s = quad_skeleton()
    for i, j in s.symmetry:
        a, b = s.rest_positions[i], s.rest_positions[j]
        assert abs(a[0] + b[0]) < 0.01 and abs(a[1] - b[1]) < 0.01 and abs(a[2] - b[2]) < 0.01


def test_joint_paths_are_usd_tokens_with_unique_leaves():
    s = quad_skeleton()
    paths = s.joint_paths
    assert paths[7] == "spine1/spine2/spine3/L_shoulder/L_elbow/L_wrist/L_hand"
    assert len({p.split("/")[-1] for p in paths}) == 25
    np.testing.assert_allclose(s.local_rest_translations()[1], s.rest_positions[1] - s.rest_positions[0])
