"""Small helpers for the foundation tests (random poses, motions)."""

from __future__ import annotations

import numpy as np

from pets_usd.geometry.rotations import axis_angle_to_matrix
from pets_usd.geometry.se3 import make_rigid
from pets_usd.motion import Motion


def random_motion(num_frames: int, num_joints: int = 25, seed: int = 0, scale: float = 0.4) -> Motion:
    rng = np.random.default_rng(seed)
    so3 = rng.normal(0, scale, (num_frames, num_joints, 3))
    root = make_rigid(axis_angle_to_matrix(rng.normal(0, 1, (num_frames, 3))), rng.normal(0, 1, (num_frames, 3)))
    labels = [("walk", "jump_up", "idle")[i * 3 // num_frames] for i in range(num_frames)]
    return Motion(30.0, root, so3, labels)
