"""corpus-report: statistics read back from the USD shots, text and PNG."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from pets_usd.synth.corpus import CorpusConfig, build_corpus
from pets_usd.synth.report import CorpusStats, corpus_stats


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "c"
    build_corpus(out, CorpusConfig(scenes=2, clips_per_scene=2, seed=8))
    return out


def test_stats_match_the_manifest(corpus):
    import json

    stats = corpus_stats(corpus)
    manifest = json.loads((corpus / "corpus.json").read_text())
    expected = {}
    for s in manifest["scenes"]:
        for c in s["clips"]:
            for k, v in c["labels"].items():
                expected[k] = expected.get(k, 0) + v
    assert stats.clips == 4 and dict(stats.label_frames) == expected
    assert len(stats.path_lengths) == 4 and all(p >= 0 for p in stats.path_lengths)
    text = stats.text()
    assert "behaviour" in text and "jumps up" in text and "path length" in text


def test_jump_heights_and_path_lengths_are_measured():
    from pets_usd.core.motion import Motion

    n = 40
    root = np.repeat(np.eye(4)[None], n, 0)
    root[:, 0, 3] = np.linspace(0, 2.0, n)  # 2 m along x
    root[20:, 1, 3] = 0.5  # ends 0.5 m higher
    labels = ["walk"] * 15 + ["jump_up"] * 10 + ["idle"] * 15
    stats = CorpusStats()
    stats.add(Motion(30, root, np.zeros((n, 25, 3)), labels))
    assert stats.path_lengths[0] == pytest.approx(2.0)
    assert stats.jump_heights == [pytest.approx(0.5)]


def test_cli_prints_and_plots(corpus, tmp_path):
    png = tmp_path / "r.png"
    r = subprocess.run([sys.executable, "-m", "pets_usd.cli", "corpus-report", str(corpus), "--plot", str(png),
                        "--no-progress"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "clips: 4" in r.stdout
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    r = subprocess.run([sys.executable, "-m", "pets_usd.cli", "corpus-report", str(corpus), "--plot", str(png)],
                       capture_output=True, text=True)
    assert r.returncode == 3 and "already exists" in r.stderr  # bad input: exit 3 (EXIT_INPUT)
    r = subprocess.run([sys.executable, "-m", "pets_usd.cli", "corpus-report", str(tmp_path / "none")],
                       capture_output=True, text=True)
    assert r.returncode == 3 and "Traceback" not in r.stderr


def test_back_to_back_jumps_are_two_jumps():
    from pets_usd.core.motion import Motion

    n = 30
    root = np.repeat(np.eye(4)[None], n, 0)
    root[10:20, 1, 3] = 0.6  # up at 10, down at 20
    labels = ["idle"] * 5 + ["jump_up"] * 8 + ["jump_down"] * 10 + ["idle"] * 7
    stats = CorpusStats()
    stats.add(Motion(30, root, np.zeros((n, 25, 3)), labels))
    assert stats.jump_heights == [pytest.approx(0.6), pytest.approx(-0.6)]
