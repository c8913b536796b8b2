"""The newcomer's path, end to end (small sizes): layers, variants, preview files, summary."""

from __future__ import annotations

import subprocess
import sys

from pxr import Usd

from pets_usd.cli.demo import DemoConfig, run_demo


def test_demo_end_to_end_small(tmp_path, usd_assert_valid):
    summary = run_demo(tmp_path, DemoConfig(samples=2, seconds=1.0, width=48, height=36, spp=2))
    names = {p.name for p in summary.files}
    assert {"room.usda", "cat.usda", "shot.usda", "anim_shot_sample_0.usda", "anim_shot_sample_1.usda",
            "preview.mp4", "preview.gif", "preview_contact.png"} <= names
    for p in summary.files:
        assert p.exists() and p.stat().st_size > 0
        if p.suffix == ".usda":
            usd_assert_valid(p)
    stage = Usd.Stage.Open(str(tmp_path / "shot.usda"))
    vset = stage.GetPrimAtPath("/Shot/Cat").GetVariantSets().GetVariantSet("motion")
    assert vset.GetVariantNames() == ["sample_0", "sample_1"]
    for s in summary.samples.values():
        assert s["frames"] == 31 and s["floating_m"] >= 0


def test_demo_cli_refuses_to_overwrite_without_force(tmp_path):
    args = [sys.executable, "-m", "pets_usd.cli", "demo", "-o", str(tmp_path), "--samples", "1", "--seconds", "0.5",
            "--no-render", "--quiet"]
    first = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr
    assert "floating error" in first.stdout and "shot.usda" in first.stdout
    again = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert again.returncode == 3 and "already exists" in again.stderr  # bad input: exit 3
