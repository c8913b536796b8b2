"""Axis conventions of the sources the importers read, and their conversion to canonical.

The one implementation of the axis maths: :class:`pets_usd.usd.stage.StageFrame` builds
its stage <-> canonical matrices from :func:`up_axis_matrix` and :func:`rigid_scale_translation`.

Canonical (the project's maths, :data:`pets_usd.usd.stage.CANONICAL`): Y-up, metres,
the animal facing +Z, its left = +X. That is also OpenGL's camera-free "object"
convention Lab4D uses for its rest shapes (+y up, head +z, left +x).

OpenCV cameras (Lab4D's ``field2cam``): x right, y down, z forward. OpenCV and
OpenGL/USD camera axes differ by a half-turn about X, ``diag(1, -1, -1)``, which is
its own inverse.

Example:
    >>> import numpy as np
    >>> (CV_TO_GL[:3, :3] @ [0.0, 1.0, 0.0]).tolist()   # OpenCV "down" is GL "-up"
    [0.0, -1.0, 0.0]
"""

from __future__ import annotations

import numpy as np

from pets_usd.core.config import UpAxis, Units, check_choice, choices

#: [4, 4] OpenCV <-> OpenGL/USD axes (y and z negated). Its own inverse.
CV_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])

#: [4, 4] Z-up -> Y-up rotation (-90 degrees about X): +Z becomes +Y, +Y becomes -Z.
Z_UP_TO_Y_UP = np.array([[1.0, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]])

#: Metres per unit, for each :data:`pets_usd.core.config.Units` name (in that order).
UNIT_SCALES: dict[Units, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048}


def cv_points_to_gl(points: np.ndarray) -> np.ndarray:
    """Points [..., 3] in OpenCV axes -> OpenGL/USD axes (negate y and z)."""
    out = np.array(points, dtype=np.float64, copy=True)
    out[..., 1:] *= -1.0
    return out


def cv_rigid_to_gl(pose: np.ndarray) -> np.ndarray:
    """Re-express rigid transforms [..., 4, 4] between OpenCV frames in GL axes (both sides)."""
    return CV_TO_GL @ np.asarray(pose, dtype=np.float64) @ CV_TO_GL


def up_axis_matrix(up: UpAxis) -> np.ndarray:
    """[4, 4] rotation taking a source whose up is ``up`` ("y", "z", "-y", "-z") to Y-up.

    ``-y`` is a half-turn about X (y and z negated: OpenCV-style object spaces).

    Example:
        >>> (up_axis_matrix("z")[:3, :3] @ [0, 0, 1.0]).tolist()
        [0.0, 1.0, 0.0]
        >>> (up_axis_matrix("-y")[:3, :3] @ [0, -1.0, 0]).tolist()
        [0.0, 1.0, 0.0]
    """
    up = up.lower().lstrip("+")
    check_choice("up", up, UpAxis)
    if up == "y":
        return np.eye(4)
    if up == "z":
        return Z_UP_TO_Y_UP.copy()
    if up == "-y":
        return CV_TO_GL.copy()
    return CV_TO_GL @ Z_UP_TO_Y_UP


def unit_scale(units: Units) -> float:
    """Metres per source unit for a unit name (m, cm, mm, in, ft).

    Example:
        >>> unit_scale("cm"), tuple(UNIT_SCALES) == choices(Units)
        (0.01, True)
    """
    units = units.lower()
    check_choice("units", units, Units)
    return UNIT_SCALES[units]


def rigid_scale_translation(pose: np.ndarray, scale: float) -> np.ndarray:
    """Copy of rigid transforms [..., 4, 4] with translations multiplied by ``scale``."""
    out = np.array(pose, dtype=np.float64, copy=True)
    out[..., :3, 3] *= scale
    return out


def is_rigid(pose: np.ndarray, tol: float = 1e-4) -> np.ndarray:
    """Whether each [..., 4, 4] is finite, has orthonormal R with det +1, and bottom row 0 0 0 1."""
    pose = np.asarray(pose, dtype=np.float64)
    finite = np.isfinite(pose).all(axis=(-1, -2))
    r = np.nan_to_num(pose[..., :3, :3])
    ortho = np.abs(r @ np.swapaxes(r, -1, -2) - np.eye(3)).max(axis=(-1, -2)) < tol
    det = np.abs(np.linalg.det(r) - 1.0) < tol
    bottom = np.abs(np.nan_to_num(pose[..., 3, :]) - [0, 0, 0, 1]).max(axis=-1) < tol
    return finite & ortho & det & bottom
