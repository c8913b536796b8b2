"""Synthetic clips that honour the batch contract (real geometry maths, random-but-valid motion)."""

from __future__ import annotations

import math

import pytest
import torch

from pets_usd.core.geometry.rotations import axis_angle_to_matrix, yaw_matrix
from pets_usd.core.geometry.se3 import invert_rigid, make_rigid, rigid_to_9d
from pets_usd.model.config import ModelConfig


def synthetic_clip(seed: int, T: int = 16, n_bg: int = 256, n_limb: int = 64, J: int = 25) -> dict[str, torch.Tensor]:
    """One unbatched clip: a cat walking on a floor (y = -gap) in the start frame."""
    g = torch.Generator().manual_seed(seed)
    r = lambda *s: torch.rand(*s, generator=g)  # noqa: E731
    gap = 0.05 * r(())
    floor = torch.stack([(r(n_bg) * 2 - 1) * 1.5, torch.full((n_bg,), -float(gap)), (r(n_bg) * 2 - 1) * 1.5], dim=-1)
    speed, turn = 0.6 * r(()), (r(()) * 2 - 1) * 1.5  # m/s, rad/s
    fps = 30.0
    yaw = turn * torch.arange(T + 1) / fps
    step = speed / fps
    pos = torch.zeros(T + 1, 3)
    for t in range(1, T + 1):
        pos[t] = pos[t - 1] + step * torch.stack([torch.sin(yaw[t - 1]), torch.zeros(()), torch.cos(yaw[t - 1])])
    gs = make_rigid(yaw_matrix(yaw), pos)
    dg = rigid_to_9d(invert_rigid(gs[:-1]) @ gs[1:])
    phase = r(J, 3) * 2 * math.pi
    amp = 0.3 * r(J, 3)
    tt = torch.arange(T + 1)[:, None, None] / fps
    a = amp * torch.sin(2 * math.pi * 2.0 * speed * tt + phase)
    limb = torch.stack([(r(n_limb) * 2 - 1) * 0.07, r(n_limb) * 0.15, (r(n_limb) * 2 - 1) * 0.2], dim=-1)
    return {
        "p_bg": floor.float(),
        "p_limb": limb.float(),
        "d_fg": torch.tensor([0.15 + float(gap)]),
        "g": gs.float(),
        "dg": dg.float(),
        "a": a.float(),
        "jump": torch.zeros(T + 1, dtype=torch.bool),
        "labels": torch.ones(T + 1, dtype=torch.int64),
    }


def stack(clips):
    return {k: torch.stack([c[k] for c in clips]) for k in clips[0]}


def tiny_config(**kw) -> ModelConfig:
    base = dict(num_steps=16, pointnet_widths=(16, 32), code_dim=16, channels=16, hidden=32, time_dim=16,
                latent_trajectory=8, latent_articulation=8, cdd_limb_points=16, cdd_bg_points=64, cdd_frame_stride=2)
    base.update(kw)
    return ModelConfig(**base)


@pytest.fixture
def clips():
    return [synthetic_clip(i) for i in range(8)]


@pytest.fixture(autouse=True)
def _one_thread():
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)
