"""Every command meets the bad-input corpus with one line naming the broken file and the problem,
the input-error exit code, no traceback, and leaves no output behind.

Each case is built on a valid everything-else: the broken scene is the valid ``good.usda`` floor
with one thing wrong and is met with the valid cat; a broken pet is the valid cat asset with one
thing wrong and is met with the valid floor; a broken checkpoint is met with both. The valid
combination itself succeeds (``test_the_valid_inputs_succeed``), so each failure is caused by the
one broken thing, and the assertion checks the file the error names and the reason it gives.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from pets_usd.cli.main import EXIT_INPUT
from tests.reliability.bad_inputs import write_bad_checkpoints, write_bad_pets, write_bad_stages

NOT_USD = r"not a readable USD stage"
# scene case -> (file named, reason); the file is the case's own unless given
SCENE_REASONS = {
    "truncated": NOT_USD, "garbage": NOT_USD, "garbage.usdc": NOT_USD, "garbage.usdz": NOT_USD, "nonusd": NOT_USD,
    "empty": r"no scene geometry", "cycle_a": r"cycle in composition arcs", "missing_ref": r"missing layer.*does_not_exist\.usda",
    "nan_points": r"/World/Floor: non-finite points", "bad_indices": r"/World/Floor: .*out of range",
    "bad_counts": r"/World/Floor: .*faceVertexCounts",
}
PET_REASONS = {
    "nan_points": r"/Cat/Geom/Body: .*non-finite", "bad_indices": r"/Cat/Geom/Body: face indices out of range",
    "no_weights": r"/Cat/Geom/Body: needs vertex-interpolated jointIndices/jointWeights",
    "rotated_bind": r"/Cat/Skel: bind transforms must have identity rotations", "truncated": NOT_USD,
}
PET_FROM_SCENES = {"empty": r"no SkelRoot prim", "garbage.usdc": NOT_USD, "cycle_a": r"cycle in composition arcs",
                   "missing_ref": r"missing layer"}
CKPT_REASONS = {"pickled": r"is a pickle/torch\.save file", "truncated": r"not a safetensors file"}


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    d = tmp_path_factory.mktemp("bad")
    stages = write_bad_stages(d / "stages")
    stages["garbage.usdc"] = d / "stages" / "garbage.usdc"
    stages["garbage.usdz"] = d / "stages" / "garbage.usdz"
    stages["garbage"] = d / "stages" / "garbage.usda"
    ckpts = write_bad_checkpoints(d / "ckpt")
    from pets_usd.core.species.template import default_cat
    from pets_usd.usd.asset import write_cat_asset

    cat = write_cat_asset(default_cat(), d / "cat.usda")
    pets = write_bad_pets(d / "pets", cat)
    return stages, ckpts, cat, pets


def run_cli(*args: object) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pets_usd.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=300)


def assert_one_line_error(r: subprocess.CompletedProcess, command: str, name: str, file: Path | None = None,
                          reason: str | None = None) -> str:
    """Exit EXIT_INPUT, no traceback, one error line ``pets-usd CMD: error: FILE: REASON``; returns the line."""
    assert r.returncode == EXIT_INPUT, f"{command} on {name}: exit {r.returncode}\n{r.stderr[-2000:]}"
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and not ln.startswith("pets-usd: warning")
             and not ln.startswith(("nanobind:", " - ", "See https://nanobind"))]
    assert "Traceback" not in r.stderr, r.stderr[-2000:]
    assert len(lines) == 1, f"{command} on {name}: expected one line, got:\n{r.stderr[-2000:]}"
    prefix = f"pets-usd {command}: error: "
    assert lines[0].startswith(prefix), lines[0]
    rest = lines[0][len(prefix):]
    if file is not None:
        assert rest.startswith(f"{file}: "), f"{command} on {name}: the error should name {file}:\n{lines[0]}"
        rest = rest[len(f"{file}: "):]
    if reason is not None:
        assert re.search(reason, rest), f"{command} on {name}: expected the reason /{reason}/:\n{lines[0]}"
    return lines[0]


def assert_nothing_written(folder: Path) -> None:
    assert not folder.exists() or not any(folder.rglob("*")), sorted(folder.rglob("*"))


def test_the_valid_inputs_succeed(corpus, tmp_path):
    """The baseline every case breaks one thing of: the valid floor, the valid cat, the shipped checkpoint."""
    stages, _, cat, _ = corpus
    r = run_cli("generate", "--scene", stages["good"], "--pet", cat, "--start", "0,0,0", "--samples", "1", "--seconds", "0.5",
                "-o", tmp_path / "o" / "shot.usda", "--quiet")
    assert r.returncode == 0, r.stderr[-2000:]
    assert (tmp_path / "o" / "shot.usda").is_file()
    r = run_cli("render", stages["good"], "-o", tmp_path / "r", "--res", "8x8", "--spp", "1", "--quiet")
    assert r.returncode == 0, r.stderr[-2000:]


@pytest.mark.parametrize("name", sorted(SCENE_REASONS))
def test_generate_scene(corpus, tmp_path, name):
    stages, _, cat, _ = corpus
    r = run_cli("generate", "--scene", stages[name], "--pet", cat, "--start", "0,0,0", "-o", tmp_path / "o" / "shot.usda",
                "--quiet")
    assert_one_line_error(r, "generate", name, stages[name], SCENE_REASONS[name])
    assert_nothing_written(tmp_path / "o")


@pytest.mark.parametrize("name", sorted(PET_REASONS)
                         + [f"scene:{n}" for n in sorted(PET_FROM_SCENES)])
def test_generate_pet(corpus, tmp_path, name):
    stages, _, _, pets = corpus
    if name.startswith("scene:"):
        pet, reason = stages[name[6:]], PET_FROM_SCENES[name[6:]]
    else:
        pet, reason = pets[name], PET_REASONS[name]
    r = run_cli("generate", "--scene", stages["good"], "--pet", pet, "--start", "0,0,0", "-o", tmp_path / "o" / "shot.usda",
                "--quiet")
    assert_one_line_error(r, "generate", name, pet, reason)
    assert_nothing_written(tmp_path / "o")


@pytest.mark.parametrize("name", sorted(set(SCENE_REASONS) - {"empty"}))
def test_render(corpus, tmp_path, name):
    stages, _, _, _ = corpus
    r = run_cli("render", stages[name], "-o", tmp_path / "o", "--res", "8x8", "--spp", "1", "--quiet")
    assert_one_line_error(r, "render", name, stages[name], SCENE_REASONS[name])
    assert_nothing_written(tmp_path / "o")


@pytest.mark.parametrize("name", sorted(CKPT_REASONS))
def test_corrupted_checkpoints(corpus, tmp_path, name):
    stages, ckpts, cat, _ = corpus
    weights = ckpts[name].with_suffix(".safetensors")
    r = run_cli("generate", "--scene", stages["good"], "--pet", cat, "--start", "0,0,0", "--checkpoint", ckpts[name],
                "-o", tmp_path / "o" / "shot.usda", "--quiet")
    assert_one_line_error(r, "generate", name, weights, CKPT_REASONS[name])
    assert_nothing_written(tmp_path / "o")
    r = run_cli("eval", "--checkpoint", ckpts[name], "--data", tmp_path, "-o", tmp_path / "rep", "--quiet")
    assert_one_line_error(r, "eval", name, weights, CKPT_REASONS[name])
    assert_nothing_written(tmp_path / "rep")


@pytest.mark.parametrize("name", ["truncated", "garbage.usdc", "cycle_a"])
def test_validate_unreadable_exit_2(corpus, name):
    stages, _, _, _ = corpus
    r = run_cli("validate", stages[name])
    if name == "cycle_a":  # composes with errors: the validators report them
        assert r.returncode == 1 and "CompositionError" in r.stdout
    else:
        assert_one_line_error(r, "validate", name, stages[name], SCENE_REASONS[name])


def test_missing_files_everywhere(tmp_path):
    missing = tmp_path / "nope.usda"
    for args, cmd in [(("validate", missing), "validate"), (("render", missing, "-o", tmp_path / "o"), "render"),
                      (("generate", "--scene", missing, "--pet", missing, "--start", "0,0,0", "-o", tmp_path / "o" / "s.usda"), "generate")]:
        r = run_cli(*args)
        assert_one_line_error(r, cmd, "missing", missing, r"file not found|no such file")
