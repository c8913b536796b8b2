"""The corpus folder: layout, valid layers, byte-identical rebuilds, labels, the synth command."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from pets_usd.synth.corpus import CorpusConfig, build_corpus


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("corpus") / "a"
    build_corpus(out, CorpusConfig(scenes=2, clips_per_scene=1, seed=5), workers=1)
    return out


def _files(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_layout(tiny):
    files = set(_files(tiny))
    assert {"cat.usda", "corpus.json", "scenes/room_0000.usda", "scenes/room_0001.usda",
            "cats/cat_0000.usda", "cats/cat_0001.usda",
            "anims/room_0000_clip_00.usda", "anims/room_0001_clip_00.usda",
            "shots/room_0000_clip_00.usda", "shots/room_0001_clip_00.usda"} == files
    manifest = json.loads((tiny / "corpus.json").read_text())
    assert manifest["config"]["seed"] == 5 and len(manifest["scenes"]) == 2


def test_every_layer_validates(tiny):
    from pets_usd.usd.validate import validate_layer

    for path in sorted(tiny.rglob("*.usda")):
        assert validate_layer(path) == [], path


def test_shot_composes_room_cat_and_labelled_motion(tiny):
    from pxr import Usd, UsdGeom

    from pets_usd.usd.animation import read_animation
    from pets_usd.usd.schema import read_provenance

    shot = tiny / "shots" / "room_0000_clip_00.usda"
    stage = Usd.Stage.Open(str(shot))
    assert stage.GetPrimAtPath("/Shot/Scene/Furniture")
    assert stage.GetPrimAtPath("/Shot/Cat/Skel")
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    m = read_animation(stage, prim_path="/Shot/Cat")
    assert len(set(m.labels)) >= 2 and m.num_frames >= 180
    manifest = json.loads((tiny / "corpus.json").read_text())
    counts = manifest["scenes"][0]["clips"][0]["labels"]
    assert {k: m.labels.count(k) for k in set(m.labels)} == counts
    # the animation layer holds only overs, apart from its SkelAnimation
    from pxr import Sdf

    layer = Sdf.Layer.FindOrOpen(str(tiny / "anims" / "room_0000_clip_00.usda"))
    specs = []
    layer.Traverse("/", lambda p: specs.append(layer.GetPrimAtPath(p)) if p.IsPrimPath() else None)
    assert all(s.specifier == Sdf.SpecifierOver or s.typeName == "SkelAnimation" for s in specs)
    prims = [p for p in stage.Traverse() if p.GetTypeName() == "SkelAnimation"]
    prov = read_provenance(prims[0])
    assert prov.model_id == "procedural" and prov.seed == 5


def test_same_seed_identical_files_whatever_workers(tiny, tmp_path):
    build_corpus(tmp_path / "b", CorpusConfig(scenes=2, clips_per_scene=1, seed=5), workers=2)
    assert _files(tiny) == _files(tmp_path / "b")


def test_other_seed_differs(tiny, tmp_path):
    build_corpus(tmp_path / "c", CorpusConfig(scenes=1, clips_per_scene=1, seed=6), workers=1)
    assert (tmp_path / "c" / "scenes" / "room_0000.usda").read_bytes() != (tiny / "scenes" / "room_0000.usda").read_bytes()


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "pets_usd.cli", *args], capture_output=True, text=True)


def test_cli_help_describes_every_option():
    r = _cli("synth", "--help")
    assert r.returncode == 0
    for opt in ("--output", "--scenes", "--clips-per-scene", "--seed", "--workers", "--force", "--fps",
                "--min-seconds", "--max-seconds", "--no-progress"):
        assert opt in r.stdout


def test_cli_refuses_existing_corpus_and_bad_arguments(tiny):
    r = _cli("synth", "-o", str(tiny), "--scenes", "1", "--clips-per-scene", "1")
    assert r.returncode == 3  # bad input: exit 3 (EXIT_INPUT)
    assert "already exists" in r.stderr and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = _cli("synth", "-o", str(tiny / "x"), "--scenes", "0")
    assert r.returncode == 2 and "Traceback" not in r.stderr


def test_forced_rebuild_removes_stale_clips(tmp_path):
    out = tmp_path / "c"
    build_corpus(out, CorpusConfig(scenes=2, clips_per_scene=1, seed=1))
    (out / "notes.txt").write_text("mine")
    build_corpus(out, CorpusConfig(scenes=1, clips_per_scene=1, seed=1), force=True)
    assert sorted(p.name for p in (out / "shots").iterdir()) == ["room_0000_clip_00.usda"]
    assert not (out / "scenes" / "room_0001.usda").exists()
    assert (out / "notes.txt").read_text() == "mine"  # files that are not the corpus's are left alone


def test_written_clips_keep_the_cat_out_of_the_furniture(tiny):
    """The motions as read back from the USD shots, skinned with the full mesh, stay out of every box."""
    from pets_usd.core.species.template import default_cat
    from pets_usd.synth.checks import penetration_depth, skin
    from pets_usd.synth.rooms import generate_room
    from pets_usd.usd.animation import read_animation

    cat = default_cat()
    for i in range(2):
        room = generate_room(np.random.default_rng([5, i]))  # the corpus's own draw for room i
        m = read_animation(tiny / "shots" / f"room_{i:04d}_clip_00.usda")
        assert penetration_depth(skin(cat, m), room.boxes()).max() <= 0.01


def test_cli_behaviour_weights_reach_the_planner(tmp_path):
    """--behaviour-weight sets PlannerConfig's weights: recorded in corpus.json, and they steer the draws
    (with every weight 0 but sit's, the clip sits and does nothing else but the idle the planner ends on)."""
    from pets_usd.synth.planner import BEHAVIOUR_WEIGHTS

    out = tmp_path / "c"
    zero = [a for name in BEHAVIOUR_WEIGHTS if name != "sit" for a in ("--behaviour-weight", f"{name}=0")]
    r = _cli("synth", "-o", str(out), "--scenes", "1", "--clips-per-scene", "1", "--min-seconds", "3",
             "--max-seconds", "3", "--no-assets", "--behaviour-weight", "sit=2", *zero)
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "corpus.json").read_text())
    planner = doc["config"]["clip"]["planner"]
    assert planner["w_sit"] == 2.0 and planner["w_walk"] == 0.0
    labels = doc["scenes"][0]["clips"][0]["labels"]
    assert "sit" in labels and set(labels) <= {"sit", "idle"}, labels
    for bad, says in (("sit=-1", "at least 0"), ("jump=3", "a behaviour of"), ("sit=x", "a number")):
        r = _cli("synth", "-o", str(tmp_path / "bad"), "--scenes", "1", "--behaviour-weight", bad)
        assert r.returncode == 2 and says in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert not (tmp_path / "bad").exists()


def test_cli_help_gives_the_planners_weights():
    """synth's help lists PlannerConfig's behaviour weights (written out so --help does not import torch)."""
    from pets_usd.cli.commands.synth import WEIGHT_DEFAULTS
    from pets_usd.synth.planner import BEHAVIOUR_WEIGHTS, PlannerConfig

    assert WEIGHT_DEFAULTS == ", ".join(f"{n} {getattr(PlannerConfig, 'w_' + n):g}" for n in BEHAVIOUR_WEIGHTS)


def test_cli_no_end_creep_reaches_the_planner(tmp_path):
    """--no-end-creep turns PlannerConfig.end_creep off (recorded in corpus.json); by default it is on,
    as in the shipped checkpoint's corpus."""
    from pets_usd.synth.planner import PlannerConfig

    assert PlannerConfig().end_creep
    out = tmp_path / "c"
    r = _cli("synth", "-o", str(out), "--scenes", "1", "--clips-per-scene", "1", "--min-seconds", "3",
             "--max-seconds", "3", "--no-assets", "--no-end-creep")
    assert r.returncode == 0, r.stderr
    assert json.loads((out / "corpus.json").read_text())["config"]["clip"]["planner"]["end_creep"] is False
