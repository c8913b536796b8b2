"""Generation on a pet whose legs are not the template's (issue 19): the generated joint angles are
retargeted onto its own legs (:mod:`pets_usd.core.kinematics.retarget`), so even the raw motion
(no contact clean-up) keeps its four paws level; the template's angles copied as they were put the
"legs +-25 % per leg" cat's long legs' paws in the floor and its short legs' paws in the air."""

from __future__ import annotations

import numpy as np
import pytest

from pets_usd.core.kinematics.legs import leg_chains, paw_sole_heights
from pets_usd.core.kinematics.skinning import joint_world_positions
from pets_usd.core.species.template import default_cat
from pets_usd.generate.sampling import GenerateConfig, generate
from pets_usd.usd.asset import read_cat_asset, write_cat_asset
from tests.generate.test_any_cat import _legs_scaled
from tests.generate.test_sampling import make_room


@pytest.fixture(scope="module")
def mixed_legs(tmp_path_factory):
    d = tmp_path_factory.mktemp("retarget")
    room = make_room(d / "room.usda")
    asset = write_cat_asset(_legs_scaled(default_cat(), [1.25, 0.75, 0.75, 1.25]), d / "mixed.usda")
    res = generate(room, asset, d / "shot.usda", GenerateConfig(samples=1, seconds=3.0, seed=1, contact_cleanup=False),
                   start="0,0,0,-90")
    return read_cat_asset(asset), res


def test_raw_motion_of_unequal_legs_keeps_the_four_paws_level(mixed_legs):
    """Each leg's sole height relative to the four legs' mean, median over the raw motion: within 1 cm
    (long and short legs alike; the raw root's own height is the model's). The template's angles copied
    as they were: LF -4.4 cm, RF +2.0, LH +3.8, RH -1.3."""
    tpl, res = mixed_legs
    legs = leg_chains(tpl.skeleton)
    for name, m in res.motions.items():
        assert np.isfinite(m.so3).all()
        paws = joint_world_positions(tpl.skeleton, m.so3, m.root)[:, [leg.paw for leg in legs], 1]
        soles = paws - paw_sole_heights(tpl.skeleton)
        rel = np.median(soles - soles.mean(1, keepdims=True), axis=0)
        assert np.abs(rel).max() < 0.01, (name, rel)
