"""Nearest-point distances and the (one-directional) Chamfer distance, in torch."""

from __future__ import annotations

import torch

from pets_usd.core.geometry import as_torch, to_numpy_if


def nearest_index(a, b, chunk: int = 4096):
    """Index [..., N] of the nearest point of ``b`` [..., M, 3] for each point of ``a`` [..., N, 3] (no gradient)."""
    a, was_np = as_torch(a)
    b, _ = as_torch(b, dtype=a.dtype)
    with torch.no_grad():
        idx = torch.cat([torch.cdist(a[..., s : s + chunk, :], b).argmin(-1) for s in range(0, a.shape[-2], chunk)], -1)
    return to_numpy_if(idx, was_np)


def nearest_distance(a, b, chunk: int = 4096):
    """Distance from each point of ``a`` [..., N, 3] to its nearest in ``b`` [..., M, 3] -> [..., N].

    The neighbours are found without gradient (cdist's backward is slow) and the distances
    to them recomputed with it: the same values and the same gradient as the min, several
    times faster. Chunked over N so memory stays bounded.
    """
    a, was_np = as_torch(a)
    b, _ = as_torch(b, dtype=a.dtype)
    idx = nearest_index(a, b, chunk)
    batch = torch.broadcast_shapes(a.shape[:-2], b.shape[:-2])
    a_b = a.expand(batch + a.shape[-2:])
    b_b = b.expand(batch + b.shape[-2:])
    idx = idx.expand(batch + idx.shape[-1:])
    nearest = torch.gather(b_b, -2, idx[..., None].expand(batch + (idx.shape[-1], 3)))
    d = (a_b - nearest).square().sum(-1).clamp_min(1e-18).sqrt()
    return to_numpy_if(d, was_np)


def chamfer(a, b):
    """Mean distance from ``a`` [..., N, 3] to ``b`` [..., M, 3] -> [...] (the paper's Chamfer(P_limb, P_bg))."""
    d, was_np = as_torch(nearest_distance(a, b))
    return to_numpy_if(d.mean(-1), was_np)
