"""What the generator's tests share: a small untrained motion model (its plumbing, not its quality)."""

from __future__ import annotations

import torch

from pets_usd.model.config import ModelConfig
from pets_usd.model.motion_model import MotionModel

#: The small model's config (16 steps per clip, narrow layers): fast on CPU.
SMALL_MODEL = dict(num_steps=16, pointnet_widths=(16, 32), code_dim=32, channels=32, hidden=64, time_dim=16)


def small_model(seed: int = 0, **overrides) -> MotionModel:
    """An untrained :class:`MotionModel` of :data:`SMALL_MODEL` (``overrides`` on top), weights drawn
    after ``torch.manual_seed(seed)``, in eval mode."""
    torch.manual_seed(seed)
    return MotionModel(ModelConfig(**{**SMALL_MODEL, **overrides})).eval()
