"""Farm conventions of the command line: --json outputs, exit codes, one-line internal errors,
logging, progress bars only on a terminal, and requests beyond the documented limits refused at once."""

from __future__ import annotations

import fcntl
import json
import os
import pty
import struct
import termios
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pets_usd.cli.main import EXIT_INPUT, EXIT_INTERNAL, EXIT_USAGE, EXIT_VALIDATION, main

ROOT = Path(__file__).resolve().parents[2]
ROOM = ROOT / "samples" / "room.usda"
ENV = {**os.environ, "OMP_NUM_THREADS": "1"}


def _cli(*args, cwd=None, timeout=600, stderr=subprocess.PIPE):
    return subprocess.run([sys.executable, "-m", "pets_usd.cli", *map(str, args)], cwd=cwd, env=ENV, timeout=timeout,
                          stdout=subprocess.PIPE, stderr=stderr, text=True)


def _json(proc) -> dict:
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1, proc.stdout  # one JSON object, nothing else on stdout
    return json.loads(lines[0])


def _types(doc: dict, spec: dict) -> None:
    for key, kind in spec.items():
        assert key in doc, f"missing key {key!r} in {sorted(doc)}"
        assert isinstance(doc[key], kind), f"{key}: {type(doc[key]).__name__}, expected {kind}"


COMMON = {"command": str, "ok": bool, "exit_code": int, "timings": dict}


@pytest.fixture(scope="module")
def shot(tmp_path_factory):
    """A generated 1 s shot (the CLI, --json) and the JSON it printed."""
    out = tmp_path_factory.mktemp("farm")
    assert _cli("template", "-o", out / "cat.usda").returncode == 0
    doc = _json(_cli("generate", "--scene", ROOM, "--pet", out / "cat.usda", "--auto-start", "--samples", "2",
                     "--seconds", "1", "-o", out / "shot.usda", "--json"))
    return out, doc


def test_generate_json_keys_and_types(shot):
    out, doc = shot
    _types(doc, {**COMMON, "shot": str, "samples": list, "files": list, "seed": int, "scene_from_cache": bool})
    assert doc["command"] == "generate" and doc["ok"] and doc["exit_code"] == 0
    assert [s["name"] for s in doc["samples"]] == ["sample_0", "sample_1"]
    for s in doc["samples"]:
        _types(s, {"name": str, "path": str, "frames": int, "seconds": float, "fps": float})
        assert Path(s["path"]).is_file() and s["frames"] == 31  # 1 s at 30 fps, both ends
    assert all(Path(f).is_file() for f in doc["files"]) and Path(doc["shot"]).is_file()
    assert all(isinstance(v, float) and v >= 0 for v in doc["timings"].values()) and "total" in doc["timings"]


def test_validate_json_keys_and_types(shot, tmp_path):
    out, _ = shot
    doc = _json(_cli("validate", out / "shot.usda", out / "anim_shot_sample_0.usda", "--json"))
    _types(doc, {**COMMON, "files": list, "errors": int})
    assert doc["ok"] and doc["errors"] == 0 and len(doc["files"]) == 2
    for f in doc["files"]:
        _types(f, {"path": str, "readable": bool, "ok": bool, "errors": list, "seconds": float})
    bad = tmp_path / "bad.usda"
    bad.write_text("#usda 1.0\ndef Xform \"A\"\n{\n}\n")  # no defaultPrim, no upAxis/metersPerUnit
    proc = _cli("validate", bad, "--json")
    assert proc.returncode == EXIT_VALIDATION
    doc = json.loads(proc.stdout)
    assert not doc["ok"] and doc["exit_code"] == EXIT_VALIDATION and doc["errors"] >= 1
    err = doc["files"][0]["errors"][0]
    _types(err, {"identifier": str, "message": str, "sites": list})


def test_render_json_keys_and_types(shot):
    out, _ = shot
    doc = _json(_cli("render", out / "shot.usda", "-o", out / "frames", "--frames", "0:0", "--res", "32x24", "--spp", "1",
                     "--format", "png", "--json"))
    _types(doc, {**COMMON, "frames": int, "files": list, "png": list, "variant": str, "camera": str, "width": int,
                 "height": int, "spp": int, "times": list})
    assert doc["frames"] == 1 and len(doc["png"]) == 1 and Path(doc["png"][0]).is_file()
    assert doc["mp4"] is None and doc["gif"] is None
    _types(doc["timings"], {"seconds_per_frame": float, "frame_seconds": list, "total": float})


def test_eval_json_keys_and_types(tmp_path):
    corpus = tmp_path / "corpus"
    synth = _cli("synth", "-o", corpus, "--scenes", "2", "--clips-per-scene", "1", "--min-seconds", "3",
                 "--max-seconds", "3", "--no-progress")
    assert synth.returncode == 0, synth.stderr[-2000:]
    doc = _json(_cli("eval", "--checkpoint", "default", "--data", corpus, "--split", "all", "--samples", "2",
                     "--max-clips", "2", "-o", tmp_path / "report", "--json"))
    _types(doc, {**COMMON, "clips": int, "samples": int, "metrics": dict, "ground_truth_reference": dict, "files": list,
                 "report": str})
    assert doc["clips"] == 2 and Path(doc["report"]).is_file()
    for key in ("recon_l1_cm", "diversity_l1_cm", "floating_cm"):
        assert isinstance(doc["metrics"][key], float)


def test_exit_codes_are_distinct(tmp_path, capsys):
    assert _cli("validate").returncode == EXIT_USAGE  # argparse: a required argument is missing
    assert _cli("generate", "--scene", ROOM, "--pet", "x.usda", "--auto-start", "--seconds", "oops", "-o", "s.usda",
                cwd=tmp_path).returncode == EXIT_USAGE
    missing = _cli("validate", tmp_path / "nope.usda")
    assert missing.returncode == EXIT_INPUT and missing.stderr.strip().count("\n") == 0
    assert "nope.usda: file not found" in missing.stderr
    assert len({EXIT_VALIDATION, EXIT_USAGE, EXIT_INPUT, EXIT_INTERNAL}) == 4


def test_internal_error_is_one_line_with_a_bug_hint_and_traceback_only_with_v(tmp_path, monkeypatch, capsys):
    """A bug (here: the validator raising ZeroDivisionError) exits 4 with one line; -v adds the traceback."""
    import pets_usd.usd.validate as validate

    def broken(path):
        return 1 / 0

    monkeypatch.setattr(validate, "validate_layer", broken)
    layer = tmp_path / "a.usda"
    layer.write_text("#usda 1.0\n")
    assert main(["validate", str(layer)]) == EXIT_INTERNAL
    err = capsys.readouterr().err
    assert err.strip().count("\n") == 0 and "internal error: ZeroDivisionError" in err
    assert "this is a bug" in err and "-v" in err and "Traceback" not in err
    assert main(["-v", "validate", str(layer)]) == EXIT_INTERNAL
    assert "Traceback" in capsys.readouterr().err


def test_verbose_logs_and_quiet_silences(shot, capsys):
    out, _ = shot
    assert main(["-v", "validate", str(out / "cat.usda")]) == 0
    assert "pets-usd: INFO: pets-usd validate: exit 0" in capsys.readouterr().err
    assert main(["validate", "-q", str(out / "cat.usda")]) == 0
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == ""


def test_progress_bar_only_on_a_terminal(shot):
    out, _ = shot
    args = ["render", out / "shot.usda", "-o", out / "tty", "--frames", "0:1", "--res", "16x12", "--spp", "1",
            "--format", "png", "--force"]
    piped = _cli(*args)
    assert piped.returncode == 0 and "frame/s" not in piped.stderr and "it/s" not in piped.stderr and "%|" not in piped.stderr
    leader, follower = pty.openpty()  # stderr on an 80-column pseudo-terminal: the bar is drawn
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 80, 0, 0))
    try:
        proc = _cli(*args, stderr=follower)
        os.close(follower)
        follower = None
        chunks = []
        while True:
            try:
                data = os.read(leader, 4096)
            except OSError:
                break
            if not data:
                break
            chunks.append(data)
    finally:
        if follower is not None:
            os.close(follower)
        os.close(leader)
    assert proc.returncode == 0
    drawn = b"".join(chunks).decode("utf-8", "replace")
    assert "render:" in drawn and "%|" in drawn and "2/2" in drawn


@pytest.mark.parametrize("flags, limit", [(["--seconds", "1e7"], "18,001"), (["--samples", "100000"], "32 samples")],
                         ids=["frames_per_sample", "samples_per_call"])
def test_requests_beyond_the_limits_are_refused_at_once(shot, tmp_path, flags, limit):
    """Refused in under 5 s (the interpreter's start included), one line with the limit and an estimate, nothing written."""
    out, _ = shot
    work = tmp_path / "work"
    work.mkdir()
    before = sorted(p.name for p in work.iterdir())
    t0 = time.perf_counter()
    proc = _cli("generate", "--scene", ROOM, "--pet", out / "cat.usda", "--auto-start", *flags, "-o", work / "big.usda")
    elapsed = time.perf_counter() - t0
    assert proc.returncode == EXIT_USAGE, proc.stderr
    assert elapsed < 5.0, f"refusal took {elapsed:.1f} s"
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and limit in lines[0] and "about" in lines[0] and ("hours" in lines[0] or "minutes" in lines[0])
    assert sorted(p.name for p in work.iterdir()) == before


def test_library_refuses_the_same_requests_before_reading_anything(tmp_path):
    """generate() itself refuses (a tool embedding the API gets the same limit), before opening the inputs."""
    from pets_usd import GenerateConfig, LimitError, generate

    t0 = time.perf_counter()
    with pytest.raises(LimitError, match="limit"):
        generate(tmp_path / "no_scene.usda", tmp_path / "no_pet.usda", tmp_path / "shot.usda",
                 GenerateConfig(samples=1, seconds=1e7), auto_start=True)
    assert time.perf_counter() - t0 < 5.0 and list(tmp_path.iterdir()) == []
