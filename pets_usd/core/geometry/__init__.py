"""Rigid-body maths shared by every part: rotations, SE(3), dual quaternions, chamfer."""

from __future__ import annotations

from typing import Any

import numpy as np


def as_torch(x: Any, dtype=None):
    """Return ``(tensor, was_numpy)``; numpy arrays become float64 tensors unless ``dtype`` is given."""
    import torch

    if isinstance(x, torch.Tensor):
        return (x if dtype is None else x.to(dtype)), False
    arr = np.asarray(x)
    t = torch.from_numpy(np.asarray(arr, order="C").copy() if not arr.flags.writeable else np.asarray(arr, order="C"))
    if dtype is not None:
        t = t.to(dtype)
    elif t.is_floating_point() and t.dtype not in (torch.float32, torch.float64):
        t = t.double()
    return t, True


def to_numpy_if(t, was_numpy: bool):
    """Return ``t`` as a numpy array when the caller passed numpy."""
    return t.detach().cpu().numpy() if was_numpy else t

__all__ = ["as_torch", "chamfer", "dual_quaternion", "mesh", "rotations", "se3", "to_numpy_if", "xz_grid"]
