"""A writer killed mid-write (SIGKILL) leaves the previous file intact and nothing partial in its place."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

from pxr import Sdf

from pets_usd.core.io import atomic_path, remove_stale_temporaries

WRITER = r"""
import contextlib, sys, numpy as np
import pets_usd.usd.stage as stage_module
from pets_usd.core.motion import Motion
from pets_usd.core.species.quad import quad_skeleton
from pets_usd.usd.animation import write_animation

real_atomic_path = stage_module.atomic_path

@contextlib.contextmanager
def signalling_atomic_path(path, force=False):
    # the real atomic_path; between the export into the temporary and its rename onto the target
    # (the widest window a crash can hit) it says so and waits there to be killed
    with real_atomic_path(path, force) as tmp:
        yield tmp
        if sys.argv[3] == "pause":
            print("exported", tmp, flush=True)
            sys.stdin.readline()

stage_module.atomic_path = signalling_atomic_path
n = int(sys.argv[2])
m = Motion(30.0, np.repeat(np.eye(4)[None], n, 0), np.full((n, 25, 3), 0.1))
write_animation(m, sys.argv[1], quad_skeleton(), force=True)
print("done", flush=True)
"""


def test_sigkill_mid_write_keeps_previous_layer(tmp_path):
    target = tmp_path / "anim.usda"
    subprocess.run([sys.executable, "-c", WRITER, str(target), "30", "go"], check=True, timeout=120)
    before = target.read_bytes()
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(target), "3000", "pause"], stdout=subprocess.PIPE,
                            stdin=subprocess.PIPE, text=True)
    # Blocks until the writer has exported the new layer into its temporary and waits before the
    # rename; the kill lands there, not at a guessed moment.
    line = proc.stdout.readline()
    assert line.startswith("exported "), line
    tmp = Path(line.split(" ", 1)[1].strip())
    assert tmp.is_file() and tmp.stat().st_size > len(before)  # the new layer is there, not yet renamed
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert target.read_bytes() == before  # the previous layer, intact
    assert Sdf.Layer.OpenAsAnonymous(str(target)) is not None
    leftovers = [p for p in tmp_path.iterdir() if p != target]
    assert tmp in leftovers
    # whatever the killed writer left is a hidden temporary, never the target; the next writer removes it
    assert all(p.name.startswith(".anim.") and ".tmp" in p.name for p in leftovers)
    remove_stale_temporaries(target)
    assert [p for p in tmp_path.iterdir()] == [target]


def test_failed_writer_leaves_nothing(tmp_path):
    target = tmp_path / "out.usda"
    try:
        with atomic_path(target) as tmp:
            Path(tmp).write_text("partial")
            raise RuntimeError("boom")
    except RuntimeError:
        pass
    assert list(tmp_path.iterdir()) == []


def test_live_writers_temporaries_are_kept(tmp_path):
    target = tmp_path / "a.usda"
    mine = tmp_path / f".a.{os.getpid()}.xyz.tmp.usda"
    mine.write_text("in progress")
    dead = tmp_path / ".a.999999999.xyz.tmp.usda"
    dead.write_text("stale")
    assert remove_stale_temporaries(target) == [dead]
    assert mine.exists()
