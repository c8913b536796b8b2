"""Rooms that look like real ones: turned and round furniture, a real chair, L-shaped floors, C2 motion, cat sizes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pets_usd.synth.furniture import make_furniture
from pets_usd.synth.planner import RoomPlanner
from pets_usd.synth.rooms import Room, RoomConfig, generate_room, read_surfaces, room_to_stage
from pets_usd.synth.surfaces import STAND_PAW_RECT, _rect_corners


def _in_convex(points: np.ndarray, poly: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Whether points [N, 2] lie in the convex polygon [P, 2] (either winding): all edge cross products one sign."""
    a, b = poly, np.roll(poly, -1, axis=0)
    cross = (b[:, 0] - a[:, 0]) * (points[:, None, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (points[:, None, 0] - a[:, 0])
    return (cross >= -tol).all(-1) | (cross <= tol).all(-1)


def _mesh_top(stage, piece: str, height: float) -> np.ndarray:
    """The (x, z) of a piece's mesh vertices at ``height`` (its top face), from the written USD mesh."""
    from pxr import UsdGeom

    pts = np.asarray(UsdGeom.Mesh(stage.GetPrimAtPath(f"/Room/Furniture/{piece}/Geom")).GetPointsAttr().Get())
    return pts[np.abs(pts[:, 1] - height) < 1e-4][:, [0, 2]]


def test_turned_table_surface_is_found_on_its_mesh():
    """A table at 0.6 rad: its recorded surface is its mesh's top face, and the planner stands the cat on it."""
    table = make_furniture("table", "table_00", np.random.default_rng(4), yaw=0.6, offset=(0.3, -0.2))
    room = Room((4.0, 4.0), [table])
    stage = room_to_stage(room)
    surf = {s.name: s for s in read_surfaces(stage)}["table_00/top"]
    top = _mesh_top(stage, "table_00", surf.height)  # the written triangle mesh: the ground truth
    assert len(top) == 4 and abs(surf.yaw - 0.6) < 1e-9
    hull = top[np.argsort(np.arctan2(*(top - top.mean(0)).T[::-1]))]
    # the recorded oriented rectangle has exactly the mesh top's corners
    d = np.linalg.norm(surf.corners()[:, None] - top[None], axis=-1)
    assert d.min(1).max() < 1e-6
    planner = RoomPlanner(room)
    rng = np.random.default_rng(0)
    poses = [planner.random_pose(rng, surf.name) for _ in range(20)]
    assert all(p is not None for p in poses)
    for xz, yaw in poses:  # every paw rectangle corner lies on the mesh's top face
        corners = _rect_corners(xz[None], np.array([yaw]), STAND_PAW_RECT)[0]
        assert _in_convex(corners, hull).all()
    # a jump up from the floor lands on the turned top, on the mesh
    start = planner.random_pose(np.random.default_rng(1), "floor")
    ups = [o for s in range(6) for o in planner.jump_options(np.random.default_rng(s), "floor", start[0], up=True)]
    assert ups and all(_in_convex(land[None], hull)[0] for _, _, land, _ in ups)
    # a walk on it stays on the mesh top
    path = planner.random_goal(rng, surf.name, poses[0][0], 0.2)
    if path is not None:
        assert _in_convex(path, hull).all()


def test_round_table_and_steps_are_meshed_round_and_stepped():
    room = Room((4.0, 4.0), [make_furniture("round_table", "round_table_00", np.random.default_rng(2), yaw=1.0),
                             make_furniture("steps", "steps_01", np.random.default_rng(3), yaw=0.3, offset=(1.2, 1.2))])
    stage = room_to_stage(room)
    top = room.furniture[0].parts[0][1]
    r = (top.hi[0] - top.lo[0]) / 2
    ring = _mesh_top(stage, "round_table_00", top.hi[1])
    rad = np.linalg.norm(ring - np.asarray(top.pivot if top.yaw else ((np.asarray(top.lo) + top.hi) / 2)[[0, 2]]), axis=1)
    assert np.allclose(rad[rad > 1e-6], r, atol=1e-5)  # a circle, not a square
    surf = room.furniture[0].surfaces[0]
    assert (np.linalg.norm(surf.corners() - surf.centre, axis=1) <= r + 1e-9).all()  # inscribed: paws stay on
    treads = sorted(s.height for s in room.furniture[1].surfaces)
    assert len(treads) >= 2 and np.allclose(np.diff(treads), treads[0])


def test_real_chair_is_used_when_present(shared_data):
    from pets_usd.synth.assets import load_asset

    chair = shared_data / "rooms" / "SheenChair.glb"
    cfg = RoomConfig(assets=(str(chair),), asset_prob=1.0)
    room = generate_room(np.random.default_rng(0), cfg)
    piece = room.furniture[0]
    assert piece.kind == "asset" and piece.source == "SheenChair"
    asset = load_asset(str(chair))
    # the seat is where the shared README says it is (0.34 to 0.38 m), under the arms and back
    assert 0.34 <= piece.surfaces[0].height <= 0.38
    assert piece.top_height == pytest.approx(asset.points[:, 1].max())
    stage = room_to_stage(room)
    from pxr import UsdGeom

    geom = UsdGeom.Mesh(stage.GetPrimAtPath(f"/Room/Furniture/{piece.name}/Geom"))
    assert len(geom.GetPointsAttr().Get()) == len(asset.points)  # the real mesh, not its proxies
    assert stage.GetPrimAtPath(f"/Room/Furniture/{piece.name}").GetCustomDataByKey("petsSource") == "SheenChair"
    # the proxies keep the cat out: no floor pose whose body overlaps the chair's footprint passes
    planner = RoomPlanner(room)
    c = piece.parts[0][1]
    mid = c.to_world(np.array([(c.lo[0] + c.hi[0]) / 2, (c.lo[2] + c.hi[2]) / 2]))
    assert not planner.maps["floor"].pose_ok(mid[None], np.zeros(1), paw_rect=STAND_PAW_RECT)[0]


def test_l_shaped_room_paths_stay_inside():
    rooms = [r for r in (generate_room(np.random.default_rng([21, s]), RoomConfig(l_shape=1.0)) for s in range(4))]
    assert all(r.notch is not None for r in rooms)
    n_paths = 0
    for room in rooms:
        out = room.outline()
        assert len(out) == 6
        x0, z0, x1, z1 = room.notch
        planner = RoomPlanner(room)
        rng = np.random.default_rng(0)
        for _ in range(8):
            start = planner.random_pose(rng, "floor")
            path = planner.random_goal(rng, "floor", start[0], 1.0)
            if path is None:
                continue
            n_paths += 1
            assert room.inside(path).all()
            # the body (0.12 m half width) never reaches into the cut-out block
            dx = np.maximum(np.maximum(x0 - path[:, 0], path[:, 0] - x1), 0)
            dz = np.maximum(np.maximum(z0 - path[:, 1], path[:, 1] - z1), 0)
            assert np.hypot(dx, dz).min() >= 0.1
    assert n_paths >= 8


def _max_jerk(x: np.ndarray, fps: float) -> float:
    return float(np.abs(np.diff(x, 3, axis=0)).max() * fps**3)


@pytest.mark.parametrize("gait_name", ["WALK", "TROT", "GALLOP", "STALK"])
def test_swings_are_c2(gait_name):
    """Finite differences: a C2 path's third difference / dt^3 stays bounded as dt shrinks; with a jump in
    acceleration it grows as 1 / dt (4 x when the rate is 4 x). The bound 1.5 x leaves room for sampling."""
    from pets_usd.synth import gait as G

    gait = getattr(G, gait_name)
    home = np.array([[0.05, 0.2], [-0.05, 0.2], [0.05, -0.2], [-0.05, -0.2]])
    jerks = []
    for fps in (600.0, 2400.0):
        n = int(2.0 * fps)
        xz = np.stack([np.zeros(n), np.linspace(0, 1.2, n)], -1)
        start = np.c_[home[:, 0], np.zeros(4), home[:, 1]]
        feet, contact, _ = G.step_feet(xz, np.zeros(n), 0.0, home, start, gait)
        assert (~contact).any()
        jerks.append(_max_jerk(feet.reshape(n, -1), fps))
    assert jerks[1] < 1.5 * jerks[0], jerks


def test_jump_arcs_are_c2():
    from pets_usd.synth.behaviours import jump_arc

    for h0, h1, dist in ((0.0, 0.7, 0.8), (0.9, 0.0, 0.6), (0.4, 0.45, 1.0)):
        jerks = []
        for fps in (600.0, 2400.0):
            a = jump_arc(h0, h1, dist, fps)
            path = np.stack([a["s"][:-1], a["y"][:-1]], -1)  # the last sample closes the arc off the grid
            jerks.append(_max_jerk(path, fps))
        assert jerks[1] < 1.5 * jerks[0], (h0, h1, dist, jerks)


def test_gallop_and_stalk_move_as_named(rig):
    from pets_usd.synth.behaviours import ClipBuilder
    from pets_usd.synth.furniture import Surface
    from pets_usd.synth.gait import GALLOP, STALK
    from pets_usd.synth.planner import GAIT_ACCEL

    floor = Surface("floor", 0.0, (-3, -3), (3, 3), "floor")
    speeds = {}
    for gait, v in ((GALLOP, 2.6), (STALK, 0.2)):
        b = ClipBuilder(rig, np.random.default_rng(0), floor, np.array([0.0, -2.5]), 0.0)
        b.walk_path(np.array([[0.0, -2.5], [0.0, 2.5]]), gait, v, accel=GAIT_ACCEL.get(gait.name, 2.0))
        k = b.keys()
        assert set(k.labels) == {gait.name}
        sp = np.linalg.norm(np.diff(k.xz, axis=0), axis=1) * b.fps
        speeds[gait.name] = (sp.max(), float(np.median(k.dy)))
        assert sp.max() == pytest.approx(v, rel=0.05)
    assert speeds["stalk"][1] < speeds["gallop"][1]  # the stalk is crouched lower


@pytest.fixture(scope="module")
def sized(tmp_path_factory):
    from pets_usd.synth.corpus import build_corpus

    out = tmp_path_factory.mktemp("sized") / "c"
    build_corpus(out, _sized_config(), workers=1)
    return out


def _sized_config():
    """Three rooms, one short clip each, with the real chair in every room where it is present."""
    from pets_usd.synth.assets import default_asset_paths
    from pets_usd.synth.clip import ClipConfig
    from pets_usd.synth.corpus import CorpusConfig

    return CorpusConfig(scenes=3, clips_per_scene=1, seed=3, clip=ClipConfig(seconds=(2.0, 2.5)),
                        room=RoomConfig(assets=default_asset_paths(), asset_prob=1.0))


def test_cat_sizes_in_range_and_each_shot_reads_its_own_cat(sized):
    from pets_usd.data.dataset import read_shot

    manifest = json.loads((sized / "corpus.json").read_text())
    lengths = []
    for scene in manifest["scenes"]:
        assert 0.35 <= scene["body_length"] <= 0.55
        lengths.append(scene["body_length"])
        for clip in scene["clips"]:
            _, _, template, asset_id, _ = read_shot(sized / clip["shot"])
            assert asset_id.endswith(scene["asset"])
            assert template.skeleton.body_length == pytest.approx(scene["body_length"], rel=1e-5)
    assert len(set(lengths)) == len(lengths)  # drawn per room


def test_sized_corpus_identical_whatever_workers(sized, tmp_path):
    from pets_usd.synth.corpus import build_corpus

    build_corpus(tmp_path / "d", _sized_config(), workers=2)
    a = {p.relative_to(sized).as_posix(): p.read_bytes() for p in sorted(sized.rglob("*.usda"))}
    b = {p.relative_to(tmp_path / "d").as_posix(): p.read_bytes() for p in sorted((tmp_path / "d").rglob("*.usda"))}
    assert a == b and any(k.startswith("cats/") for k in a)
