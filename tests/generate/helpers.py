"""What the generator's tests share: a small untrained motion model (its plumbing, not its quality), the
check of a ``GenerateConfig`` choice against its ``generate`` flag, and a pet standing or walking."""

from __future__ import annotations

import numpy as np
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


def standing_pet(skeleton, x: float = 0.0, z: float = 0.0, yaw: float = 0.0):
    """(root pose [4, 4], joint angles [J, 3]) of ``skeleton`` standing on the floor at (x, 0, z),
    heading ``yaw`` (radians, +Z towards +X)."""
    from pets_usd.generate.sampling import standing_start

    pose = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    pose[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    pose[:3, 3] = (x, 0.0, z)
    return standing_start(skeleton, pose)


def walking_roots(speed: float, fps: float, frames: int = 12) -> np.ndarray:
    """Root poses [frames, 4, 4] heading +Z at ``speed`` m/s."""
    roots = np.repeat(np.eye(4)[None], frames, 0)
    roots[:, 2, 3] = speed * np.arange(frames) / fps
    return roots


def check_sampler_plays(scene, field: str, other: str, unknown: str, goal: np.ndarray, segment) -> None:
    """A pet standing in open floor at (-1, 0, -1), facing +Z, chained 2 s with a walk goal at ``goal`` [3]
    (the small model, seed 0): by default its first frames are the root of ``segment(skeleton, pose,
    articulation)`` (the synth's; the draws sway only its tail), with ``field=other`` they are the
    model's own (more than 0.1 m off it somewhere), and ``field=unknown`` is refused."""
    from pets_usd.core.motion import BEHAVIOURS
    from pets_usd.core.species.template import default_cat
    from pets_usd.generate.sampling import sample_motions, standing_start

    model, cat = small_model(), default_cat()
    start = np.eye(4)
    start[:3, 3] = (-1.0, 0.0, -1.0)

    def planner(sample, clip, root_pose):
        return goal, BEHAVIOURS.index("walk")

    frames = 61
    synth = sample_motions(model, scene, cat, start, frames, 1, 0, goals=planner)[0]
    own = sample_motions(model, scene, cat, start, frames, 1, 0, goals=planner, **{field: other})[0]
    assert synth.num_frames == own.num_frames == frames
    root, _ = segment(cat.skeleton, *standing_start(cat.skeleton, start))
    np.testing.assert_allclose(synth.root[: len(root)], root, atol=1e-9)
    assert np.abs(own.root[: len(root)] - root).max() > 0.1
    with pytest.raises(ConfigError, match=field):
        sample_motions(model, scene, cat, start, frames, 1, 0, goals=planner, **{field: unknown})
