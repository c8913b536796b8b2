"""Atomic file output: write beside the target, then rename over it.

A killed process leaves either the previous file or the new one, never a
partial file; a user's file is never replaced unless ``force`` is given.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Iterable, Iterator

from pets_usd.core.errors import OutputExistsError


def check_writable(path: str | os.PathLike, force: bool) -> Path:
    """Refuse to overwrite ``path`` unless ``force``; return it as a Path."""
    path = Path(path)
    if path.exists() and not force:
        raise OutputExistsError(path)
    return path


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, force: bool = False) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it onto ``path``.

    The temporary name keeps the target's suffix so format-sniffing writers
    (USD, OpenImageIO) pick the right format. On any exception the temporary
    file is removed and the target is untouched.

    Example:
        >>> import tempfile, pathlib
        >>> d = pathlib.Path(tempfile.mkdtemp())
        >>> with atomic_path(d / "a.txt") as tmp:
        ...     _ = tmp.write_text("hello")
        >>> (d / "a.txt").read_text()
        'hello'
    """
    target = check_writable(path, force)
    target.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(target)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.stem}.{os.getpid()}.", suffix=f".tmp{target.suffix}", dir=target.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    tmp.unlink()
    try:
        yield tmp
        if not tmp.exists():
            raise FileNotFoundError(f"{target}: writer produced no file")
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; outputs get the usual file mode
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_temporaries(target: Path) -> list[Path]:
    """Delete temporaries of ``target`` left by writers that were killed (their pid is gone)."""
    removed = []
    for tmp in target.parent.glob(f".{target.stem}.*.tmp{target.suffix}"):
        parts = tmp.name[len(target.stem) + 2:].split(".")
        if parts and parts[0].isdigit() and not _pid_alive(int(parts[0])):
            try:
                tmp.unlink()
                removed.append(tmp)
            except OSError:
                pass
    return removed


def atomic_write_bytes(path: str | os.PathLike, data: bytes, force: bool = False) -> Path:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path, force) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def atomic_write_text(path: str | os.PathLike, text: str, force: bool = False) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"), force)


@contextlib.contextmanager
def rollback_on_error(folders: Iterable[str | os.PathLike] = ()) -> Iterator[list[Path]]:
    """Remove a writer's finished outputs when a later step fails: all outputs or none.

    Yields a list; append each file as soon as it is written. When the block raises
    (any exception, a Ctrl-C too) every listed file is deleted, then each of ``folders``
    that is left empty, and the exception propagates. On success nothing is touched.

    Example:
        >>> import tempfile, pathlib
        >>> d = pathlib.Path(tempfile.mkdtemp())
        >>> try:
        ...     with rollback_on_error([d / "tex"]) as written:
        ...         (d / "tex").mkdir()
        ...         written.append(atomic_write_text(d / "tex" / "a.png", "png"))
        ...         written.append(atomic_write_text(d / "b.usda", "#usda 1.0"))
        ...         raise OSError("disk full")
        ... except OSError:
        ...     pass
        >>> sorted(p.name for p in d.iterdir())
        []
    """
    written: list[Path] = []
    try:
        yield written
    except BaseException:
        for path in reversed(written):
            Path(path).unlink(missing_ok=True)
        for folder in folders:
            folder = Path(folder)
            if folder.is_dir() and not any(folder.iterdir()):
                folder.rmdir()
        raise


__all__ = ["atomic_path", "atomic_write_bytes", "atomic_write_text", "check_writable", "remove_stale_temporaries",
           "rollback_on_error"]
