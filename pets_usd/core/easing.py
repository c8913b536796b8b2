"""Easing curves on [0, 1], written once for every stage that blends (numpy arrays or torch tensors).

Inputs are not clipped: callers clip to [0, 1] where their argument can leave it.
"""

from __future__ import annotations

__all__ = ["smoothstep"]


def smoothstep(x):
    """The cubic 3x^2 - 2x^3: 0 to 1 on [0, 1] with zero slope at both ends (C1 joins).

    Works on floats, numpy arrays and torch tensors alike (in their own dtype).

    Example:
        >>> import numpy as np
        >>> smoothstep(np.array([0.0, 0.25, 0.5, 1.0])).tolist()
        [0.0, 0.15625, 0.5, 1.0]
    """
    return x * x * (3 - 2 * x)
