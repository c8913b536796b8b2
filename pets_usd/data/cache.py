"""On-disk cache of what the dataset reads from USD shots: motions and scene triangles.

Entries are safetensors files (never pickles) named by a digest of the source layers'
paths, sizes and modification times, so an edited shot or scene is read again.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np

from pets_usd.core.io import atomic_path

VERSION = "1"


def file_key(*paths: str | os.PathLike, extra: str = "") -> str:
    """Digest of files' resolved paths, sizes and mtimes (and ``extra``)."""
    h = hashlib.sha256(VERSION.encode())
    for p in paths:
        p = Path(p).resolve()
        h.update(str(p).encode())
        if p.exists():
            st = p.stat()
            h.update(f"{st.st_size}:{st.st_mtime_ns}".encode())
    h.update(extra.encode())
    return h.hexdigest()[:32]


class ArrayCache:
    """A folder of ``<kind>-<key>.safetensors`` entries (numpy arrays + a small JSON metadata dict).

    Example:
        >>> import tempfile
        >>> c = ArrayCache(tempfile.mkdtemp())
        >>> c.put("clip", "k", {"x": np.arange(3.0)}, {"a": 1})
        >>> arrays, meta = c.get("clip", "k")
        >>> arrays["x"].tolist(), meta
        ([0.0, 1.0, 2.0], {'a': 1})
    """

    def __init__(self, folder: str | os.PathLike | None):
        self.folder = Path(folder) if folder is not None else None

    def _path(self, kind: str, key: str) -> Path:
        return self.folder / f"{kind}-{key}.safetensors"

    def get(self, kind: str, key: str) -> tuple[dict[str, np.ndarray], dict] | None:
        if self.folder is None:
            return None
        path = self._path(kind, key)
        if not path.exists():
            return None
        from safetensors import safe_open

        try:
            with safe_open(str(path), framework="numpy") as fh:
                meta = json.loads((fh.metadata() or {}).get("pets", "{}"))
                arrays = {k: fh.get_tensor(k) for k in fh.keys()}
        except Exception:  # a damaged entry is simply rebuilt
            return None
        return arrays, meta

    def put(self, kind: str, key: str, arrays: dict[str, np.ndarray], meta: dict | None = None) -> None:
        if self.folder is None:
            return
        from safetensors.numpy import save_file

        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            with atomic_path(self._path(kind, key), force=True) as tmp:
                save_file({k: np.ascontiguousarray(v) for k, v in arrays.items()}, str(tmp),
                          metadata={"pets": json.dumps(meta or {})})
        except OSError:
            pass  # a read-only cache folder only costs speed
