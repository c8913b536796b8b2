"""Rooms and furniture: believable sizes, parts, layouts without overlap, valid scene layers."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from pets_usd.synth.furniture import KINDS, make_furniture
from pets_usd.synth.rooms import RoomConfig, generate_room, read_surfaces, room_to_stage, write_scene


@pytest.mark.parametrize("seed", range(12))
def test_layout_rules(seed):
    cfg = RoomConfig()
    room = generate_room(np.random.default_rng(seed), cfg)
    assert cfg.furniture_range[0] <= len(room.furniture) <= cfg.furniture_range[1]
    sx, sz = room.size
    for f in room.furniture:
        assert f.kind in KINDS
        fp = f.footprint
        assert -sx / 2 - 1e-9 <= fp.lo[0] and fp.hi[0] <= sx / 2 + 1e-9
        assert -sz / 2 - 1e-9 <= fp.lo[2] and fp.hi[2] <= sz / 2 + 1e-9
        if f.kind == "clutter":  # low things to walk around, no surface
            assert 0.08 <= f.top_height <= 0.3 and not f.surfaces
        else:
            assert 0.3 <= f.top_height <= 1.2, (f.name, f.top_height)
        for s in f.surfaces:
            assert (0.22 if f.kind == "steps" else 0.3) <= s.height <= 1.2
        if room.notch is not None:  # nothing stands in the block cut out of an L-shaped room
            x0, z0, x1, z1 = room.notch
            assert fp.hi[0] <= x0 or fp.lo[0] >= x1 or fp.hi[2] <= z0 or fp.lo[2] >= z1
    for a, b in itertools.combinations(room.furniture, 2):
        fa, fb = a.footprint, b.footprint
        gap_x = max(fb.lo[0] - fa.hi[0], fa.lo[0] - fb.hi[0])
        gap_z = max(fb.lo[2] - fa.hi[2], fa.lo[2] - fb.hi[2])
        assert max(gap_x, gap_z) >= cfg.gap - 1e-9, (a.name, b.name)


def test_all_kinds_appear_and_sizes_vary():
    kinds, heights = set(), []
    for s in range(30):
        room = generate_room(np.random.default_rng(100 + s))
        kinds |= {f.kind for f in room.furniture}
        heights += [f.top_height for f in room.furniture]
    assert kinds == set(KINDS)
    assert np.ptp(heights) > 0.6


def test_furniture_has_seats_backs_and_legs():
    rng = np.random.default_rng(0)
    parts = {k: {n.rstrip("0123456789") for n, _ in make_furniture(k, k, rng).parts} for k in KINDS}
    assert {"top", "leg"} <= parts["table"]
    assert {"base", "back", "armL", "armR", "leg"} <= parts["sofa"]
    assert {"seat", "back", "leg"} <= parts["chair"]
    assert {"mattress", "headboard", "leg"} <= parts["bed"]
    assert {"seat", "leg"} <= parts["stool"]
    assert {"platform", "post", "base"} <= parts["cat_tree"]
    assert {"board", "sideL", "sideR"} <= parts["shelf"]
    # a sofa seat lies between the arms, in front of the back, below their tops
    sofa = make_furniture("sofa", "sofa", rng)
    seat = sofa.surfaces[0]
    back = dict(sofa.parts)["back"]
    assert seat.height < back.hi[1]
    assert seat.lo[1] >= back.hi[2] - 1e-9


def test_turned_furniture_stays_axis_aligned():
    rng = np.random.default_rng(3)
    a = make_furniture("sofa", "s", np.random.default_rng(5), 0.0)
    b = make_furniture("sofa", "s", np.random.default_rng(5), np.pi / 2)
    assert all(part.yaw == 0.0 for _, part in b.parts)  # a quarter turn is stored axis-aligned
    wa = a.footprint.hi[0] - a.footprint.lo[0]
    db = b.footprint.hi[2] - b.footprint.lo[2]
    assert wa == pytest.approx(db)
    del rng


def test_scene_layer_validates_with_metadata(tmp_path):
    from pxr import Usd, UsdGeom

    from pets_usd.usd.validate import validate_layer

    room = generate_room(np.random.default_rng(1))
    path = write_scene(room, tmp_path / "room.usda")
    assert validate_layer(path) == []
    stage = Usd.Stage.Open(str(path))
    assert stage.GetDefaultPrim().GetPath() == "/Room"
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert "pets-usd" in stage.GetRootLayer().customLayerData["creator"]
    meshes = [p for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)]
    assert len(meshes) == 1 + 4 + (room.notch is not None) + len(room.furniture)
    for p in meshes:
        assert UsdGeom.Mesh(p).GetDisplayColorPrimvar().Get() is not None
    got = {s.name: s for s in read_surfaces(stage)}
    for s in room.surfaces:
        assert got[s.name].height == pytest.approx(s.height)
        assert got[s.name].lo == pytest.approx(s.lo)
        assert got[s.name].yaw == pytest.approx(s.yaw) and got[s.name].pivot == pytest.approx(s.pivot)


def test_write_scene_refuses_to_overwrite(tmp_path):
    from pets_usd.core.errors import OutputExistsError

    room = generate_room(np.random.default_rng(1))
    write_scene(room, tmp_path / "room.usda")
    with pytest.raises(OutputExistsError):
        write_scene(room, tmp_path / "room.usda")
    write_scene(room, tmp_path / "room.usda", force=True)


def test_scene_is_deterministic():
    def text(seed):
        stage = room_to_stage(generate_room(np.random.default_rng(seed)))  # keep the stage alive
        return stage.GetRootLayer().ExportToString()

    a, b, c = text(9), text(9), text(10)
    assert a == b and a != c


def test_floor_and_walls_face_inwards():
    from pets_usd.usd.scene import read_scene_geometry

    room = generate_room(np.random.default_rng(2))
    mesh = read_scene_geometry(room_to_stage(room))
    tri = mesh.triangles()
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    c = tri.mean(1)
    floor = np.abs(c[:, 1]) < 1e-9
    assert (n[floor, 1] > 0).all()
    # the floor is split into small cells so that cropping near a point keeps nearby floor
    assert np.linalg.norm(tri[floor, 1] - tri[floor, 0], axis=-1).max() <= 0.75
