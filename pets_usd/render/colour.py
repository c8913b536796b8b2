"""Scene-linear to display-referred conversion (colour-science).

The renderer works in linear Rec.709/sRGB primaries. With ``working_space
="acescg"`` the render's RGB is read as ACEScg (for scenes authored in ACEScg)
and converted to sRGB primaries (Bradford adaptation) before encoding.
"""

from __future__ import annotations

import numpy as np

WORKING_SPACES = ("srgb", "acescg")
_OIIO_NAMES = {"srgb": "lin_rec709", "acescg": "ACEScg"}


def oiio_colour_space(working_space: str) -> str:
    """The OpenImageIO colour-space name for a working space (EXR metadata)."""
    return _OIIO_NAMES[_check(working_space)]


def _check(working_space: str) -> str:
    if working_space not in WORKING_SPACES:
        raise ValueError(f"unknown working space {working_space!r} (choose from {', '.join(WORKING_SPACES)})")
    return working_space


def to_display(linear: np.ndarray, working_space: str = "srgb", exposure: float = 0.0) -> np.ndarray:
    """Encode linear RGB [H, W, 3] as display sRGB in [0, 1] (float32).

    Example:
        >>> float(to_display(np.full((1, 1, 3), 0.5))[0, 0, 0]).__round__(4)
        0.7354
    """
    import colour

    rgb = np.asarray(linear, dtype=np.float64)[..., :3] * (2.0 ** exposure)
    if _check(working_space) == "acescg":
        rgb = colour.RGB_to_RGB(rgb, "ACEScg", "sRGB", chromatic_adaptation_transform="Bradford")
    rgb = np.clip(np.nan_to_num(rgb, nan=0.0, posinf=1.0, neginf=0.0), 0.0, 1.0)
    return np.asarray(colour.cctf_encoding(rgb, function="sRGB"), dtype=np.float32)


def to_display8(linear: np.ndarray, working_space: str = "srgb", exposure: float = 0.0) -> np.ndarray:
    """:func:`to_display` quantised to uint8 [H, W, 3] (round to nearest)."""
    return np.round(to_display(linear, working_space, exposure) * 255.0).astype(np.uint8)


def srgb_decode(encoded: np.ndarray) -> np.ndarray:
    """sRGB-encoded values in [0, 1] -> linear (for 8-bit colour textures)."""
    import colour

    return np.asarray(colour.cctf_decoding(np.clip(encoded, 0.0, 1.0), function="sRGB"), dtype=np.float32)
