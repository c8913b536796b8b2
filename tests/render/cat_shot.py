"""A real cat shot for render tests: the project's cat asset, an animation layer and a shot layer."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pets_usd.core.motion import Motion
from pets_usd.core.species.template import default_cat
from pets_usd.usd.animation import write_animation
from pets_usd.usd.asset import write_cat_asset
from pets_usd.usd.shot import write_shot
from pets_usd.usd.stage import CANONICAL


def cat_motion(num_frames: int = 8, fps: float = 24.0) -> Motion:
    """The cat walks 0.4 m along +Z while turning its head and raising its tail."""
    cat = default_cat()
    j = cat.skeleton.num_joints
    root = np.repeat(np.eye(4)[None], num_frames, 0)
    root[:, 2, 3] = np.linspace(0.0, 0.4, num_frames)
    so3 = np.zeros((num_frames, j, 3))
    names = list(cat.skeleton.names)
    s = np.linspace(0.0, 1.0, num_frames)
    so3[:, names.index("spine4"), 1] = 0.6 * s  # head turns
    so3[:, names.index("tail1"), 0] = -0.9 * s  # tail lifts
    so3[:, names.index("L_shoulder"), 0] = 0.5 * np.sin(2 * np.pi * s)
    return Motion(fps, root, so3, ["walk"] * num_frames)


def write_cat_shot(folder: Path, num_frames: int = 8, texture: str | None = None) -> Path:
    """asset.usda + anim_walk.usda + shot.usda in ``folder``; returns the shot path."""
    folder.mkdir(parents=True, exist_ok=True)
    cat = default_cat()
    asset = write_cat_asset(cat, folder / "cat.usda", texture=texture)
    motion = cat_motion(num_frames)
    anim = write_animation(motion, folder / "anim_walk.usda", cat.skeleton)
    return write_shot(folder / "shot.usda", None, asset, {"walk": anim}, CANONICAL, motion.fps, 0, num_frames - 1)
