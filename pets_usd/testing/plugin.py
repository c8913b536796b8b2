"""pytest plugin (entry point ``pytest11``): USD stage comparison and golden files.

Fixtures:
    usd_assert_equal: ``usd_assert_equal(expected, actual, atol=1e-6)``.
    usd_golden: ``usd_golden(actual, "name")`` compares with ``<test dir>/golden/name.usda``;
        ``pytest --update-golden`` (re)writes the golden file instead.
"""

from __future__ import annotations

from pathlib import Path

import pytest


def pytest_addoption(parser):
    group = parser.getgroup("pets-usd")
    group.addoption("--update-golden", action="store_true", default=False,
                    help="pets-usd: write golden USD files instead of comparing with them")


@pytest.fixture
def usd_assert_equal():
    """The stage comparison assertion (see :func:`pets_usd.testing.assert_stages_equal`)."""
    from pets_usd.testing.compare import assert_stages_equal

    return assert_stages_equal


@pytest.fixture
def usd_golden(request):
    """Compare a stage with a golden ``.usda`` beside the test (``golden/<name>.usda``)."""
    from pets_usd.testing.compare import _open, assert_stages_equal

    folder = Path(request.node.path).parent / "golden"
    update = request.config.getoption("--update-golden")

    def check(actual, name: str, atol: float = 1e-6, rtol: float = 1e-6) -> Path:
        golden = folder / f"{name}.usda"
        if update:
            folder.mkdir(parents=True, exist_ok=True)
            _open(actual).Flatten().Export(str(golden))
            return golden
        if not golden.exists():
            pytest.fail(f"golden file {golden} is missing: run pytest --update-golden to create it")
        assert_stages_equal(golden, actual, atol=atol, rtol=rtol)
        return golden

    return check
