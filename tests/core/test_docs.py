"""The API reference is generated from the docstrings and every package declares ``__all__``."""

from __future__ import annotations

import importlib
import importlib.util
import pkgutil
import sys
from pathlib import Path

import pytest

import pets_usd

ROOT = Path(__file__).resolve().parents[2]


def _generator():
    spec = importlib.util.spec_from_file_location("generate_api", ROOT / "docs" / "generate_api.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("generate_api", module)
    spec.loader.exec_module(module)
    return module


def _packages() -> list[str]:
    names = ["pets_usd"]
    names += [i.name for i in pkgutil.walk_packages(pets_usd.__path__, "pets_usd.") if i.ispkg]
    return [n for n in names if n != "pets_usd.usd.plugins"]


def test_api_reference_is_current():
    """docs/API.md is what docs/generate_api.py writes now: a changed docstring without a regenerated file fails."""
    gen = _generator()
    written = (ROOT / "docs" / "API.md").read_text(encoding="utf-8")
    assert gen.render() == written, "docs/API.md is stale: run python docs/generate_api.py"


def test_api_reference_documents_the_configs_and_helpers():
    text = (ROOT / "docs" / "API.md").read_text(encoding="utf-8")
    for needle in ("class `RigConfig(", "class `FitConfig(", "class `Lab4DImportConfig(", "`rollback_on_error(",
                   "`fit_quad_skeleton(", "`resolution(text)`", "## `pets_usd.core.config`"):
        assert needle in text, needle
    assert not (ROOT / "docs" / "FOUNDATION_API.md").exists()
    assert "pose_template" not in text  # the drifted memo listed it; it does not exist


@pytest.mark.parametrize("name", _packages())
def test_every_package_declares_all(name):
    module = importlib.import_module(name)
    assert hasattr(module, "__all__"), f"{name}/__init__.py has no __all__"
    for item in module.__all__:
        if not hasattr(module, item):
            importlib.import_module(f"{name}.{item}")  # a submodule named in __all__
