"""Fixtures for the renderer's tests: tiny settings so every render takes well under a second."""

from __future__ import annotations

import pytest

from pets_usd.render import RenderSettings


@pytest.fixture
def tiny():
    """RenderSettings factory: 32x24 at 4 spp unless overridden, raw frames.

    Raw: no denoising and no automatic exposure, so that pixel tests read the path
    tracer's own radiance (silhouettes against projected geometry, known albedos);
    the denoiser and the exposure have tests of their own (test_interiors.py,
    test_denoise.py) that turn them on.
    """

    def make(**kw) -> RenderSettings:
        base = dict(width=32, height=24, spp=4, formats=("png",), variant="auto", denoise=False, auto_exposure=False)
        base.update(kw)
        return RenderSettings(**base)

    return make
