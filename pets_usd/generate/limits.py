"""The documented limits of one :func:`~pets_usd.generate.sampling.generate` call.

Every generated motion is held in memory until its layer is written, and its layer is
authored in memory before it is saved, so a request is bounded up front: at most
:data:`MAX_SAMPLES` samples per call and :data:`MAX_FRAMES_PER_SAMPLE` frames per sample.
A request beyond either is refused at once with :class:`~pets_usd.core.errors.LimitError`
(one line: the limit and an estimate of the time and memory the request would take),
before anything is read or written.

The estimates come from this project's 2-core machine: a 301-frame sample took 0.81 s
from conditions to its written layer (sampling 0.19 s, model 0.09 s, affordances 0.29 s,
authoring 0.24 s), about 2.7 ms per frame; a motion holds 728 bytes per frame (root pose
16 doubles + 25 joint rotations x 3 doubles), and authoring a layer peaks at about
5 kB per frame (``benchmarks/bench_scale.py``: 487 MB for 100,000 frames).

Example:
    >>> check_request(samples=3, seconds=6.0, fps=30.0)
    181
    >>> check_request(samples=3, seconds=1e7, fps=30.0)
    Traceback (most recent call last):
        ...
    pets_usd.core.errors.LimitError: seconds 1e+07 asks for 300,000,001 frames per sample at 30 fps; the limit is 18,001 (600 s): about 675 hours and 2155 GB for 3 samples
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from pets_usd.core.errors import LimitError

#: Samples (variants) one call generates.
MAX_SAMPLES = 32
#: Frames of one sample, at the output's frame rate (10 minutes at 30 fps, plus the first frame).
MAX_FRAMES_PER_SAMPLE = 18_001
#: Measured seconds per generated frame (see the module docstring), for the estimate.
SECONDS_PER_FRAME = 2.7e-3
#: Bytes a generated motion holds per frame, and bytes authoring its layer peaks at per frame.
MOTION_BYTES_PER_FRAME = 728
LAYER_BYTES_PER_FRAME = 5_000


def frames_for(seconds: float, fps: float) -> int:
    """Frames of a motion ``seconds`` long at ``fps`` (both ends included)."""
    return int(round(seconds * fps)) + 1


def estimate(samples: int, frames: int) -> tuple[float, float]:
    """(seconds, bytes) a request of ``samples`` x ``frames`` would take."""
    return samples * frames * SECONDS_PER_FRAME, samples * frames * MOTION_BYTES_PER_FRAME + frames * LAYER_BYTES_PER_FRAME


def _human(seconds: float, nbytes: float) -> str:
    t = f"{seconds / 3600:.0f} hours" if seconds >= 7200 else f"{seconds / 60:.0f} minutes" if seconds >= 120 else f"{seconds:.0f} s"
    return f"about {t} and {nbytes / 1e9:.0f} GB" if nbytes >= 1e9 else f"about {t} and {nbytes / 1e6:.0f} MB"


def checkpoint_fps(checkpoint: str | os.PathLike | None) -> float | None:
    """The frame rate a checkpoint generates at, from its JSON alone (None if that cannot be read).

    Reads the file :func:`pets_usd.model.checkpoint.checkpoint_paths` names without importing
    :mod:`pets_usd.model` (which imports torch), so a refusal costs no model import.
    """
    p = Path(checkpoint) if checkpoint else Path(__file__).resolve().parent.parent / "checkpoints" / "default"
    config = p / "model.json" if p.is_dir() else p if p.suffix == ".json" else p.with_suffix(".json")
    try:
        return float(json.loads(config.read_text())["model_config"]["fps"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def check_request(samples: int, seconds: float, fps: float) -> int:
    """Refuse a request beyond the limits; return its frames per sample.

    Raises:
        LimitError: ``samples`` > :data:`MAX_SAMPLES` or the frames per sample >
            :data:`MAX_FRAMES_PER_SAMPLE`; the message gives the limit and an estimate.
    """
    frames = frames_for(seconds, fps) if seconds * fps < 1e15 else 10**15
    if samples > MAX_SAMPLES:
        t, b = estimate(samples, min(frames, MAX_FRAMES_PER_SAMPLE))
        raise LimitError(f"samples {samples} is above the limit of {MAX_SAMPLES} samples per call: {_human(t, b)}; "
                         "split it into several calls with different seeds")
    if frames > MAX_FRAMES_PER_SAMPLE:
        t, b = estimate(samples, frames)
        raise LimitError(f"seconds {seconds:g} asks for {frames:,} frames per sample at {fps:g} fps; the limit is "
                         f"{MAX_FRAMES_PER_SAMPLE:,} ({(MAX_FRAMES_PER_SAMPLE - 1) / fps:.0f} s): {_human(t, b)} "
                         f"for {samples} sample{'s' if samples != 1 else ''}")
    return frames


__all__ = ["LAYER_BYTES_PER_FRAME", "MAX_FRAMES_PER_SAMPLE", "MAX_SAMPLES", "MOTION_BYTES_PER_FRAME", "SECONDS_PER_FRAME",
           "check_request", "checkpoint_fps", "estimate", "frames_for"]
