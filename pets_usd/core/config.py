"""The named choices and the field checks every library config shares.

Configs are dataclasses whose choice fields are typed with the ``Literal`` types below and
whose ``__post_init__`` calls the checks, so a Python caller gets the same one-line
:class:`~pets_usd.core.errors.ConfigError` (naming the field) as the command line, which
builds its flags from the same types (:mod:`pets_usd.cli.arguments`). This module imports
nothing heavy: ``pets-usd --help`` reads it.

Example:
    >>> choices(Skinning)
    ('dqs', 'lbs')
    >>> check_range("resolution", 10, 24, 400)
    Traceback (most recent call last):
        ...
    pets_usd.core.errors.ConfigError: resolution 10: expected 24 to 400
"""

from __future__ import annotations

import math
from typing import Literal, get_args

from pets_usd.core.errors import ConfigError

#: A source's up axis: ``-y`` is y down (OpenCV-style object spaces), ``-z`` z down.
UpAxis = Literal["y", "z", "-y", "-z"]
#: A USD stage's up axis, as a file's axes are authored (``upAxis``).
StageUpAxis = Literal["y", "z"]
#: Unit names with a known size in metres (:data:`pets_usd.core.axes.UNIT_SCALES`).
Units = Literal["m", "cm", "mm", "in", "ft"]
#: Skinning methods: ``dqs`` = UsdSkel ``dualQuaternion``, ``lbs`` = ``classicLinear``.
Skinning = Literal["dqs", "lbs"]
#: A facing direction in a source's axes.
Direction = Literal["+x", "-x", "+y", "-y", "+z", "-z"]
#: Who plays a generated shot's jumps: the synth's ballistic jump, or the motion model.
JumpSource = Literal["ballistic", "model"]
#: Who plays a generated shot's lies: the synth's loaf (body lowered onto the surface), or the motion model.
LieSource = Literal["loaf", "model"]
#: Who plays a generated shot's sits: the synth's sit (rear lowered, body pitched up), or the motion model.
SitSource = Literal["synth", "model"]
#: Who turns a standing pet towards a goal behind it: the synth's turn in place, or the motion model.
TurnSource = Literal["synth", "model"]
#: Who walks a standing pet the last short way to its spot: the synth's short walk, or the motion model.
ApproachSource = Literal["synth", "model"]


def choices(literal) -> tuple[str, ...]:
    """The values of a ``Literal`` type, in order."""
    return tuple(get_args(literal))


def check_choice(field: str, value, literal, optional: bool = False) -> None:
    """Raise :class:`ConfigError` unless ``value`` is one of ``literal``'s values (or None when ``optional``)."""
    if optional and value is None:
        return
    options = choices(literal)
    if value not in options:
        raise ConfigError(field, repr(value), "one of " + ", ".join(options))


def _number(value) -> float | None:
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


def check_positive(field: str, value, optional: bool = False) -> None:
    """Raise :class:`ConfigError` unless ``value`` is a finite number above 0 (or None when ``optional``)."""
    if optional and value is None:
        return
    v = _number(value)
    if v is None or not (v > 0 and math.isfinite(v)):
        raise ConfigError(field, value, "a positive number")


def check_at_least(field: str, value, low: float) -> None:
    """Raise :class:`ConfigError` unless ``value`` is a number >= ``low``."""
    v = _number(value)
    if v is None or not v >= low or not math.isfinite(v):
        raise ConfigError(field, value, f"at least {low:g}")


def check_range(field: str, value, low: float, high: float, unit: str = "") -> None:
    """Raise :class:`ConfigError` unless ``low <= value <= high`` (``unit`` names the unit in the message)."""
    v = _number(value)
    if v is None or not low <= v <= high:
        raise ConfigError(field, value, f"{low:g} to {high:g}{' ' + unit if unit else ''}")


__all__ = ["Direction", "Skinning", "StageUpAxis", "UpAxis", "Units", "check_at_least", "check_choice",
           "check_positive", "check_range", "choices"]
