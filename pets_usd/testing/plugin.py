"""pytest plugin (entry point ``pytest11``): USD stage comparison, validation and golden files.

The plugin is lazy: loading it (every pytest run in an environment where pets-usd is
installed) imports neither ``pxr`` nor the rest of ``pets_usd``; a fixture imports what it
needs when a test asks for it. Its command-line options are namespaced ``--pets-usd-*``.

Fixtures:
    usd_assert_equal: ``usd_assert_equal(expected, actual, atol=1e-6)`` names the prim, property
        and time code that differ (:func:`pets_usd.testing.assert_stages_equal`).
    usd_assert_valid: ``usd_assert_valid(path_or_stage)`` fails listing every UsdValidation error
        (:func:`pets_usd.usd.validate.assert_valid`).
    usd_golden: ``usd_golden(actual, "name")`` compares the flattened stage with
        ``<test dir>/golden/name.usda`` (or ``folder=``); ``pytest --pets-usd-update-golden``
        (re)writes the golden file instead.
"""

from __future__ import annotations

from pathlib import Path

import pytest

UPDATE_GOLDEN = "--pets-usd-update-golden"


def pytest_addoption(parser):
    group = parser.getgroup("pets-usd", "pets-usd USD stage testing")
    group.addoption(UPDATE_GOLDEN, action="store_true", default=False,
                    help="pets-usd: write golden USD files instead of comparing with them")


@pytest.fixture
def usd_assert_equal():
    """The stage comparison assertion (see :func:`pets_usd.testing.assert_stages_equal`)."""
    from pets_usd.testing.compare import assert_stages_equal

    return assert_stages_equal


@pytest.fixture
def usd_assert_valid():
    """Assert a stage or USD file has zero UsdValidation errors (see :func:`pets_usd.usd.validate.assert_valid`)."""
    from pets_usd.usd.validate import assert_valid

    return assert_valid


@pytest.fixture
def usd_golden(request):
    """Compare a stage with a golden ``.usda`` (``<test dir>/golden/<name>.usda`` unless ``folder`` is given)."""
    update = request.config.getoption(UPDATE_GOLDEN)
    default_folder = Path(request.node.path).parent / "golden"

    def check(actual, name: str, atol: float = 1e-6, rtol: float = 1e-6, folder=None) -> Path:
        from pets_usd.testing.compare import _open, assert_stages_equal

        golden = Path(folder or default_folder) / f"{name}.usda"
        if update:
            golden.parent.mkdir(parents=True, exist_ok=True)
            _open(actual).Flatten().Export(str(golden))
            return golden
        if not golden.exists():
            pytest.fail(f"golden file {golden} is missing: run pytest {UPDATE_GOLDEN} to create it", pytrace=False)
        assert_stages_equal(golden, actual, atol=atol, rtol=rtol)
        return golden

    return check
