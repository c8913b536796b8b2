"""Fixtures for the renderer's tests: tiny settings so every render takes well under a second."""

from __future__ import annotations

import pytest

from pets_usd.render import RenderSettings


@pytest.fixture
def tiny():
    """RenderSettings factory: 32x24 at 4 spp unless overridden."""

    def make(**kw) -> RenderSettings:
        base = dict(width=32, height=24, spp=4, formats=("png",), variant="auto")
        base.update(kw)
        return RenderSettings(**base)

    return make
