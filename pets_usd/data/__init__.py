"""USD shots -> training tensors: :class:`ClipDataset` (see :mod:`pets_usd.data.dataset` for the batch contract)."""

from __future__ import annotations

from pets_usd.data.dataset import ClipDataset, DataConfig, find_shots, read_shot

__all__ = ["ClipDataset", "DataConfig", "find_shots", "read_shot"]
