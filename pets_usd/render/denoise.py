"""Denoising with Intel Open Image Denoise (``pyoidn``, CPU), guided by albedo and normal AOVs.

The beauty is HDR linear RGB; the albedo and shading-normal AOVs come from
Mitsuba's ``aov`` integrator at the same samples (noisy at edges, so OIDN
prefilters them: ``clean_aux=False``). Alpha is passed through unchanged.
"""

from __future__ import annotations

import warnings

import numpy as np

_warned = False


def available() -> bool:
    """Whether ``pyoidn`` imports."""
    try:
        import pyoidn  # noqa: F401
    except ImportError:
        return False
    return True


def denoise(beauty: np.ndarray, albedo: np.ndarray | None = None, normal: np.ndarray | None = None) -> np.ndarray:
    """Denoised copy of ``beauty`` [H, W, 3 or 4] (float32); the raw one when ``pyoidn`` is missing (warns once).

    Args:
        beauty: linear HDR RGB(A).
        albedo: [H, W, 3] in [0, 1] (clipped), or None.
        normal: [H, W, 3] world-space unit normals, or None (needs ``albedo``).
    """
    global _warned
    try:
        import pyoidn
    except ImportError:
        if not _warned:
            warnings.warn("pyoidn is not installed (pip install pyoidn): frames are not denoised", RuntimeWarning, stacklevel=2)
            _warned = True
        return np.asarray(beauty, np.float32)
    beauty = np.asarray(beauty, np.float32)
    rgb = np.ascontiguousarray(np.nan_to_num(np.clip(beauty[..., :3], 0.0, None), nan=0.0, posinf=0.0))
    alb = None if albedo is None else np.ascontiguousarray(np.clip(np.nan_to_num(albedo[..., :3]), 0.0, 1.0), dtype=np.float32)
    nrm = None
    if normal is not None and alb is not None:
        nrm = np.ascontiguousarray(np.clip(np.nan_to_num(normal[..., :3]), -1.0, 1.0), dtype=np.float32)
    out = pyoidn.denoise(rgb, alb, nrm, hdr=True, quality="high")
    result = beauty.copy()
    result[..., :3] = out
    return result
