"""Every command meets the bad-input corpus with one line (file and problem), exit 2, no traceback,
and leaves no output behind."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.reliability.bad_inputs import write_bad_checkpoints, write_bad_stages

BAD_STAGES = ["truncated", "garbage", "garbage.usdc", "garbage.usdz", "nonusd", "empty", "cycle_a", "missing_ref",
              "nan_points", "bad_indices", "bad_counts"]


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
    return stages, ckpts, cat


def run_cli(*args: object) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pets_usd.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=300)


def assert_one_line_error(r: subprocess.CompletedProcess, command: str, name: str) -> None:
    assert r.returncode == 2, f"{command} on {name}: exit {r.returncode}\n{r.stderr[-2000:]}"
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and not ln.startswith("pets-usd: warning")
             and not ln.startswith(("nanobind:", " - ", "See https://nanobind"))]
    assert "Traceback" not in r.stderr, r.stderr[-2000:]
    assert len(lines) == 1, f"{command} on {name}: expected one line, got:\n{r.stderr[-2000:]}"
    assert lines[0].startswith(f"pets-usd {command}: error: "), lines[0]


def assert_nothing_written(folder: Path) -> None:
    assert not folder.exists() or not any(folder.rglob("*")), sorted(folder.rglob("*"))


@pytest.mark.parametrize("name", BAD_STAGES)
def test_generate_scene(corpus, tmp_path, name):
    stages, _, cat = corpus
    r = run_cli("generate", "--scene", stages[name], "--pet", cat, "--start", "0,0,0", "-o", tmp_path / "o" / "shot.usda",
                "--quiet")
    assert_one_line_error(r, "generate", name)
    assert_nothing_written(tmp_path / "o")


@pytest.mark.parametrize("name", ["truncated", "garbage.usdc", "empty", "cycle_a", "missing_ref", "nan_points"])
def test_generate_pet(corpus, tmp_path, name):
    stages, _, _ = corpus
    r = run_cli("generate", "--scene", stages["nan_points"].with_name("bad_counts.usda"), "--pet", stages[name],
                "--start", "0,0,0", "-o", tmp_path / "o" / "shot.usda", "--quiet")
    assert_one_line_error(r, "generate", name)
    assert_nothing_written(tmp_path / "o")


@pytest.mark.parametrize("name", ["truncated", "garbage", "garbage.usdc", "garbage.usdz", "nonusd", "cycle_a",
                                  "missing_ref", "nan_points", "bad_indices", "bad_counts"])
def test_render(corpus, tmp_path, name):
    stages, _, _ = corpus
    r = run_cli("render", stages[name], "-o", tmp_path / "o", "--res", "8x8", "--spp", "1", "--quiet")
    assert_one_line_error(r, "render", name)
    assert_nothing_written(tmp_path / "o")


@pytest.mark.parametrize("name", ["pickled", "truncated"])
def test_corrupted_checkpoints(corpus, tmp_path, name):
    stages, ckpts, cat = corpus
    from tests.generate.test_sampling import make_room

    room = make_room(tmp_path / "room.usda")
    r = run_cli("generate", "--scene", room, "--pet", cat, "--start", "0,0,0", "--checkpoint", ckpts[name],
                "-o", tmp_path / "o" / "shot.usda", "--quiet")
    assert_one_line_error(r, "generate", name)
    assert_nothing_written(tmp_path / "o")
    r = run_cli("eval", "--checkpoint", ckpts[name], "--data", tmp_path, "-o", tmp_path / "rep", "--quiet")
    assert_one_line_error(r, "eval", name)
    assert_nothing_written(tmp_path / "rep")


@pytest.mark.parametrize("name", ["truncated", "garbage.usdc", "cycle_a"])
def test_validate_unreadable_exit_2(corpus, name):
    stages, _, _ = corpus
    r = run_cli("validate", stages[name])
    if name == "cycle_a":  # composes with errors: the validators report them
        assert r.returncode == 1 and "CompositionError" in r.stdout
    else:
        assert_one_line_error(r, "validate", name)


def test_missing_files_everywhere(tmp_path):
    missing = tmp_path / "nope.usda"
    for args, cmd in [(("validate", missing), "validate"), (("render", missing, "-o", tmp_path / "o"), "render"),
                      (("generate", "--scene", missing, "--pet", missing, "--start", "0,0,0", "-o", tmp_path / "o" / "s.usda"), "generate")]:
        r = run_cli(*args)
        assert_one_line_error(r, cmd, "missing")
        assert "nope.usda" in r.stderr
