"""The newcomer's path, end to end (small sizes): layers, variants, preview files, summary."""

from __future__ import annotations

import subprocess
import sys

from pxr import Usd

from pets_usd.cli.demo import DemoConfig, run_demo
from pets_usd.usd.animation import read_animation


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
    for name in vset.GetVariantNames():
        vset.SetVariantSelection(name)
        s = summary.samples[name]
        assert s["frames"] == 31
        low, high = _floating_window(read_animation(stage), tmp_path / "room.usda")
        assert low <= s["floating_m"] <= high, (name, s["floating_m"], low, high)


def _floating_window(motion, room, samples=20_000, limb=256):
    """Where the demo's floating error must lie, computed from the written layers with exact distances.

    The metric is the mean, over the 256 limb points moved by the root of every non-jump frame, of
    the distance to the nearest of ``samples`` points drawn on the room's surface. Each such distance
    is at least the exact distance to the surface (trimesh's closest point), and at most that plus
    the gap from the closest surface point to its nearest sample, whose mean for uniform samples of
    density rho = samples / area is 1 / (2 sqrt(rho)) (nearest neighbour in a planar Poisson
    process). Window: [exact mean, exact mean + 2 x that gap] (margin 2 on the expected gap)."""
    import numpy as np
    import trimesh

    from pets_usd.core.species.template import default_cat
    from pets_usd.data.conditions import limb_points
    from pets_usd.usd.scene import read_scene_geometry

    scene = read_scene_geometry(room)
    mesh = trimesh.Trimesh(scene.points, scene.faces, process=False)
    p = limb_points(default_cat(), limb)
    keep = ~motion.jump_mask()
    world = np.einsum("fab,nb->fna", motion.root[keep, :3, :3], p) + motion.root[keep, None, :3, 3]
    _, exact, _ = trimesh.proximity.closest_point(mesh, world.reshape(-1, 3))
    gap = 0.5 / np.sqrt(samples / mesh.area)
    return float(exact.mean()), float(exact.mean() + 2 * gap)


def test_demo_cli_refuses_to_overwrite_without_force(tmp_path):
    args = [sys.executable, "-m", "pets_usd.cli", "demo", "-o", str(tmp_path), "--samples", "1", "--seconds", "0.5",
            "--no-render", "--quiet"]
    first = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr
    assert "floating error" in first.stdout and "shot.usda" in first.stdout
    again = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert again.returncode == 3 and "already exists" in again.stderr  # bad input: exit 3
