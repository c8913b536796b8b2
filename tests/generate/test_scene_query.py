"""The start check (:meth:`pets_usd.generate.scene_query.SceneQuery.check_start`): the paws themselves,
not only the footprint under them, must be clear of furniture."""

from __future__ import annotations

import numpy as np

from pets_usd.core.species.template import default_cat
from pets_usd.generate.evaluate_scene import paws_inside
from pets_usd.generate.sampling import standing_start
from pets_usd.generate.scene_query import SceneQuery
from pets_usd.model.locomotion import paw_positions
from pets_usd.usd.scene import SceneMesh
from tests.generate.test_contact_clear import FLOOR, box

# A slab lower than the footprint's tolerance (3 cm) passes the footprint check; 2 cm is above the
# template's standing fore paw joints (1.2 cm over the sole).
SLAB = 0.02


def test_a_start_whose_fore_paws_stand_in_a_low_slab_is_refused_and_one_clear_of_it_is_not():
    """Facing +z with a 2 cm slab starting between the fore paws' ground points (z 0.105 m) and their
    joints (z 0.13 m): the footprint under the ground points is the floor, so the footprint check
    passed, but the paws the motion is measured by are inside the slab from the first frame."""
    sk = default_cat().skeleton
    scene = SceneMesh.concat([FLOOR, box((-1.0, 0.0, 0.118), (1.0, SLAB, 1.0))])
    query = SceneQuery(scene, sk.body_length)
    start, a0 = standing_start(sk, np.eye(4))
    assert paws_inside(query, paw_positions(start[None], a0[None], sk)).any()  # the set-up
    check = query.check_start(np.zeros(3), 0.0)
    assert not check.ok and "paw" in check.problem
    back = np.array([0.0, 0.0, -0.05])  # 5 cm back: the paw joints are clear of the slab
    clear, a1 = standing_start(sk, np.r_[np.c_[np.eye(3), back], [[0, 0, 0, 1]]])
    assert not paws_inside(query, paw_positions(clear[None], a1[None], sk)).any()
    assert query.check_start(back, 0.0).ok
