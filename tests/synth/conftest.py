"""Fixtures for the procedural corpus tests: the template, rooms, generated clips, a tiny corpus."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="session")
def cat():
    from pets_usd.core.species.template import default_cat

    return default_cat()


@pytest.fixture(scope="session")
def rig(cat):
    from pets_usd.synth.behaviours import CatRig

    return CatRig(cat.skeleton, cat)


@pytest.fixture(scope="session")
def generated_clips(cat, rig):
    """(room, clip) pairs from make_clip over a few rooms."""
    from pets_usd.synth.clip import make_clip
    from pets_usd.synth.planner import RoomPlanner
    from pets_usd.synth.rooms import generate_room

    out = []
    for s in range(3):
        room = generate_room(np.random.default_rng([11, s]))
        out.append((room, make_clip(room, cat, np.random.default_rng([11, s, 0]), planner=RoomPlanner(room), rig=rig)))
    return out


@pytest.fixture(scope="session")
def jump_clip(cat, rig):
    """A clip that walks to a take-off spot, jumps up onto furniture, idles, and jumps back down."""
    from pets_usd.synth.behaviours import ClipBuilder
    from pets_usd.synth.clip import Clip, _surface_names
    from pets_usd.synth.planner import RoomPlanner
    from pets_usd.synth.rooms import generate_room

    for s in range(80):
        room = generate_room(np.random.default_rng([12, s]))
        planner = RoomPlanner(room)
        rng = np.random.default_rng(s)
        start = planner.random_pose(rng, "floor")
        if start is None:
            continue
        ups = planner.jump_options(rng, "floor", start[0], up=True)
        if not ups:
            continue
        approach, take, land, surf = ups[0]
        b = ClipBuilder(rig, rng, room.floor, start[0], start[1])
        if approach is not None:
            from pets_usd.synth.gait import WALK

            b.walk_path(approach, WALK, 0.7)
        b.jump(land, surf, "jump_up")
        b.idle(0.5)
        downs = planner.jump_options(rng, surf.name, b.state.xz, up=False)
        if not downs:
            continue
        approach, take, land, surf2 = downs[0]
        if approach is not None:
            from pets_usd.synth.gait import WALK

            b.walk_path(approach, WALK, 0.6)
        b.jump(land, surf2, "jump_down")
        b.idle(0.5)
        keys = b.keys()
        # The first room that offers a jump up and back down is used as built: no filter by the
        # generator's own skinned-mesh check (that would keep only clips that pass it), so the
        # tests check the jump against the room independently.
        return room, Clip(b.to_motion(keys), keys, _surface_names(room, keys))
    pytest.fail("no room with a checked jump up and back down in 80 seeds")
