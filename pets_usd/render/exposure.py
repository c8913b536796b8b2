"""Exposure from the lit frame: the log-average luminance (the scene's key) is brought to middle grey.

Used for stages without lights, where the renderer placed the rig itself and so
chose its brightness; a stage's own UsdLux lights keep the user's exposure.
"""

from __future__ import annotations

import numpy as np

#: the display value the key is brought to (linear; 0.18 is photographic middle grey)
MIDDLE_GREY = 0.18
#: the most the automatic exposure moves, in stops either way
MAX_STOPS = 6.0
#: luminance floor inside the logarithm (black pixels would otherwise weigh without end)
_EPS = 1e-4


def luminance(linear: np.ndarray) -> np.ndarray:
    """Rec.709 luminance [H, W] of linear RGB(A) [H, W, C]."""
    rgb = np.asarray(linear, np.float64)[..., :3]
    return rgb @ np.array([0.2126, 0.7152, 0.0722])


def key_exposure(linear: np.ndarray) -> float:
    """Stops that bring the frame's log-average luminance to :data:`MIDDLE_GREY`, within +-:data:`MAX_STOPS`.

    Example:
        >>> round(key_exposure(np.full((4, 4, 3), 0.045)), 2)
        2.0
    """
    y = np.nan_to_num(luminance(linear), nan=0.0, posinf=0.0, neginf=0.0)
    key = float(np.exp(np.mean(np.log(_EPS + np.clip(y, 0.0, None)))))
    return float(np.clip(np.log2(MIDDLE_GREY / max(key, _EPS)), -MAX_STOPS, MAX_STOPS))
