"""Testing helpers for people who test authored USD stages (also a pytest plugin).

Names load on first access, so the pytest plugin (:mod:`pets_usd.testing.plugin`) can be
loaded without importing ``pxr``.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "StageDifference": "pets_usd.testing.compare",
    "assert_stages_equal": "pets_usd.testing.compare",
    "diff_stages": "pets_usd.testing.compare",
    "assert_valid": "pets_usd.usd.validate",
}

__all__ = ["StageDifference", "assert_stages_equal", "assert_valid", "diff_stages"]


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'pets_usd.testing' has no attribute {name!r}")
    return getattr(importlib.import_module(_EXPORTS[name]), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
