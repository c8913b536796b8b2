"""Training killed with SIGKILL resumes from its last checkpoint, losing no more than the
checkpoint interval, and ends with the same weights as an uninterrupted run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from safetensors.torch import load_file

from tests.model.test_train import TINY_JSON

CONFIG = {"model": TINY_JSON["model"],
          "train": {"steps": 40, "batch_size": 4, "val_every": 1000, "checkpoint_every": 5, "augment_draws": 1}}


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    out = tmp_path_factory.mktemp("corpus") / "c"
    subprocess.run([sys.executable, "-m", "pets_usd.cli", "synth", "-o", str(out), "--scenes", "2", "--clips-per-scene", "1",
                    "--min-seconds", "3", "--max-seconds", "3", "--no-progress"], check=True, timeout=600, capture_output=True,
                   env={**os.environ, "OMP_NUM_THREADS": "1"})
    return out


def train(corpus, run, cfg, *extra):
    return [sys.executable, "-m", "pets_usd.cli", "train", "--data", str(corpus), "-o", str(run), "--config", str(cfg),
            "--quiet", *extra]


@pytest.mark.slow
def test_sigkill_then_resume(corpus, tmp_path):
    cfg = tmp_path / "cfg.json"
    cfg.write_text(json.dumps(CONFIG))
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    run = tmp_path / "killed"
    proc = subprocess.Popen(train(corpus, run, cfg), env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    state = run / "state.json"
    deadline = time.time() + 400
    step = 0
    while time.time() < deadline and proc.poll() is None:
        if state.exists():
            try:
                step = json.loads(state.read_text())["step"]
            except (ValueError, KeyError):
                step = 0
            if step >= 10:
                break
        time.sleep(0.05)
    assert proc.poll() is None, "training ended before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    saved = json.loads(state.read_text())["step"]
    assert saved >= 10 and saved % 5 == 0  # the last checkpoint is intact and on the interval
    r = subprocess.run(train(corpus, run, cfg, "--resume"), env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    assert json.loads(state.read_text())["step"] == 40
    ref = tmp_path / "straight"
    r = subprocess.run(train(corpus, ref, cfg), env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    a, b = load_file(str(run / "model.safetensors")), load_file(str(ref / "model.safetensors"))
    for k in a:
        assert (a[k] - b[k]).abs().max() < 1e-5, k
