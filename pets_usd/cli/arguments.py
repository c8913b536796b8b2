"""Arguments the commands share, built from the library's configs, and the one way to fail.

A flag never retypes what the library defines: its choices come from the ``Literal`` types
of :mod:`pets_usd.core.config` (``--up``, ``--units``, ``--skinning``), its default from
the config dataclass field it fills (:func:`add_config_flag`, :func:`config_default`), and
its range check from the config's ``__post_init__``. The configs raise
:class:`~pets_usd.core.errors.ConfigError` naming the field; :func:`flags_for` turns that
into a :class:`~pets_usd.core.errors.CLIError` naming the flag, and :func:`cli_error` is
how a command reports a bad flag value itself. ``cli/main.py`` prints either as one line
and exits 2.

This module imports nothing heavy (``pets-usd --help`` builds every parser).

Example:
    >>> import argparse
    >>> p = argparse.ArgumentParser()
    >>> _ = add_skinning(p)
    >>> _ = p.add_argument("--res", type=resolution, default=(320, 240))
    >>> p.parse_args(["--res", "64x48"])
    Namespace(skinning='dqs', res=(64, 48))
    >>> with flags_for({"steps_fine": "--steps"}):
    ...     raise ConfigError("steps_fine", 0, "at least 1")
    Traceback (most recent call last):
        ...
    pets_usd.core.errors.CLIError: --steps 0: expected at least 1
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
from typing import Iterator

from pets_usd.core.config import Skinning, UpAxis, Units, choices
from pets_usd.core.errors import CLIError, ConfigError


def cli_error(flag: str, value, expected: str) -> CLIError:
    """The error a command raises for a bad flag value: ``"--flag VALUE: expected ..."``."""
    return CLIError(f"{flag} {value}: expected {expected}")


def flag_name(field: str) -> str:
    """The flag a config field is given by when the names match (``body_length`` -> ``--body-length``)."""
    return "--" + field.replace("_", "-")


@contextlib.contextmanager
def flags_for(flags: dict[str, str] | None = None) -> Iterator[None]:
    """Turn a :class:`ConfigError` raised in the block into a :class:`CLIError` naming the flag.

    Args:
        flags: config field -> flag, where the flag's name is not :func:`flag_name` of the field.
    """
    try:
        yield
    except ConfigError as exc:
        flag = (flags or {}).get(exc.field, flag_name(exc.field))
        raise cli_error(flag, exc.value, exc.expected) from None


def config_default(config: type, field: str):
    """The default of a config dataclass field (so a flag's default is the library's)."""
    for f in dataclasses.fields(config):
        if f.name == field:
            if f.default is not dataclasses.MISSING:
                return f.default
            if f.default_factory is not dataclasses.MISSING:
                return f.default_factory()
            raise TypeError(f"{config.__name__}.{field} has no default")
    raise AttributeError(f"{config.__name__} has no field {field!r}")


def add_config_flag(p: argparse.ArgumentParser, flag: str, config: type, field: str, help: str, **kwargs):
    """Add ``flag`` with the type and default of ``config``'s ``field``; the help ends ``(default X)``."""
    default = config_default(config, field)
    if isinstance(default, bool):
        return p.add_argument(flag, action="store_false" if default else "store_true", help=help, **kwargs)
    kwargs.setdefault("type", type(default) if default is not None else str)
    return p.add_argument(flag, default=default, help=f"{help} (default {default:g})" if isinstance(default, float)
                          else f"{help} (default {default})", **kwargs)


def add_up(p: argparse.ArgumentParser, help: str, default: str = "y", literal=UpAxis):
    """``--up``, one of ``literal``'s axes (default :data:`~pets_usd.core.config.UpAxis`)."""
    return p.add_argument("--up", choices=choices(literal), default=default, help=help)


def add_units(p: argparse.ArgumentParser, help: str, default: str | None = "m", literal=Units):
    """``--units``, one of ``literal``'s unit names (default :data:`~pets_usd.core.config.Units`)."""
    return p.add_argument("--units", choices=choices(literal), default=default, help=help)


def add_skinning(p: argparse.ArgumentParser, default: str = "dqs"):
    """``--skinning``: the asset's ``skel:skinningMethod`` (:data:`~pets_usd.core.config.Skinning`)."""
    return p.add_argument("--skinning", choices=choices(Skinning), default=default,
                          help=f"skel:skinningMethod: dqs = dualQuaternion, lbs = classicLinear (default {default})")


def add_force(p: argparse.ArgumentParser, help: str = "overwrite the output if it exists"):
    """``--force``: outputs are never overwritten without it."""
    return p.add_argument("--force", action="store_true", help=help)


def resolution(text: str) -> tuple[int, int]:
    """``WxH`` (e.g. ``320x240``) -> (width, height); an ``argparse`` type.

    Example:
        >>> resolution("640X480")
        (640, 480)
    """
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not WxH (e.g. 320x240)") from None
    if w < 1 or h < 1 or w * h > 16384 * 16384:
        raise argparse.ArgumentTypeError(f"{text!r}: width and height must be positive")
    return w, h


def span(text: str) -> tuple[float, float]:
    """``MIN,MAX`` (e.g. ``3,4.5``; one number for both) -> (min, max); an ``argparse`` type.

    Example:
        >>> span("3,4.5"), span("2")
        ((3.0, 4.5), (2.0, 2.0))
    """
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        values = []
    if len(values) not in (1, 2) or not all(v == v for v in values):
        raise argparse.ArgumentTypeError(f"{text!r} is not MIN,MAX (e.g. 3,4.5)")
    return values[0], values[-1]


def add_wandering(p) -> None:
    """``--wander-distance``, ``--wander-rest``, ``--wander-set-off``: :class:`pets_usd.generate.goals.WanderConfig`
    (see :func:`wandering`; the help quotes its defaults, which ``tests/cli`` checks against the config)."""
    p.add_argument("--wander-distance", type=span, metavar="MIN,MAX",
                   help="metres (x the pet's body scale) from a wandering pet to each next goal (default 1,4)")
    p.add_argument("--wander-rest", type=span, metavar="MIN,MAX",
                   help="seconds a wandering pet rests before each walk, drawn between MIN and MAX (default: as long "
                        "as the training corpus's cats rest, 3.1,4.5; 0: no rests)")
    p.add_argument("--wander-set-off", action="store_true",
                   help="a wandering pet sets off at once instead of resting first")


def wandering(args):
    """The :class:`~pets_usd.generate.goals.WanderConfig` of the wandering flags (the library's defaults
    for those not given)."""
    from pets_usd.generate.goals import WanderConfig

    given = {k: v for k, v in (("distance", args.wander_distance), ("rest", args.wander_rest)) if v is not None}
    if args.wander_set_off:
        given["rest_first"] = False
    with flags_for({"distance": "--wander-distance", "rest": "--wander-rest"}):
        return WanderConfig(**given)


def key_value(text: str) -> tuple[str, str]:
    """``KEY=VALUE`` -> (key, value); an ``argparse`` type."""
    key, sep, value = text.partition("=")
    if not sep or not key or not value:
        raise argparse.ArgumentTypeError(f"{text!r} is not KEY=VALUE")
    return key, value


__all__ = ["add_config_flag", "add_force", "add_skinning", "add_units", "add_up", "add_wandering", "cli_error",
           "config_default", "flag_name", "flags_for", "key_value", "resolution", "span", "wandering"]
