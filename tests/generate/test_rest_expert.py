"""A checkpoint's rest expert: loaded from its ``rests`` sub-folder when the configs match, refused
in one line when they do not, and run by the sampler for exactly the clips the planner labels a
rest; its digest joins the shot's provenance."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Usd, UsdSkel

from pets_usd.core.errors import InputError
from pets_usd.core.motion import BEHAVIOURS
from pets_usd.core.species.template import default_cat
from pets_usd.generate.sampling import GenerateConfig, chain_stride, generate, sample_motions
from pets_usd.model.checkpoint import REST_EXPERT, load_model, load_rest_expert, save_model
from pets_usd.model.config import ModelConfig
from pets_usd.usd.asset import write_cat_asset
from pets_usd.usd.scene import read_scene_geometry
from pets_usd.usd.schema import read_provenance
from tests.generate.helpers import small_model
from tests.generate.test_sampling import make_room

def _save(model, folder):
    folder.mkdir(parents=True)
    save_model(model, folder)


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    d = tmp_path_factory.mktemp("rests")
    _save(small_model(0), d / "ckpt")
    _save(small_model(1, tilt_weight=1.0), d / "ckpt" / REST_EXPERT)  # loss weights may differ
    write_cat_asset(default_cat(), d / "cat.usda")
    return d


def test_the_rest_expert_loads_from_its_sub_folder_and_must_match(checkpoint, tmp_path):
    base = load_model(checkpoint / "ckpt")
    expert = load_rest_expert(checkpoint / "ckpt", base)
    assert expert is not None and expert.cfg.tilt_weight == 1.0
    _save(small_model(0), tmp_path / "plain")
    assert load_rest_expert(tmp_path / "plain", base) is None
    _save(small_model(0), tmp_path / "odd")
    _save(small_model(1, num_steps=8), tmp_path / "odd" / REST_EXPERT)
    with pytest.raises(InputError, match="rest expert does not match its checkpoint: num_steps 8, the checkpoint's 16"):
        load_rest_expert(tmp_path / "odd", base)


def test_the_expert_plays_the_rest_clips_only(checkpoint, tmp_path):
    base = load_model(checkpoint / "ckpt")
    expert = load_rest_expert(checkpoint / "ckpt", base)
    cat = default_cat()
    scene = read_scene_geometry(Usd.Stage.Open(str(make_room(tmp_path / "room.usda"))))
    keep = chain_stride(base.cfg)

    def planner(rest):
        def goals(sample, clip, pose):  # walk a clip, then rest where the pet stands
            return (np.array([0.0, 0.0, 0.5]), BEHAVIOURS.index("walk")) if clip == 0 else (pose[:3, 3].copy(), BEHAVIOURS.index(rest))
        return goals

    frames = 3 * keep + 1
    # sits="model": the synth plays sits by default (resting.py), the expert only where the model would;
    # approaches="model": the synth would walk the 0.5 m (approaching.py)
    run = lambda rest, model: sample_motions(base, scene, cat, np.eye(4), frames, 1, 0, goals=planner(rest),
                                            rest_model=model, sits="model", approaches="model")[0]
    plain, rested = run("sit", None), run("sit", expert)
    assert np.array_equal(plain.root[: keep + 1], rested.root[: keep + 1])  # the walk clip is the model's
    assert np.abs(plain.root[keep + 1:, :3, 3] - rested.root[keep + 1:, :3, 3]).max() > 1e-6
    # a clip labelled idle is not a rest: the expert is not asked
    assert np.array_equal(run("idle", None).root, run("idle", expert).root)


def test_generate_names_the_expert_in_the_provenance_unless_switched_off(checkpoint, tmp_path):
    room = make_room(tmp_path / "room.usda")
    common = dict(samples=1, seconds=1.0, seed=0, checkpoint=str(checkpoint / "ckpt"), contact_cleanup=False)
    ids = []
    for name, use in (("on", True), ("off", False)):
        res = generate(room, checkpoint / "cat.usda", tmp_path / name / "shot.usda",
                       GenerateConfig(**common, rest_expert=use), start="0,0,0")
        stage = Usd.Stage.Open(str(res.animations["sample_0"]))
        anim = next(p for p in stage.TraverseAll() if p.IsA(UsdSkel.Animation))
        ids.append(read_provenance(anim).model_id)
    assert ids[0].startswith(ids[1] + "+rests:sha256:") and "+rests" not in ids[1]


def test_the_shipped_expert_is_its_recipe_fine_tuned_from_the_shipped_model():
    """``rests/recipe.json`` is the ``--config`` the expert was trained with (``pets-usd train --init
    default``): its model section is the expert's config, and the expert matches the checkpoint."""
    import json

    from pets_usd.model.checkpoint import DEFAULT_CHECKPOINT, load_default_model
    from pets_usd.model.config import ModelConfig

    base = load_default_model()
    expert = load_rest_expert(DEFAULT_CHECKPOINT, base)
    assert expert is not None
    recipe = json.loads((DEFAULT_CHECKPOINT / REST_EXPERT / "recipe.json").read_text())
    assert ModelConfig.from_dict(recipe["model"]) == expert.cfg
    assert expert.cfg.tilt_weight > 0 and base.cfg.tilt_weight == 0  # what the fine-tune adds
    assert recipe["train"]["settle_repeat"] > 1
    info = json.loads((DEFAULT_CHECKPOINT / REST_EXPERT / "model.json").read_text())["info"]
    assert "--init default" in info["command"] and info["step"] == recipe["train"]["steps"]


def test_the_shipped_expert_sits_where_the_walker_stands(tmp_path):
    """``generate --goal -0.5,0,1 --behavior sit --sits model`` on the sample room (12 s, seed 0): with
    the rest expert the cat ends sitting, read from its root (nose-up pitch over the last 0.5 s); the
    shipped walker alone ends standing; the synth's sit (the default) ends sitting. Of three such goals in this room the expert sat at two, the walker at
    none."""
    from pathlib import Path

    from pets_usd.generate.direction import Direction
    from pets_usd.generate.goal_metrics import behaviour_at_end
    from pets_usd.generate.scene_query import SceneQuery

    room = Path(__file__).resolve().parents[2] / "samples" / "room.usda"
    cat = write_cat_asset(default_cat(), tmp_path / "cat.usda")
    sk = default_cat().skeleton
    query = SceneQuery(read_scene_geometry(Usd.Stage.Open(str(room))), sk.body_length)
    read = {}
    # the model's own sits (--sits model), with and without the expert; then the default, the synth's
    # sit, which needs neither
    for name, use, sits in (("expert", True, "model"), ("walker", False, "model"), ("synth", False, "synth")):
        res = generate(room, cat, tmp_path / f"shot_{name}.usda",
                       GenerateConfig(samples=1, seconds=12, seed=0, rest_expert=use, sits=sits),
                       start="0,0,0,0", direction=Direction.from_goals([("goal", "-0.5,0,1")], "sit"))
        assert [lab for _, _, lab in res.plan.planner.log[0]][-1] == "sit"  # it arrived and was asked to sit
        read[name] = behaviour_at_end(res.motions["sample_0"], sk, query)
    assert read == {"expert": "sit", "walker": "idle", "synth": "sit"}
