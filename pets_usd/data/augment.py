"""Augmentation of training windows.

- One random rotation about the up axis and translation, applied to motion and scene together.
  Because every tensor of the batch contract is expressed in the clip's start frame, a rigid
  yaw + translation of the whole world changes no tensor except through which background points
  get sampled; it exercises (and the tests check) that invariance, and varies P_bg between
  epochs as the paper's augmentation does.
- A vertical start offset (:func:`start_height_offset`): the window starts, with its history,
  off the ground truth's height and eases back onto it, as a chained clip must when the clip
  before it ended a little off its surface.
"""

from __future__ import annotations

import numpy as np

from pets_usd.core.easing import smoothstep
from pets_usd.core.geometry.rotations import yaw_matrix
from pets_usd.core.geometry.se3 import make_rigid, transform_points


def random_yaw_translation(rng: np.random.Generator, max_shift: float = 2.0) -> np.ndarray:
    """A rigid transform [4, 4]: uniform yaw about +Y, horizontal shift uniform in +-``max_shift`` metres.

    Example:
        >>> m = random_yaw_translation(np.random.default_rng(0))
        >>> bool(np.allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3))), float(m[1, 3])
        (True, 0.0)
    """
    yaw = rng.uniform(-np.pi, np.pi)
    shift = rng.uniform(-max_shift, max_shift, 2)
    return make_rigid(yaw_matrix(np.asarray(yaw)), np.array([shift[0], 0.0, shift[1]]))


def apply_to_world(transform: np.ndarray, root: np.ndarray, scene_points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Move root poses [T, 4, 4] and scene points [V, 3] by the same rigid ``transform`` [4, 4]."""
    return transform[None] @ root, transform_points(transform, scene_points)


def start_height_offset(past: np.ndarray, root: np.ndarray, offset: float, ramp_frames: int) -> tuple[np.ndarray, np.ndarray]:
    """Shift the history ``past`` [P, 4, 4] and the window ``root`` [T+1, 4, 4] up by ``offset`` metres,
    easing the window back onto its own heights over ``ramp_frames`` frames (smoothstep; C1 at both ends).

    Example:
        >>> root = np.repeat(np.eye(4)[None], 5, 0)
        >>> past, out = start_height_offset(root[:2].copy(), root, 0.1, 2)
        >>> past[:, 1, 3].tolist(), out[:, 1, 3].round(3).tolist()
        ([0.1, 0.1], [0.1, 0.05, 0.0, 0.0, 0.0])
    """
    ease = 1.0 - smoothstep(np.clip(np.arange(len(root)) / max(int(ramp_frames), 1), 0.0, 1.0))
    past, root = np.array(past, dtype=np.float64), np.array(root, dtype=np.float64)
    past[:, 1, 3] += offset
    root[:, 1, 3] += offset * ease
    return past, root
