"""Model checkpoints: safetensors weights + a JSON config beside them. Never pickles.

A checkpoint is the pair ``<name>.safetensors`` + ``<name>.json``; a folder holding
``model.safetensors`` + ``model.json`` also names one (the shipped default is
``pets_usd/checkpoints/default/``). A checkpoint folder may hold a *rest expert* in its
:data:`REST_EXPERT` sub-folder: a checkpoint of the same model fine-tuned for settling into the
rests (sit, lie, groom), which the sampler runs for the clips a pet spends resting where it was
sent (:func:`load_rest_expert`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from pets_usd.core.errors import InputError, PetsError
from pets_usd.core.io import atomic_path, atomic_write_text

FORMAT = "pets-usd-motion-model"
FORMAT_VERSION = 1
_PICKLE_MAGIC = (b"\x80", b"PK\x03\x04")  # pickle protocol >= 2, torch.save zip archive


def checkpoint_paths(path: str | os.PathLike) -> tuple[Path, Path]:
    """(weights .safetensors, config .json) for a checkpoint file or folder."""
    p = Path(path)
    if p.is_dir():
        return p / "model.safetensors", p / "model.json"
    if p.suffix == ".json":
        return p.with_suffix(".safetensors"), p
    return p.with_suffix(".safetensors") if p.suffix != ".safetensors" else p, p.with_suffix(".json")


def check_safetensors(path: Path) -> None:
    """Raise InputError unless ``path`` is a readable safetensors file (refuses pickles)."""
    if not path.is_file():
        raise InputError(path, "checkpoint weights not found")
    with open(path, "rb") as fh:
        head = fh.read(9)
        # a safetensors file is its header length (u64, little-endian) then a JSON header; the
        # length's low byte may be 0x80, so the pickle test comes only after that structure fails
        n = int.from_bytes(head[:8], "little") if len(head) == 9 else 0
        structured = head[8:9] == b"{" and 0 < n <= 100_000_000 and n + 8 <= path.stat().st_size
        if not structured and any(head.startswith(m) for m in _PICKLE_MAGIC):
            raise InputError(path, "is a pickle/torch.save file; only safetensors checkpoints are loaded (pickles can run code)")
        if len(head) < 9:
            raise InputError(path, "not a safetensors file (too short)")
        if not structured:
            raise InputError(path, "not a safetensors file (bad header length)")
        fh.seek(8)
        try:
            json.loads(fh.read(n))
        except (UnicodeDecodeError, json.JSONDecodeError):
            raise InputError(path, "not a safetensors file (unreadable header)") from None


def read_tensors(path: str | os.PathLike) -> dict[str, Any]:
    """Load every tensor of a safetensors file (after :func:`check_safetensors`)."""
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    path = Path(path)
    check_safetensors(path)
    try:
        return load_file(str(path))
    except (SafetensorError, OSError, ValueError) as exc:
        raise InputError(path, f"unreadable safetensors file ({exc})") from None


def write_tensors(tensors: dict[str, Any], path: str | os.PathLike, force: bool = False, metadata: dict[str, str] | None = None) -> Path:
    """Write tensors atomically as safetensors (contiguous copies, deterministic bytes)."""
    from safetensors.torch import save_file

    data = {k: v.detach().cpu().contiguous() for k, v in tensors.items()}
    with atomic_path(path, force=force) as tmp:
        save_file(data, str(tmp), metadata=metadata)
    return Path(path)


def save_model(model, path: str | os.PathLike, info: dict[str, Any] | None = None, force: bool = False) -> Path:
    """Save a MotionModel as ``<path>.safetensors`` + ``<path>.json``; returns the weights path.

    Args:
        model: a :class:`pets_usd.model.MotionModel`.
        path: the checkpoint file (any suffix is replaced) or a folder (``model.*`` inside).
        info: extra provenance for the JSON (training data, steps, metrics).
        force: overwrite existing files.

    Example:
        >>> import tempfile, torch
        >>> from pets_usd.model import MotionModel, ModelConfig
        >>> m = MotionModel(ModelConfig(num_steps=8, code_dim=8, channels=8, hidden=8, time_dim=8))
        >>> d = tempfile.mkdtemp()
        >>> w = save_model(m, d + "/m")
        >>> load_model(w).cfg == m.cfg
        True
    """
    weights, config = checkpoint_paths(path)
    doc = {"format": FORMAT, "version": FORMAT_VERSION, "model_config": model.cfg.to_dict(), "info": info or {}}
    write_tensors(model.state_dict(), weights, force=force, metadata={"format": FORMAT})
    atomic_write_text(config, json.dumps(doc, indent=2, sort_keys=True) + "\n", force=force)
    return weights


def read_config(path: str | os.PathLike) -> dict[str, Any]:
    """The JSON document of a checkpoint (format checked)."""
    _, config = checkpoint_paths(path)
    if not config.is_file():
        raise InputError(config, "checkpoint config JSON not found (expected beside the .safetensors)")
    try:
        doc = json.loads(config.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(config, f"not valid JSON ({exc.__class__.__name__})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise InputError(config, f"not a {FORMAT} config (missing 'format': '{FORMAT}')")
    if doc.get("version") != FORMAT_VERSION:
        raise InputError(config, f"unsupported checkpoint version {doc.get('version')!r} (this build reads {FORMAT_VERSION})")
    return doc


def load_state(model, tensors: dict[str, Any], path: Path) -> None:
    """Copy tensors into ``model``; InputError on missing/unexpected keys or shape mismatch."""
    own = model.state_dict()
    missing = sorted(set(own) - set(tensors))
    extra = sorted(set(tensors) - set(own))
    if missing:
        raise InputError(path, f"missing tensor {missing[0]!r} ({len(missing)} missing): checkpoint does not match its config")
    if extra:
        raise InputError(path, f"unexpected tensor {extra[0]!r} ({len(extra)} unexpected): checkpoint does not match its config")
    for k, v in own.items():
        if tuple(tensors[k].shape) != tuple(v.shape):
            raise InputError(path, f"shape mismatch for {k!r}: file has {tuple(tensors[k].shape)}, config expects {tuple(v.shape)}")
    model.load_state_dict(tensors, strict=True)


def load_model(path: str | os.PathLike, device: str = "cpu"):
    """Load a MotionModel checkpoint (eval mode); clear InputError on any bad file."""
    from pets_usd.model.config import ModelConfig
    from pets_usd.model.motion_model import MotionModel

    weights, config = checkpoint_paths(path)
    check_safetensors(weights)
    doc = read_config(path)
    try:
        cfg = ModelConfig.from_saved(doc["model_config"])
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(config, f"bad model_config ({exc})") from None
    model = MotionModel(cfg)
    load_state(model, read_tensors(weights), weights)
    model.checkpoint_info = doc.get("info", {})
    return model.to(device).eval()


DEFAULT_CHECKPOINT = Path(__file__).resolve().parent.parent / "checkpoints" / "default"


def load_default_model(device: str = "cpu"):
    """The checkpoint shipped with the package (pets_usd/checkpoints/default/).

    Example:
        >>> m = load_default_model()  # doctest: +SKIP
    """
    if not (DEFAULT_CHECKPOINT / "model.safetensors").is_file():
        raise PetsError(f"{DEFAULT_CHECKPOINT}: the default checkpoint is not installed")
    return load_model(DEFAULT_CHECKPOINT, device)


#: The sub-folder of a checkpoint folder that holds its rest expert.
REST_EXPERT = "rests"
#: The config fields a rest expert shares with its checkpoint: those the sampler builds a clip's
#: conditions and chains the clips with.
SHARED_FIELDS = ("num_steps", "fps", "num_joints", "num_behaviours", "history_frames", "use_goal", "goal_heading",
                 "num_bg_points", "num_limb_points", "bg_near_share", "body_units", "joint_rotation", "root_rotation")


def load_rest_expert(path: str | os.PathLike, base=None, device: str = "cpu"):
    """The rest expert of the checkpoint folder ``path`` (its :data:`REST_EXPERT` sub-folder, a
    checkpoint itself), or None when it has none.

    Args:
        path: a checkpoint folder (a checkpoint given as a file has no rest expert).
        base: the model loaded from ``path``; the expert must share its :data:`SHARED_FIELDS`.
        device: where to load it.

    Raises:
        InputError: a bad expert checkpoint, or one whose config does not match ``base``'s.
    """
    folder = Path(path) / REST_EXPERT
    if not (folder / "model.safetensors").is_file():
        return None
    expert = load_model(folder, device)
    if base is not None:
        for name in SHARED_FIELDS:
            mine, theirs = getattr(expert.cfg, name), getattr(base.cfg, name)
            if mine != theirs:
                raise InputError(folder, f"rest expert does not match its checkpoint: {name} {mine!r}, "
                                         f"the checkpoint's {theirs!r}")
    return expert
