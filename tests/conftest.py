"""Shared fixtures. Real data lives in ../shared/data beside the checkout.

Also keeps every test from leaving anything behind: the scene cache goes to a temporary
folder for the whole session (``PETS_USD_CACHE_DIR``, inherited by the subprocesses the
CLI tests start), torch's thread count is restored after each test, and under ``CI``
hypothesis runs derandomised (a fixed example sequence, no example database).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SHARED_DATA = Path(os.environ.get("PETS_USD_SHARED_DATA", ROOT.parent / "shared" / "data"))
IN_CI = bool(os.environ.get("CI"))

# Set at import (before any test module imports the package or starts a subprocess), so no
# test writes a scene cache into the user's home folder.
_CACHE_ROOT = tempfile.TemporaryDirectory(prefix="pets-usd-test-cache-")
os.environ["PETS_USD_CACHE_DIR"] = _CACHE_ROOT.name

try:  # hypothesis is a test extra; only the property tests import it
    from hypothesis import settings as _hsettings

    _hsettings.register_profile("ci", derandomize=True, database=None, print_blob=True)
    if IN_CI:
        _hsettings.load_profile("ci")
except ImportError:  # pragma: no cover - dev extra missing
    pass


def need_shared(path: Path, what: str) -> None:
    """Skip (or, under ``CI``, fail) when real test data at ``path`` is absent."""
    if path.exists():
        return
    reason = f"{what} not found at {path} (set PETS_USD_SHARED_DATA)"
    if IN_CI:
        pytest.fail(f"CI is set but {reason}", pytrace=False)
    pytest.skip(reason)


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The ../shared/data folder; tests that need it skip where it is absent, and fail under CI."""
    need_shared(SHARED_DATA, "real test data")
    return SHARED_DATA


@pytest.fixture(autouse=True)
def _restore_torch_threads():
    """Whatever a test sets with ``torch.set_num_threads``, the next test starts from the same count."""
    import torch

    before = torch.get_num_threads()
    yield
    if torch.get_num_threads() != before:
        torch.set_num_threads(before)
