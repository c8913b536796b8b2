"""Caches of scene geometry read from stages, and of what is derived from it, keyed by the layers' contents.

Reading and triangulating a large stage is the slow part of a generation;
repeated calls on the same stage (same layers, same mtimes and sizes, same time
code) load the triangles from an ``.npz`` instead. The cache folder is
``$PETS_USD_CACHE_DIR/scenes`` or ``~/.cache/pets-usd/scenes``.

Two more levels sit on top of it:

- in this process, the last few scenes read stay in memory (:func:`cached_scene_geometry` returns
  the same :class:`~pets_usd.usd.scene.SceneMesh` object for an unchanged stage), and whatever is
  derived from a scene alone (ray structures, outward normals, sampling tables) is kept with that
  object (:func:`scene_memo`), so a second generation on the same stage builds none of it again;
- on disk, arrays derived from a scene read through the cache are stored beside its geometry
  under the same key (:func:`derived_arrays`), so a new process reuses them too.

A stage whose layers change (a saved edit, or unsaved edits of a layer open in this process) gets a
new key: its geometry, and everything derived from it, is read and built again.
"""

from __future__ import annotations

import hashlib
import os
import weakref
from collections import OrderedDict
from pathlib import Path
from typing import Callable

import numpy as np
from pxr import Usd

from pets_usd.core.io import atomic_path
from pets_usd.usd.scene import SceneMesh, read_scene_geometry

_VERSION = "1"
#: Scenes kept in memory by :func:`cached_scene_geometry` (most recently used last).
MEMORY_SCENES = 2
_MEMORY: OrderedDict[str, SceneMesh] = OrderedDict()
_KEY = "stage_key"
_MEMOS: dict[int, dict] = {}  # id(scene) -> what is derived from it, dropped with the scene


def cache_dir() -> Path:
    base = os.environ.get("PETS_USD_CACHE_DIR")
    return (Path(base) if base else Path.home() / ".cache" / "pets-usd") / "scenes"


def stage_key(stage: Usd.Stage, time, exclude: tuple[str, ...]) -> str:
    """A digest of every layer the stage uses (path, size, mtime; the text of an anonymous or
    unsaved, edited layer), the time code and exclusions."""
    h = hashlib.sha256(_VERSION.encode())
    layers = [(layer.ExportToString() if layer.anonymous else layer.identifier, layer) for layer in stage.GetUsedLayers()]
    for name, layer in sorted(layers, key=lambda x: x[0]):
        real = layer.realPath
        h.update(name.encode())
        if real and os.path.exists(real):
            st = os.stat(real)
            h.update(f"{st.st_size}:{st.st_mtime_ns}".encode())
            if layer.dirty:  # edited in this process and not saved: the file is not what the stage shows
                h.update(layer.ExportToString().encode())
        elif not layer.anonymous:
            h.update(layer.ExportToString().encode())
    h.update(repr((time, tuple(exclude))).encode())
    return h.hexdigest()[:32]


def scene_memo(scene: SceneMesh) -> dict:
    """This process's store of what is derived from ``scene`` alone (it lives as long as the object).

    Builders put their results under their own names, e.g. ``scene_memo(scene).get("ray")``; the
    scene's points and faces must not be changed in place after anything is derived from them.
    A value kept here must not hold the scene itself (hold a ``weakref``): the memo ends with the
    scene, and a value that keeps the scene alive keeps both for the life of the process.
    """
    key = id(scene)
    memo = _MEMOS.get(key)
    if memo is None:  # kept beside the object, not in it: a pickled or copied scene carries none of it
        memo = _MEMOS[key] = {}
        weakref.finalize(scene, _MEMOS.pop, key, None)
    return memo


def scene_cache_key(scene: SceneMesh) -> str | None:
    """The :func:`stage_key` of a scene returned by :func:`cached_scene_geometry` (None for any other)."""
    return scene_memo(scene).get(_KEY)


def derived_arrays(scene: SceneMesh, name: str, build: Callable[[SceneMesh], dict]) -> dict:
    """Arrays ``build(scene)`` derives from ``scene`` alone, memoised with the scene object and, for a
    scene read through :func:`cached_scene_geometry`, stored on disk beside its geometry.

    ``name`` names the derivation and its version (e.g. ``"outward-1"``): change it when ``build``
    changes what it returns. A damaged or unreadable entry is rebuilt; a read-only cache folder only
    costs speed.
    """
    memo = scene_memo(scene)
    slot = f"arrays:{name}"
    if slot in memo:
        return memo[slot]
    key = memo.get(_KEY)
    path = cache_dir() / f"{key}.{name}.npz" if key else None
    arrays = None
    if path is not None and path.exists():
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
        except (OSError, ValueError, KeyError):
            arrays = None  # a damaged entry is rebuilt below
    if arrays is None:
        arrays = {k: np.asarray(v) for k, v in build(scene).items()}
        if path is not None:
            try:
                with atomic_path(path, force=True) as tmp:
                    with open(tmp, "wb") as fh:
                        np.savez(fh, **arrays)
            except OSError:
                pass
    memo[slot] = arrays
    return arrays


def cached_scene_geometry(stage: Usd.Stage, time=None, exclude: tuple[str, ...] = (), use_cache: bool = True
                          ) -> tuple[SceneMesh, bool]:
    """Scene geometry of ``stage`` and whether it came from a cache (this process's or the disk's).

    With ``use_cache`` an unchanged stage gives the same :class:`SceneMesh` object as the last call
    in this process while its cache entry exists (so what was derived from it is reused, see
    :func:`scene_memo`); its arrays are read-only. Without ``use_cache`` the stage is read again and
    nothing is cached.
    """
    if not use_cache:
        return read_scene_geometry(stage, time=time, exclude=exclude), False
    key = stage_key(stage, time, exclude)
    path = cache_dir() / f"{key}.npz"
    if key in _MEMORY and path.exists():  # an emptied cache folder empties this one too
        _MEMORY.move_to_end(key)
        return _MEMORY[key], True
    scene, hit = None, False
    if path.exists():
        try:
            with np.load(path, allow_pickle=False) as data:
                scene, hit = SceneMesh(data["points"], data["faces"]), True
        except (OSError, ValueError, KeyError):
            pass  # a damaged cache entry is rebuilt below
    if scene is None:
        scene = read_scene_geometry(stage, time=time, exclude=exclude)
        try:
            with atomic_path(path, force=True) as tmp:
                with open(tmp, "wb") as fh:
                    np.savez(fh, points=scene.points, faces=scene.faces)
        except OSError:
            pass  # a read-only cache folder only costs speed
    for arr in (scene.points, scene.faces):
        arr.setflags(write=False)  # shared by every later call in this process
    scene_memo(scene)[_KEY] = key
    _MEMORY[key] = scene
    while len(_MEMORY) > MEMORY_SCENES:
        _MEMORY.popitem(last=False)
    return scene, hit


def clear_memory() -> None:
    """Forget the scenes kept in this process (the disk cache stays)."""
    _MEMORY.clear()
