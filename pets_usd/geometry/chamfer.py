"""Nearest-point distances and the (one-directional) Chamfer distance, in torch."""

from __future__ import annotations

import torch

from pets_usd.geometry import as_torch, to_numpy_if


def nearest_distance(a, b, chunk: int = 4096):
    """Distance from each point of ``a`` [..., N, 3] to its nearest in ``b`` [..., M, 3] -> [..., N].

    Chunked over N so memory stays bounded; differentiable with respect to both.
    """
    a, was_np = as_torch(a)
    b, _ = as_torch(b, dtype=a.dtype)
    outs = []
    for s in range(0, a.shape[-2], chunk):
        d2 = torch.cdist(a[..., s : s + chunk, :], b).square().amin(-1)
        outs.append(d2.clamp_min(1e-18).sqrt())
    return to_numpy_if(torch.cat(outs, dim=-1), was_np)


def chamfer(a, b):
    """Mean distance from ``a`` [..., N, 3] to ``b`` [..., M, 3] -> [...] (the paper's Chamfer(P_limb, P_bg))."""
    d, was_np = as_torch(nearest_distance(a, b))
    return to_numpy_if(d.mean(-1), was_np)
