"""User-facing errors. The CLI prints them as one line and exits 2."""

from __future__ import annotations

import os


class PetsError(Exception):
    """Bad input or a failed operation, described in one line for the user."""


class CLIError(PetsError):
    """A bad command-line argument, described in one line."""


class ConfigError(PetsError, ValueError):
    """A configuration field holds a value outside its choices or range.

    Raised by the configs' ``__post_init__`` checks, so Python callers and the command line
    get the same check. The command line maps :attr:`field` to its flag.

    Args:
        field: the config field (or library argument) at fault, e.g. ``"body_length"``.
        value: the value given.
        expected: what would be accepted, e.g. ``"0.05 to 5 metres"``.

    Example:
        >>> str(ConfigError("body_length", 0.01, "0.05 to 5 metres"))
        'body_length 0.01: expected 0.05 to 5 metres'
    """

    def __init__(self, field: str, value: object, expected: str):
        self.field = field
        self.value = value
        self.expected = expected
        super().__init__(f"{field} {value}: expected {expected}")


class InputError(PetsError):
    """An input file is missing, unreadable or malformed.

    Args:
        path: the file (or folder) at fault.
        problem: what is wrong with it, in a few words.
    """

    def __init__(self, path: str | os.PathLike, problem: str):
        self.path = os.fspath(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


class OutputExistsError(PetsError):
    """An output would overwrite a user's file without ``force`` (the command line's ``--force``)."""

    def __init__(self, path: str | os.PathLike):
        self.path = os.fspath(path)
        super().__init__(f"{self.path}: already exists (not overwritten without force)")


class LimitError(PetsError):
    """A request beyond a documented limit (frames per sample, samples per call), refused before any work."""


__all__ = ["CLIError", "ConfigError", "InputError", "LimitError", "OutputExistsError", "PetsError"]
