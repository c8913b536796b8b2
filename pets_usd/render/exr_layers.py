"""Multi-part EXR: the raw beauty as the first part (with the metadata), each AOV as a part of its own.

Readers that take the first part (OpenImageIO's default subimage, most viewers) see
the beauty RGBA; compositing tools list ``albedo`` and ``normal`` as further parts.
Written through :func:`pets_usd.core.io.atomic_path` like every other output.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Mapping

import numpy as np

from pets_usd.core.errors import PetsError
from pets_usd.core.io import atomic_path

#: channel names of the parts after the beauty
PART_CHANNELS = {"albedo": ("R", "G", "B"), "normal": ("X", "Y", "Z")}


def _spec(oiio, img: np.ndarray, name: str, channels: tuple[str, ...]):
    h, w, c = img.shape
    spec = oiio.ImageSpec(w, h, c, oiio.HALF)
    spec.channelnames = channels[:c]
    if channels[:4] == ("R", "G", "B", "A") and c == 4:
        spec.alpha_channel = 3
    spec.attribute("compression", "zip")
    spec.attribute("oiio:subimagename", name)
    return spec


def write_exr_layers(path: str | os.PathLike, beauty: np.ndarray, layers: Mapping[str, np.ndarray],
                     metadata: Mapping[str, object], force: bool = False) -> Path:
    """Write ``beauty`` [H, W, 4] (part ``beauty``) and ``layers`` ({name: [H, W, 3]}) as one half-float EXR.

    Example:
        >>> import tempfile, pathlib
        >>> p = pathlib.Path(tempfile.mkdtemp()) / "a.exr"
        >>> _ = write_exr_layers(p, np.zeros((2, 3, 4), np.float32), {"albedo": np.ones((2, 3, 3), np.float32)}, {"k": "v"})
        >>> [name for name, _ in read_exr_layers(p)]
        ['beauty', 'albedo']
    """
    import OpenImageIO as oiio

    images = [("beauty", np.ascontiguousarray(beauty, np.float32), ("R", "G", "B", "A"))]
    images += [(k, np.ascontiguousarray(v, np.float32), PART_CHANNELS.get(k, ("R", "G", "B"))) for k, v in layers.items()]
    specs = [_spec(oiio, img, name, ch) for name, img, ch in images]
    for key, value in metadata.items():
        if isinstance(value, tuple) and len(value) == 16:
            specs[0].attribute(key, "matrix", value)
        else:
            specs[0].attribute(key, value if isinstance(value, (int, float)) else str(value))
    with atomic_path(path, force) as tmp:
        out = oiio.ImageOutput.create(str(tmp))
        if out is None or not out.supports("multiimage") or not out.open(str(tmp), specs):
            raise PetsError(f"{path}: OpenImageIO cannot write a multi-part EXR ({oiio.geterror()})")
        ok = out.write_image(images[0][1])
        for spec, (_, img, _) in zip(specs[1:], images[1:]):
            ok = ok and out.open(str(tmp), spec, "appendsubimage") and out.write_image(img)
        out.close()
        if not ok:
            raise PetsError(f"{path}: OpenImageIO failed writing the EXR parts")
    return Path(path)


def read_exr_layers(path: str | os.PathLike) -> list[tuple[str, np.ndarray]]:
    """Every part of an EXR as ``(name, float32 [H, W, C])``, in file order."""
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise PetsError(f"{path}: cannot read EXR ({oiio.geterror()})")
    out = []
    try:
        i = 0
        while inp.seek_subimage(i, 0):
            spec = inp.spec()
            name = spec.getattribute("oiio:subimagename") or f"part{i}"
            data = inp.read_image(i, 0, 0, spec.nchannels, oiio.FLOAT)
            out.append((str(name), np.asarray(data, np.float32).reshape(spec.height, spec.width, spec.nchannels)))
            i += 1
    finally:
        inp.close()
    return out
