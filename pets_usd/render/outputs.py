"""Image and movie files: EXR, PNG, animated GIF, MP4 and contact sheets.

Every file is written through :func:`pets_usd.core.io.atomic_path`, so a failed or
interrupted render never leaves a half-written file and a user's file is never
replaced without ``force``.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import sys
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from pets_usd.core.errors import PetsError
from pets_usd.core.io import atomic_path

FORMATS = ("exr", "png", "gif", "mp4")


def parse_formats(text: str | Iterable[str]) -> tuple[str, ...]:
    """``"exr,png"`` -> ``("exr", "png")``; unknown names raise ValueError.

    Example:
        >>> parse_formats("png, mp4")
        ('png', 'mp4')
    """
    items = [t.strip().lower() for t in (text.split(",") if isinstance(text, str) else text) if t.strip()]
    bad = [t for t in items if t not in FORMATS]
    if bad or not items:
        raise ValueError(f"unknown output format {', '.join(bad) or '(none)'} (choose from {', '.join(FORMATS)})")
    return tuple(dict.fromkeys(items))


def _oiio():
    import OpenImageIO as oiio

    return oiio


def release_openimageio_references() -> list[str]:
    """Drop the OpenImageIO objects other modules hold as globals; returns ``"module.name"`` of each.

    Why: colour-science's ``colour.io.image`` imports OpenImageIO whenever it is installed and
    keeps its ``ImageSpec`` class (and ``BASETYPE`` members) as module globals. When torch is
    also loaded, Python's interpreter teardown clears that module only after OpenImageIO's
    nanobind extension has been finalised, so nanobind finds the ``ImageSpec``/``TypeDesc``
    types (and the ``TypeDesc`` defaults of their methods) still alive and prints about 20
    "leaked instance/type/function" lines. Run at exit (registered when this module is
    imported), before the teardown, this lets them die with OpenImageIO itself.
    """
    released = []
    for name, module in list(sys.modules.items()):
        if module is None or name.split(".")[0] == "OpenImageIO":
            continue
        try:
            namespace = vars(module)
        except TypeError:
            continue
        for key, value in list(namespace.items()):
            kind = type(value)  # not isinstance(): that reads __class__, which some lazy objects warn on
            owner = value if issubclass(kind, type) else kind
            if str(getattr(owner, "__module__", "")).split(".")[0] == "OpenImageIO":
                namespace.pop(key, None)
                released.append(f"{name}.{key}")
    return released


atexit.register(release_openimageio_references)


def write_exr(path: str | os.PathLike, linear: np.ndarray, metadata: Mapping[str, object], force: bool = False) -> Path:
    """Write a linear half-float EXR [H, W, C] (C = 3 or 4) with string/float/int metadata.

    Example:
        >>> import tempfile, pathlib
        >>> p = write_exr(pathlib.Path(tempfile.mkdtemp()) / "a.exr", np.zeros((2, 3, 4), np.float32), {"k": "v"})
        >>> read_exr_metadata(p)["k"]
        'v'
    """
    oiio = _oiio()
    img = np.ascontiguousarray(linear, dtype=np.float32)
    h, w, c = img.shape
    spec = oiio.ImageSpec(w, h, c, oiio.HALF)
    spec.channelnames = ("R", "G", "B", "A")[:c]
    if c == 4:
        spec.alpha_channel = 3
    spec.attribute("compression", "zip")
    for key, value in metadata.items():
        if isinstance(value, tuple) and len(value) == 16:
            spec.attribute(key, "matrix", value)
        else:
            spec.attribute(key, value if isinstance(value, (int, float)) else str(value))
    return _write_image(path, img, spec, "EXR", force)


def read_exr_metadata(path: str | os.PathLike) -> dict[str, object]:
    """The extra attributes of an image file as a dict."""
    oiio = _oiio()
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise PetsError(f"{path}: cannot read ({oiio.geterror()})")
    try:
        return {a.name: a.value for a in inp.spec().extra_attribs}
    finally:
        inp.close()


def read_image(path: str | os.PathLike) -> np.ndarray:
    """Read any OpenImageIO format as float32 [H, W, C] (integer formats scaled to [0, 1])."""
    oiio = _oiio()
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise PetsError(f"{path}: cannot read image ({oiio.geterror()})")
    try:
        data = inp.read_image(0, 0, 0, inp.spec().nchannels, oiio.FLOAT)
    finally:
        inp.close()
    if data is None:
        raise PetsError(f"{path}: cannot decode image")
    arr = np.asarray(data, dtype=np.float32)
    return arr if arr.ndim == 3 else arr[..., None]


def write_png(path: str | os.PathLike, display8: np.ndarray, force: bool = False) -> Path:
    """Write a display-referred uint8 image [H, W, 3 or 4] as PNG."""
    oiio = _oiio()
    img = np.ascontiguousarray(display8, dtype=np.uint8)
    h, w = img.shape[:2]
    c = 1 if img.ndim == 2 else img.shape[2]
    spec = oiio.ImageSpec(w, h, c, oiio.UINT8)
    spec.attribute("oiio:ColorSpace", "srgb_rec709_scene")
    return _write_image(path, img, spec, "PNG", force)


def _write_image(path: str | os.PathLike, img: np.ndarray, spec, kind: str, force: bool) -> Path:
    """Write one image with OpenImageIO through a temporary file (renamed when complete)."""
    oiio = _oiio()
    with atomic_path(path, force) as tmp:
        out = oiio.ImageOutput.create(str(tmp))
        if out is None or not out.open(str(tmp), spec):
            raise PetsError(f"{path}: OpenImageIO cannot write {kind} ({oiio.geterror()})")
        ok = out.write_image(img)
        out.close()
        if not ok:
            raise PetsError(f"{path}: OpenImageIO failed writing {kind}")
    return Path(path)


class GifWriter(contextlib.AbstractContextManager):
    """Animated GIF through OpenImageIO, one frame at a time.

    Example:
        >>> import tempfile, pathlib
        >>> p = pathlib.Path(tempfile.mkdtemp()) / "a.gif"
        >>> with GifWriter(p, fps=12) as g:
        ...     for i in range(3):
        ...         g.append(np.full((4, 6, 3), 80 * i, np.uint8))
        >>> count_gif_frames(p)
        3
    """

    def __init__(self, path: str | os.PathLike, fps: float, force: bool = False):
        self.path = Path(path)
        self.fps = fps
        self._ctx = atomic_path(self.path, force)
        self._tmp: Path | None = None
        self._out = None
        self._spec = None
        self.frames = 0

    def __enter__(self) -> "GifWriter":
        self._tmp = self._ctx.__enter__()
        return self

    def append(self, display8: np.ndarray) -> None:
        oiio = _oiio()
        img = np.ascontiguousarray(display8[..., :3], dtype=np.uint8)
        if self._out is None:
            h, w = img.shape[:2]
            self._spec = oiio.ImageSpec(w, h, 3, oiio.UINT8)
            fps = max(1, int(round(self.fps)))
            self._spec.attribute("FramesPerSecond", "rational", (fps, 1))
            self._spec.attribute("oiio:LoopCount", 0)
            self._out = oiio.ImageOutput.create(str(self._tmp))
            if self._out is None or not self._out.open(str(self._tmp), self._spec, "create"):
                raise PetsError(f"{self.path}: OpenImageIO cannot write GIF ({oiio.geterror()})")
        elif not self._out.open(str(self._tmp), self._spec, "appendsubimage"):
            raise PetsError(f"{self.path}: OpenImageIO cannot append a GIF frame")
        if not self._out.write_image(img):
            raise PetsError(f"{self.path}: OpenImageIO failed writing a GIF frame")
        self.frames += 1

    def __exit__(self, *exc) -> bool | None:
        if self._out is not None:
            self._out.close()
        return self._ctx.__exit__(*exc)


def count_gif_frames(path: str | os.PathLike) -> int:
    """Number of frames (subimages) of a GIF."""
    oiio = _oiio()
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise PetsError(f"{path}: cannot read GIF ({oiio.geterror()})")
    n = 0
    while inp.seek_subimage(n, 0):
        n += 1
    inp.close()
    return n


class Mp4Writer(contextlib.AbstractContextManager):
    """H.264 MP4 (yuv420p, so any player opens it) through imageio-ffmpeg's bundled ffmpeg.

    Odd widths/heights are padded by one edge pixel (H.264 4:2:0 needs even sizes).
    """

    def __init__(self, path: str | os.PathLike, fps: float, force: bool = False, crf: int = 18):
        self.path = Path(path)
        self.fps = fps
        self.crf = crf
        self._ctx = atomic_path(self.path, force)
        self._tmp: Path | None = None
        self._gen = None
        self.frames = 0

    def __enter__(self) -> "Mp4Writer":
        self._tmp = self._ctx.__enter__()
        return self

    def append(self, display8: np.ndarray) -> None:
        import imageio_ffmpeg

        img = np.asarray(display8[..., :3], dtype=np.uint8)
        h, w = img.shape[:2]
        img = np.pad(img, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")
        if self._gen is None:
            self._gen = imageio_ffmpeg.write_frames(
                str(self._tmp),
                (img.shape[1], img.shape[0]),
                fps=float(self.fps),
                codec="libx264",
                pix_fmt_out="yuv420p",
                macro_block_size=1,
                ffmpeg_log_level="error",
                output_params=["-crf", str(self.crf), "-movflags", "+faststart"],
            )
            self._gen.send(None)
        self._gen.send(np.ascontiguousarray(img))
        self.frames += 1

    def __exit__(self, *exc) -> bool | None:
        if self._gen is not None:
            self._gen.close()
        return self._ctx.__exit__(*exc)


def count_mp4_frames(path: str | os.PathLike) -> int:
    """Number of decoded video frames in a movie (ffmpeg)."""
    import imageio_ffmpeg

    return int(imageio_ffmpeg.count_frames_and_secs(str(path))[0])


# A 3x5 bitmap font for frame numbers, so contact sheets need no font files.
_DIGITS = {
    "0": "111101101101111", "1": "010110010010111", "2": "111001111100111", "3": "111001111001111",
    "4": "101101111001001", "5": "111100111001111", "6": "111100111101111", "7": "111001001001001",
    "8": "111101111101111", "9": "111101111001111", "-": "000000111000000", ".": "000000000000010",
}


def draw_label(img: np.ndarray, text: str, scale: int = 2, margin: int = 2) -> np.ndarray:
    """Stamp ``text`` (digits, ``-``, ``.``) in white on a dark box at the top-left of uint8 [H, W, 3]."""
    out = img.copy()
    glyphs = [np.array([int(b) for b in _DIGITS[ch]], bool).reshape(5, 3) for ch in text if ch in _DIGITS]
    if not glyphs:
        return out
    cw, ch_ = 4 * scale, 5 * scale
    box_w = min(out.shape[1], margin * 2 + cw * len(glyphs))
    box_h = min(out.shape[0], margin * 2 + ch_)
    out[:box_h, :box_w] = (out[:box_h, :box_w] * 0.3).astype(np.uint8)
    for i, g in enumerate(glyphs):
        big = np.kron(g, np.ones((scale, scale), bool))
        y0, x0 = margin, margin + i * cw
        region = out[y0 : y0 + big.shape[0], x0 : x0 + big.shape[1]]
        region[big[: region.shape[0], : region.shape[1]]] = 255
    return out


def contact_sheet_indices(num_frames: int, count: int) -> list[int]:
    """``count`` evenly spaced frame indices in [0, num_frames), first and last included.

    Example:
        >>> contact_sheet_indices(90, 4)
        [0, 30, 59, 89]
    """
    count = max(1, min(count, num_frames))
    if count == 1:
        return [0]
    return sorted({int(round(i * (num_frames - 1) / (count - 1))) for i in range(count)})


def contact_sheet(frames: list[np.ndarray], labels: list[str], columns: int | None = None, gap: int = 2) -> np.ndarray:
    """Tile uint8 frames [H, W, 3] in a grid, each stamped with its label (its frame number)."""
    if not frames:
        raise ValueError("contact sheet needs at least one frame")
    n = len(frames)
    columns = columns or int(np.ceil(np.sqrt(n)))
    rows = int(np.ceil(n / columns))
    h, w = frames[0].shape[:2]
    scale = max(1, min(4, h // 40))
    sheet = np.full((rows * h + (rows + 1) * gap, columns * w + (columns + 1) * gap, 3), 32, np.uint8)
    for i, (img, label) in enumerate(zip(frames, labels)):
        r, c = divmod(i, columns)
        y, x = gap + r * (h + gap), gap + c * (w + gap)
        sheet[y : y + h, x : x + w] = draw_label(img[..., :3], label, scale=scale)
    return sheet
