"""Fixtures the generator's tests share."""

from __future__ import annotations

import pytest
from pxr import Usd

from pets_usd.usd.scene import read_scene_geometry
from tests.generate.test_goals import furnished_stage


@pytest.fixture(scope="module")
def sofa_room(tmp_path_factory):
    """The scene geometry of :func:`tests.generate.test_goals.furnished_stage` (a sofa, a pillar, three stools)."""
    path = furnished_stage(tmp_path_factory.mktemp("sofa_room") / "room.usda")
    return read_scene_geometry(Usd.Stage.Open(str(path)))
