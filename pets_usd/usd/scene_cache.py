"""On-disk cache of scene geometry read from stages, keyed by the layers' contents.

Reading and triangulating a large stage is the slow part of a generation;
repeated calls on the same stage (same layers, same mtimes and sizes, same time
code) load the triangles from an ``.npz`` instead. The cache folder is
``$PETS_USD_CACHE_DIR/scenes`` or ``~/.cache/pets-usd/scenes``.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np
from pxr import Usd

from pets_usd.core.io import atomic_path
from pets_usd.usd.scene import SceneMesh, read_scene_geometry

_VERSION = "1"


def cache_dir() -> Path:
    base = os.environ.get("PETS_USD_CACHE_DIR")
    return (Path(base) if base else Path.home() / ".cache" / "pets-usd") / "scenes"


def stage_key(stage: Usd.Stage, time, exclude: tuple[str, ...]) -> str:
    """A digest of every layer the stage uses (path, size, mtime), the time code and exclusions."""
    h = hashlib.sha256(_VERSION.encode())
    layers = [(layer.ExportToString() if layer.anonymous else layer.identifier, layer) for layer in stage.GetUsedLayers()]
    for name, layer in sorted(layers, key=lambda x: x[0]):
        real = layer.realPath
        h.update(name.encode())
        if real and os.path.exists(real):
            st = os.stat(real)
            h.update(f"{st.st_size}:{st.st_mtime_ns}".encode())
        elif not layer.anonymous:
            h.update(layer.ExportToString().encode())
    h.update(repr((time, tuple(exclude))).encode())
    return h.hexdigest()[:32]


def cached_scene_geometry(stage: Usd.Stage, time=None, exclude: tuple[str, ...] = (), use_cache: bool = True
                          ) -> tuple[SceneMesh, bool]:
    """Scene geometry of ``stage`` and whether it came from the cache."""
    if not use_cache:
        return read_scene_geometry(stage, time=time, exclude=exclude), False
    path = cache_dir() / f"{stage_key(stage, time, exclude)}.npz"
    if path.exists():
        try:
            with np.load(path, allow_pickle=False) as data:
                return SceneMesh(data["points"], data["faces"]), True
        except (OSError, ValueError, KeyError):
            pass  # a damaged cache entry is rebuilt below
    scene = read_scene_geometry(stage, time=time, exclude=exclude)
    try:
        with atomic_path(path, force=True) as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, points=scene.points, faces=scene.faces)
    except OSError:
        pass  # a read-only cache folder only costs speed
    return scene, False
