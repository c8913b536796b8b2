"""Rigid transforms [..., 4, 4] (column vectors) in torch; numpy in -> numpy out."""

from __future__ import annotations

import torch

from pets_usd.core.geometry import as_torch, to_numpy_if


def make_rigid(rotation, translation):
    """Build [..., 4, 4] from rotation [..., 3, 3] and translation [..., 3]."""
    r, was_np = as_torch(rotation)
    t, _ = as_torch(translation, dtype=r.dtype)
    top = torch.cat([r, t[..., :, None]], dim=-1)
    bottom = torch.zeros(top.shape[:-2] + (1, 4), dtype=r.dtype, device=r.device)
    bottom[..., 0, 3] = 1
    return to_numpy_if(torch.cat([top, bottom], dim=-2), was_np)


def invert_rigid(transform):
    """Inverse of rigid transforms [..., 4, 4] (R^T, -R^T t)."""
    m, was_np = as_torch(transform)
    rt = m[..., :3, :3].transpose(-1, -2)
    t = -(rt @ m[..., :3, 3:4])[..., 0]
    return to_numpy_if(make_rigid(rt, t), was_np)


def transform_points(transform, points):
    """Apply transforms [..., 4, 4] to points [..., N, 3] -> [..., N, 3]."""
    m, was_np = as_torch(transform)
    p, _ = as_torch(points, dtype=m.dtype)
    out = p @ m[..., :3, :3].transpose(-1, -2) + m[..., None, :3, 3]
    return to_numpy_if(out, was_np)


def rigid_to_9d(transform):
    """[..., 4, 4] -> [..., 9]: 6D rotation (first two columns) + translation."""
    from pets_usd.core.geometry.rotations import matrix_to_rot6d

    m, was_np = as_torch(transform)
    return to_numpy_if(torch.cat([matrix_to_rot6d(m[..., :3, :3]), m[..., :3, 3]], dim=-1), was_np)


def rigid_from_9d(x):
    """[..., 9] (6D rotation + translation) -> [..., 4, 4]."""
    from pets_usd.core.geometry.rotations import rot6d_to_matrix

    x, was_np = as_torch(x)
    return to_numpy_if(make_rigid(rot6d_to_matrix(x[..., :6]), x[..., 6:9]), was_np)
