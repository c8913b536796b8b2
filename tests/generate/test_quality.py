"""The shipped checkpoint on procedural rooms: planted paws on support surfaces, valid layers,
UsdSkel skinning of the composed shot at every frame.

These check the contact clean-up's output, with the clean-up's own planted-paw rule: a cat that
never moves passes them (a frozen start pose scores 1.000). They are not the motion evidence;
that is tests/generate/test_motion_raw.py (raw output, an independent contact rule, baselines)."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Usd

from pets_usd.generate.sampling import GenerateConfig, generate
from pets_usd.generate.scene_metrics import paw_contact
from pets_usd.generate.scene_query import SceneQuery
from pets_usd.core.species.template import default_cat
from pets_usd.synth.rooms import generate_room, write_scene
from pets_usd.usd.asset import write_cat_asset
from pets_usd.usd.scene import read_scene_geometry
from pets_usd.usd.validate import validate_layer
from tests.foundation_helpers import usd_skinned_world_points


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    d = tmp_path_factory.mktemp("quality")
    cat = write_cat_asset(default_cat(), d / "cat.usda")
    out = []
    for seed in (11, 12):
        room = write_scene(generate_room(np.random.default_rng(seed)), d / f"room_{seed}.usda")
        res = generate(room, cat, d / f"shot_{seed}.usda", GenerateConfig(samples=2, seconds=4.0, seed=seed),
                       auto_start=True)
        out.append((room, res))
    return out


def test_planted_paws_within_2cm_of_support(generated):
    template = default_cat()
    shares, means = [], []
    for room, res in generated:
        query = SceneQuery(read_scene_geometry(room), template.skeleton.body_length)
        for motion in res.motions.values():
            report = paw_contact(motion, template, query)
            if report.stance_fraction > 0:
                shares.append(report.within_2cm)
                means.append(report.mean_cm)
    assert shares, "no stance frames at all"
    assert np.mean(shares) >= 0.95, shares
    assert np.median(means) < 2.0, means


def test_layers_validate_and_skin_at_every_frame(generated):
    for _, res in generated:
        for path in [res.shot, *res.animations.values()]:
            assert validate_layer(path) == [], path
        stage = Usd.Stage.Open(str(res.shot))
        vset = stage.GetPrimAtPath("/Shot/Cat").GetVariantSets().GetVariantSet("motion")
        for name in vset.GetVariantNames():
            vset.SetVariantSelection(name)
            for t in range(int(stage.GetStartTimeCode()), int(stage.GetEndTimeCode()) + 1):
                assert np.isfinite(usd_skinned_world_points(stage, "/Shot/Cat", t)).all()
