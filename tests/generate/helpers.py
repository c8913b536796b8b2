"""What the generator's tests share: a small untrained motion model (its plumbing, not its quality), and
the check of a ``GenerateConfig`` choice against its ``generate`` flag."""

from __future__ import annotations

import pytest
import torch

from pets_usd.core.errors import ConfigError
from pets_usd.model.config import ModelConfig
from pets_usd.model.motion_model import MotionModel

#: A ``generate`` command line with every argument it needs.
GENERATE_COMMAND = ["generate", "--scene", "s.usda", "--pet", "c.usda", "--auto-start", "-o", "o.usda"]
#: The small model's config (16 steps per clip, narrow layers): fast on CPU.
SMALL_MODEL = dict(num_steps=16, pointnet_widths=(16, 32), code_dim=32, channels=32, hidden=64, time_dim=16)


def small_model(seed: int = 0, **overrides) -> MotionModel:
    """An untrained :class:`MotionModel` of :data:`SMALL_MODEL` (``overrides`` on top), weights drawn
    after ``torch.manual_seed(seed)``, in eval mode."""
    torch.manual_seed(seed)
    return MotionModel(ModelConfig(**{**SMALL_MODEL, **overrides})).eval()


def check_config_choice(field: str, other: str, unknown: str) -> None:
    """``GenerateConfig`` refuses ``unknown`` for ``field``, and ``generate``'s ``--field`` defaults to the
    config's value, takes ``other`` and refuses ``unknown``."""
    from pets_usd.cli.main import build_parser
    from pets_usd.generate.sampling import GenerateConfig

    with pytest.raises(ConfigError, match=f"{field} '{unknown}'"):
        GenerateConfig(**{field: unknown})
    flag = f"--{field.replace('_', '-')}"
    assert getattr(build_parser().parse_args(GENERATE_COMMAND), field) == getattr(GenerateConfig(), field)
    assert getattr(build_parser().parse_args(GENERATE_COMMAND + [flag, other]), field) == other
    with pytest.raises(SystemExit):
        build_parser().parse_args(GENERATE_COMMAND + [flag, unknown])
