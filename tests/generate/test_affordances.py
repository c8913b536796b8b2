"""Affordances on procedural rooms: surfaces and heights against the room's own records, graph limits,
routes and the cache. Ground truth is independent of the ray casts: the synth planner's
``petsSurfaces`` customData and the box parts the room was built from."""

from __future__ import annotations

import numpy as np
import pytest

from pets_usd.generate.affordances import JUMP, WALK, AffordanceConfig, build_affordances, cached_affordances
from pets_usd.generate.scene_query import SceneQuery
from pets_usd.synth.rooms import generate_room, read_surfaces, room_to_stage
from pets_usd.usd.scene import read_scene_geometry

# Heights come from exact ray hits on float32 points (room coordinates below 5 m): 1e-6 relative,
# so 1 mm is far above rounding and far below any furniture height difference (>= 3 cm).
HEIGHT_TOL = 1e-3
SEEDS = (3, 5, 8)


@pytest.fixture(scope="module")
def rooms():
    out = []
    for seed in SEEDS:
        room = generate_room(np.random.default_rng(seed))
        stage = room_to_stage(room)
        query = SceneQuery(read_scene_geometry(stage))
        out.append((room, stage, query, build_affordances(query)))
    return out


def _on_part_top(room, xz: np.ndarray, h: np.ndarray, slack: float) -> np.ndarray:
    """Whether each point lies on the top face of one of the room's solid parts (or the floor)."""
    on = np.abs(h) < HEIGHT_TOL  # the floor
    for _, box in room.boxes():
        local = box.to_local(xz)
        if getattr(box, "shape", "box") == "cylinder":
            c = (np.asarray(box.lo)[[0, 2]] + np.asarray(box.hi)[[0, 2]]) / 2
            inside = np.linalg.norm(local - c, axis=1) <= (box.hi[0] - box.lo[0]) / 2 + slack
        else:
            inside = ((local[:, 0] >= box.lo[0] - slack) & (local[:, 0] <= box.hi[0] + slack)
                      & (local[:, 1] >= box.lo[2] - slack) & (local[:, 1] <= box.hi[2] + slack))
        on |= inside & (np.abs(h - box.hi[1]) < HEIGHT_TOL)
    return on


def test_every_standable_cell_lies_on_a_top_face_of_the_room(rooms):
    for room, _, _, aff in rooms:
        assert aff.num_nodes > 100
        # a cell centre may sit up to half a cell diagonal outside the face it was hit on
        on = _on_part_top(room, aff.nodes[:, [0, 2]], aff.nodes[:, 1], slack=aff.config.cell)
        assert on.all(), aff.nodes[~on][:5]


def test_recorded_surfaces_are_found_with_their_heights(rooms):
    """Every surface in petsSurfaces with room above it for the cat is found at its height."""
    cfg = AffordanceConfig()
    found_any = 0
    for room, stage, _, aff in rooms:
        truth = read_surfaces(stage)
        assert truth, "procedural rooms record their surfaces"
        xz = aff.nodes[:, [0, 2]]
        for s in truth:
            # a surface counts when its interior (less the cat's margin) fits a lying cat and no
            # other recorded surface overhangs it lower than the cat's standing height
            core = s.contains(xz, margin=cfg.margin + aff.config.cell)
            shrunk = (s.size[0] - 2 * cfg.margin) * (s.size[1] - 2 * cfg.margin)
            covered = any(o is not s and o.height > s.height and o.height - s.height < cfg.clearance + 0.05
                          and o.contains(s.centre[None])[0] for o in truth)
            if shrunk < 2 * cfg.min_area or covered or s.name == "floor":
                continue
            mine = core & (np.abs(aff.nodes[:, 1] - s.height) < HEIGHT_TOL)
            inner = np.prod([max(v - 2 * (cfg.margin + aff.config.cell), 0.0) for v in s.size])
            # at least half the interior's cells (cell quantisation loses at most a row per side)
            assert mine.sum() * aff.config.cell ** 2 >= 0.5 * inner, (s.name, s.height, mine.sum(), inner)
            found_any += 1
        floor = np.abs(aff.nodes[:, 1]) < HEIGHT_TOL
        assert floor.sum() * aff.config.cell ** 2 > 0.5 * truth[0].area  # most of the floor is walkable
    assert found_any >= 8  # seats, tables, shelves over the three rooms: the check is not vacuous


def test_graph_edges_obey_walk_and_jump_limits(rooms):
    for _, _, _, aff in rooms:
        cfg = aff.config
        src, dst, kind = aff.edges()
        dh = aff.nodes[dst, 1] - aff.nodes[src, 1]
        dxz = np.linalg.norm(aff.nodes[dst][:, [0, 2]] - aff.nodes[src][:, [0, 2]], axis=1)
        walk, jump = kind == WALK, kind == JUMP
        assert walk.any() and jump.any()
        assert (np.abs(dh[walk]) <= cfg.step + 1e-9).all()
        assert (dxz[walk] <= cfg.cell * np.sqrt(2) * 1.001).all()
        assert (dh[jump] <= cfg.jump_up + 1e-9).all() and (dh[jump] >= -cfg.jump_down - 1e-9).all()
        assert (dxz[jump] <= cfg.jump_reach + 1e-9).all()
        assert (np.abs(dh[jump]) > cfg.step).all()
        # every jump goes between two different surfaces, both ways where both limits allow
        assert (aff.node_region[src[jump]] != aff.node_region[dst[jump]]).all()
    # room 3 has shelf tops above 1.0 m: they must have no jump up from the floor
    _, stage, _, aff = rooms[0]
    src, dst, kind = aff.edges()
    high = [s for s in read_surfaces(stage) if s.height > aff.config.jump_up]
    assert high, "the fixture room lost its high shelves"
    up_from_floor = (kind == JUMP) & (np.abs(aff.nodes[src, 1]) < HEIGHT_TOL)
    assert (aff.nodes[dst[up_from_floor], 1] <= aff.config.jump_up).all()


def test_limits_scale_with_body_length(rooms):
    _, _, query, aff = rooms[0]
    big = build_affordances(query, body_scale=1.2)
    assert big.config.jump_up == pytest.approx(1.2 * aff.config.jump_up)
    assert big.config.clearance == pytest.approx(1.2 * aff.config.clearance)
    src, dst, kind = big.edges()
    dh = big.nodes[dst, 1] - big.nodes[src, 1]
    assert dh[kind == JUMP].max() > aff.config.jump_up  # the 1.1 m shelf tops are in reach of a 0.54 m cat


def test_a_star_routes_are_shortest(rooms):
    """A* (heuristic: straight-line distance) finds routes as short as scipy's Dijkstra."""
    from scipy.sparse.csgraph import dijkstra

    _, _, _, aff = rooms[1]
    rng = np.random.default_rng(0)
    reach = aff.reachable_from(0)
    pairs = rng.choice(np.flatnonzero(reach), size=(6, 2))
    dist = dijkstra(aff._matrix(), indices=pairs[:, 0])
    for (a, b), d in zip(pairs, dist):
        path = aff.route(int(a), int(b))
        assert path[0] == a and path[-1] == b
        cost = sum(aff.cost[aff.indptr[u] + np.flatnonzero(aff.indices[aff.indptr[u]:aff.indptr[u + 1]] == v)[0]]
                   for u, v in zip(path[:-1], path[1:]))
        assert cost == pytest.approx(d[b], rel=1e-6, abs=1e-6)


def test_a_table_top_is_reached_by_a_jump(rooms):
    _, stage, _, aff = rooms[1]
    table = next(s for s in read_surfaces(stage) if "table" in s.name)
    start = aff.nearest_node(np.array([0.0, 0.0, 0.0]))
    goal = aff.nearest_node(np.array([table.centre[0], table.height, table.centre[1]]))
    assert abs(aff.nodes[goal, 1] - table.height) < HEIGHT_TOL
    path = aff.route(start, goal)
    kinds = aff.route_edge_kinds(path)
    assert (kinds == JUMP).sum() >= 1
    assert aff.route_length(path) >= np.linalg.norm(aff.nodes[goal] - aff.nodes[start])


def test_walk_only_routes_never_jump(rooms):
    """Wandering walks (issue 14: the model does not land jumps yet): a walk-only route to the table
    top does not exist, the floor's walk-only reach excludes every furniture top, and walk-only
    routes on the floor use walk edges only."""
    _, stage, _, aff = rooms[1]
    table = next(s for s in read_surfaces(stage) if "table" in s.name)
    start = aff.nearest_node(np.array([0.0, 0.0, 0.0]))
    goal = aff.nearest_node(np.array([table.centre[0], table.height, table.centre[1]]))
    assert aff.route(start, goal, walk_only=True) is None
    walk = aff.reachable_from(start, walk_only=True)
    assert not walk[goal] and aff.reachable_from(start)[goal]
    floor = aff.nodes[start, 1]
    assert np.all(np.abs(aff.nodes[walk, 1] - floor) < 0.06)  # only the floor (steps of a walk edge)
    rng = np.random.default_rng(1)
    for b in rng.choice(np.flatnonzero(walk), 5):
        path = aff.route(start, int(b), walk_only=True)
        assert path is not None and (aff.route_edge_kinds(path) == WALK).all()


def test_affordances_are_cached_with_the_scene(rooms, tmp_path, monkeypatch):
    monkeypatch.setenv("PETS_USD_CACHE_DIR", str(tmp_path))
    _, _, query, aff = rooms[2]
    first, hit1 = cached_affordances(query, "scene-key", 1.0)
    second, hit2 = cached_affordances(query, "scene-key", 1.0)
    other, hit3 = cached_affordances(query, "scene-key", 1.3)
    assert (hit1, hit2, hit3) == (False, True, False)
    for name in ("nodes", "node_region", "indptr", "indices", "cost", "kind"):
        np.testing.assert_array_equal(getattr(first, name), getattr(second, name))
        np.testing.assert_array_equal(getattr(first, name), getattr(aff, name))
    assert second.config == first.config and other.config != first.config


def test_tiled_ray_structure_answers_like_the_whole_mesh(rooms, monkeypatch):
    """Big scenes cast rays per lazily built tile; forcing tiles on a room gives the same answers."""
    import pets_usd.generate.scene_query as sq

    room, stage, query, aff = rooms[1]
    monkeypatch.setattr(sq, "TILE_FACES", 0)
    monkeypatch.setattr(sq, "TILE_TARGET", 300)  # 1 m tiles: faces of the room span many of them
    tiled = SceneQuery(query.scene)
    assert tiled._tiles is not None and tiled._tiles.shape.prod() > 1
    again = build_affordances(tiled)
    for name in ("nodes", "node_region", "indptr", "indices", "kind"):
        np.testing.assert_array_equal(getattr(again, name), getattr(aff, name))
    rng = np.random.default_rng(1)
    pts = np.c_[rng.uniform(-1.5, 1.5, 40), np.zeros(40), rng.uniform(-1.5, 1.5, 40)]
    for p in pts:
        yaw = float(rng.uniform(-np.pi, np.pi))
        assert tiled.check_start(p, yaw) == query.check_start(p, yaw)
        assert tiled.free_distance(p, yaw) == pytest.approx(query.free_distance(p, yaw), abs=1e-9)
