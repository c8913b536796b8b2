"""User-facing errors. The CLI prints them as one line and exits 2."""

from __future__ import annotations

import os


class PetsError(Exception):
    """Bad input or a failed operation, described in one line for the user."""


class CLIError(PetsError):
    """A bad command-line argument, described in one line."""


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
    """An output would overwrite a user's file without ``--force``."""

    def __init__(self, path: str | os.PathLike):
        self.path = os.fspath(path)
        super().__init__(f"{self.path}: already exists (pass --force to overwrite)")
