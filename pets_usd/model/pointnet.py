"""PointNet encoder (Qi et al. 2017): a shared per-point MLP and a max pool."""

from __future__ import annotations

import torch
from torch import Tensor, nn


class PointNet(nn.Module):
    """Order-invariant code of a point cloud.

    A shared per-point MLP with ReLU (no BatchNorm, so a
    data-parallel run equals a single-process run), a max over points, then a linear head.

    Args:
        widths: channel widths of the shared per-point MLP.
        out_dim: size of the returned code.

    Example:
        >>> net = PointNet((16, 32), 8)
        >>> net(torch.zeros(2, 100, 3)).shape
        torch.Size([2, 8])
    """

    def __init__(self, widths: tuple[int, ...] = (64, 128, 256), out_dim: int = 128, in_dim: int = 3):
        super().__init__()
        layers: list[nn.Module] = []
        c = in_dim
        for w in widths:
            layers += [nn.Linear(c, w), nn.ReLU()]
            c = w
        self.shared = nn.Sequential(*layers)
        self.head = nn.Sequential(nn.Linear(c, out_dim), nn.ReLU(), nn.Linear(out_dim, out_dim))

    def forward(self, points: Tensor) -> Tensor:
        """points: [B, N, 3] -> code [B, out_dim]."""
        f = self.shared(points)  # [B, N, C] (the shared MLP as matmuls: faster than 1x1 convs on CPU)
        return self.head(f.amax(dim=1))
