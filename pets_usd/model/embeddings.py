"""Fourier feature embeddings and the sinusoidal time embeddings tau."""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn


class FourierEmbedding(nn.Module):
    """x -> [x, sin(2^k pi x), cos(2^k pi x)] for k < octaves (per channel).

    Example:
        >>> e = FourierEmbedding(9, octaves=4)
        >>> e(torch.zeros(2, 5, 9)).shape[-1] == e.out_dim == 9 * 9
        True
    """

    def __init__(self, in_dim: int, octaves: int = 4):
        super().__init__()
        self.in_dim = in_dim
        self.octaves = octaves
        self.out_dim = in_dim * (1 + 2 * octaves)
        self.register_buffer("freqs", (2.0 ** torch.arange(octaves)) * math.pi, persistent=False)

    def forward(self, x: Tensor) -> Tensor:
        """x: [..., in_dim] -> [..., out_dim]."""
        xf = x[..., None] * self.freqs  # [..., in_dim, octaves]
        out = torch.cat([x, torch.sin(xf).flatten(-2), torch.cos(xf).flatten(-2)], dim=-1)
        return out


def time_embedding(num_frames: int, dim: int = 128) -> Tensor:
    """Sinusoidal time embeddings tau_0..tau_{num_frames-1} -> [num_frames, dim].

    Example:
        >>> time_embedding(65, 128).shape
        torch.Size([65, 128])
    """
    # computed in float64 and rounded once, so the float32 table is the same on every CPU
    t = torch.arange(num_frames, dtype=torch.float64)[:, None]
    i = torch.arange(dim // 2, dtype=torch.float64)[None]
    freq = torch.exp(-math.log(1000.0) * i / (dim // 2))
    return torch.cat([torch.sin(t * freq), torch.cos(t * freq)], dim=-1).float()


def mlp(in_dim: int, hidden: int, out_dim: int) -> nn.Sequential:
    """Two-layer MLP with SiLU."""
    return nn.Sequential(nn.Linear(in_dim, hidden), nn.SiLU(), nn.Linear(hidden, out_dim))


class TemporalConv(nn.Module):
    """A ConvNet over time: residual 1D convolution blocks, [B, T, C] -> [B, T', C].

    Args:
        channels: C.
        blocks: number of residual blocks.
        downsample: number of stride-2 reductions applied after the blocks (encoder side).
    """

    def __init__(self, channels: int, blocks: int = 2, downsample: int = 0, kernel: int = 5):
        super().__init__()
        pad = kernel // 2
        self.blocks = nn.ModuleList(
            nn.Sequential(nn.Conv1d(channels, channels, kernel, padding=pad), nn.SiLU(), nn.Conv1d(channels, channels, kernel, padding=pad))
            for _ in range(blocks)
        )
        self.down = nn.ModuleList(nn.Conv1d(channels, channels, 4, stride=2, padding=1) for _ in range(downsample))

    def forward(self, x: Tensor) -> Tensor:
        """x: [B, T, C] -> [B, T', C] (T' = T / 2^downsample)."""
        h = x.transpose(1, 2)
        for b in self.blocks:
            h = h + b(torch.nn.functional.silu(h))
        for d in self.down:
            h = torch.nn.functional.silu(d(h))
        return h.transpose(1, 2)
