"""The ``pets-usd`` command line: a thin layer over the library (one module per command)."""

from pets_usd.cli.main import build_parser, main, run

__all__ = ["build_parser", "main", "run"]
