"""Training killed with SIGKILL resumes from its last checkpoint, losing no more than the
checkpoint interval, and ends with the same weights as an uninterrupted run."""

from __future__ import annotations

import fcntl
import json
import os
import pty
import re
import signal
import struct
import subprocess
import sys
import termios
import threading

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


def train(corpus, run, cfg, *extra, quiet=True):
    return [sys.executable, "-m", "pets_usd.cli", "train", "--data", str(corpus), "-o", str(run), "--config", str(cfg),
            *(["--quiet"] if quiet else []), *extra]


def wait_for_step(fd: int, step: int, total: int = CONFIG["train"]["steps"]) -> int:
    """Block on the training progress bar (read from ``fd``) until it shows ``step`` of ``total``; the last step seen."""
    bar = re.compile(rf"train:[^\r\n]*?\b(\d+)/{total}\b".encode())
    buf, seen = b"", 0
    while seen < step:
        try:
            chunk = os.read(fd, 4096)  # blocks until the trainer writes
        except OSError:  # EIO: the trainer exited and closed the terminal
            chunk = b""
        if not chunk:
            break
        buf = (buf + chunk)[-8192:]
        seen = max([seen, *(int(m) for m in bar.findall(buf))])
    wait_for_step.last_output = buf
    return seen


@pytest.mark.slow
def test_sigkill_then_resume(corpus, tmp_path):
    cfg = tmp_path / "cfg.json"
    cfg.write_text(json.dumps(CONFIG))
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    run = tmp_path / "killed"
    # The progress bar is the signal: stderr is a pseudo-terminal, so the command draws its bar as
    # for a user. train() advances the bar for step n before it saves the checkpoint of step n, so
    # a bar at 11 means the checkpoint of step 10 is complete.
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 160, 0, 0))  # a terminal wide enough for the bar
    # tqdm's own overrides: redraw at every step, so no step passes unseen however fast the steps are
    bar_env = {**env, "TQDM_MININTERVAL": "0", "TQDM_MINITERS": "1"}
    proc = subprocess.Popen(train(corpus, run, cfg, quiet=False), env=bar_env, stdout=subprocess.DEVNULL, stderr=slave)
    os.close(slave)
    state = run / "state.json"
    guard = threading.Timer(600, proc.kill)  # a trainer that never draws its bar cannot hang the suite
    guard.start()
    try:
        step = wait_for_step(master, 11)
        assert proc.poll() is None, (f"training ended (at bar step {step}) before it could be killed; "
                                     f"it printed {wait_for_step.last_output[-600:]!r}")
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=60)
    finally:
        guard.cancel()
        os.close(master)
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
