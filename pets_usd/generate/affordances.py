"""Where a pet can stand, sit or lie in a scene, and how it gets from one spot to another.

From the scene triangles (canonical frame: Y-up, metres, read from any stage by
:mod:`pets_usd.usd.scene`) this builds

- a layered height map: at every cell of an x/z grid, every upward-facing surface under a
  vertical ray, with the clearance above it (the distance to the next face above) and whether a
  steep face (a wall, a chair back, a table leg) stands in the pet's body height over it;
- *surfaces*: the connected regions of cells a pet can stand on (room for its body above, room
  for its footprint around), walked between neighbouring cells that differ by at most a step —
  the floor, seats, beds, table tops, shelves, steps, each with its height and area;
- a *reachability graph* over those cells: walk edges between neighbouring cells of a surface,
  and jump edges between the edges of two surfaces up to :attr:`AffordanceConfig.jump_up` up
  and :attr:`AffordanceConfig.jump_down` down (1 m and 1.5 m for a 0.45 m cat, scaled by
  ``Skeleton.body_scale``) within a horizontal leap.

The ray casts reuse :class:`pets_usd.generate.scene_query.SceneQuery` (one ray structure per
scene). :func:`cached_affordances` stores the result beside the scene geometry cache, keyed on
the stage's content (:func:`pets_usd.usd.scene_cache.stage_key`) and the pet's size.
"""

from __future__ import annotations

import functools
import hashlib
import heapq
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from pets_usd.generate.scene_query import SceneQuery

__all__ = ["AffordanceConfig", "Affordances", "Surface", "build_affordances", "cached_affordances"]

WALK, JUMP = 0, 1
_VERSION = "1"


@dataclass(frozen=True)
class AffordanceConfig:
    """Sizes of the affordance analysis, for a 0.45 m cat; :meth:`scaled` scales them to a body.

    Attributes:
        cell: grid spacing (metres); not scaled (it is the map's resolution).
        step: the most a pet walks up or down between neighbouring cells without jumping.
        clearance: free height above a surface the pet needs to stand there (its standing height).
        margin: distance from the pet's centre to an edge or obstacle it keeps (half its body width
            plus a paw).
        jump_up: highest jump up (metres of height gained).
        jump_down: deepest jump down.
        jump_reach: longest horizontal distance of a jump (take-off edge to landing cell).
        jump_penalty: extra route cost of a jump (metres), so routes walk where walking is as short.
        min_area: smallest surface (m^2) kept: a lying cat's footprint.
    """

    cell: float = 0.05
    step: float = 0.06
    clearance: float = 0.30
    margin: float = 0.075
    jump_up: float = 1.0
    jump_down: float = 1.5
    jump_reach: float = 0.8
    jump_penalty: float = 0.5
    min_area: float = 0.06

    def scaled(self, body_scale: float) -> "AffordanceConfig":
        """Every length (not the cell) multiplied by ``body_scale``; areas by its square."""
        s = float(body_scale)
        return AffordanceConfig(self.cell, self.step * s, self.clearance * s, self.margin * s, self.jump_up * s,
                                self.jump_down * s, self.jump_reach * s, self.jump_penalty * s, self.min_area * s * s)


@dataclass(frozen=True)
class Surface:
    """One connected standable region.

    Attributes:
        index: region id (``Affordances.node_region`` values).
        height: median height of its cells (metres, canonical).
        area: m^2 of its cells.
        centre: [3] the cell nearest to the cells' mean (x, height, z).
        lo, hi: [2] x/z bounds.
    """

    index: int
    height: float
    area: float
    centre: np.ndarray
    lo: np.ndarray
    hi: np.ndarray


@dataclass
class Affordances:
    """Standable cells (graph nodes), their surfaces and the reachability graph (canonical frame).

    Attributes:
        config: the (scaled) sizes used.
        nodes: [N, 3] cell centres on their surface (x, height, z).
        node_cell: [N, 2] grid indices (ix, iz).
        node_region: [N] surface index.
        indptr, indices, cost, kind: the directed graph in CSR form (edge ``kind`` WALK or JUMP,
            ``cost`` metres incl. the jump penalty).
        bounds: [2, 3] scene bounds (canonical).
    """

    config: AffordanceConfig
    nodes: np.ndarray
    node_cell: np.ndarray
    node_region: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    cost: np.ndarray
    kind: np.ndarray
    bounds: np.ndarray
    _tree: object = field(default=None, repr=False, compare=False)

    # ------------------------------------------------------------------ surfaces
    @property
    def num_nodes(self) -> int:
        return len(self.nodes)

    def surfaces(self) -> list[Surface]:
        """Every surface, highest area first."""
        out = []
        cell_area = self.config.cell ** 2
        for r in np.unique(self.node_region):
            ids = np.flatnonzero(self.node_region == r)
            pts = self.nodes[ids]
            mean = pts.mean(0)
            centre = pts[np.argmin(np.linalg.norm(pts[:, [0, 2]] - mean[[0, 2]], axis=1))]
            out.append(Surface(int(r), float(np.median(pts[:, 1])), len(ids) * cell_area, centre,
                               pts[:, [0, 2]].min(0), pts[:, [0, 2]].max(0)))
        return sorted(out, key=lambda s: -s.area)

    def edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(source [E], target [E], kind [E]) of every edge."""
        src = np.repeat(np.arange(self.num_nodes), np.diff(self.indptr))
        return src, self.indices, self.kind

    # ------------------------------------------------------------------ lookups
    def _kdtree(self):
        if self._tree is None:
            from scipy.spatial import cKDTree

            self._tree = cKDTree(self.nodes)
        return self._tree

    def nearest_node(self, point: np.ndarray, among: np.ndarray | None = None) -> int:
        """Index of the node nearest (3D) to ``point`` [3], optionally only ``among`` (a bool mask [N])."""
        p = np.asarray(point, dtype=np.float64)
        if among is None:
            return int(self._kdtree().query(p)[1])
        ids = np.flatnonzero(among)
        if len(ids) == 0:
            raise ValueError("no node to choose from")
        return int(ids[np.argmin(np.linalg.norm(self.nodes[ids] - p, axis=1))])

    def node_at(self, point: np.ndarray, tolerance: float) -> int | None:
        """The node under ``point`` [3]: in its cell or a neighbour, at most ``tolerance`` above or below it."""
        p = np.asarray(point, dtype=np.float64)
        near = self._kdtree().query_ball_point(p, r=max(tolerance, 1.5 * self.config.cell))
        best, best_d = None, np.inf
        for i in near:
            q = self.nodes[i]
            dh = abs(q[1] - p[1])
            dxz = np.hypot(q[0] - p[0], q[2] - p[2])
            if dh <= tolerance and dxz <= 1.5 * self.config.cell and dxz + dh < best_d:
                best, best_d = int(i), dxz + dh
        return best

    def reachable_from(self, node: int, walk_only: bool = False) -> np.ndarray:
        """Bool mask [N] of the nodes a route from ``node`` reaches (``walk_only``: without jumps)."""
        from scipy.sparse.csgraph import breadth_first_order

        order = breadth_first_order(self._matrix(walk_only), node, directed=True, return_predecessors=False)
        mask = np.zeros(self.num_nodes, dtype=bool)
        mask[order] = True
        return mask

    def _matrix(self, walk_only: bool = False):
        from scipy.sparse import csr_matrix

        weight = np.where(self.kind == JUMP, 0.0, self.cost + 1e-9) if walk_only else self.cost + 1e-9
        m = csr_matrix((weight, self.indices, self.indptr), shape=(self.num_nodes, self.num_nodes))
        m.eliminate_zeros()
        return m

    # ------------------------------------------------------------------ routes
    @functools.cached_property
    def _adjacency(self) -> tuple[list, list, list]:
        """(indptr, indices, cost) as Python lists: :meth:`route` is a Python loop over them."""
        return self.indptr.tolist(), self.indices.tolist(), self.cost.tolist()

    @functools.cached_property
    def _kinds(self) -> list:
        return self.kind.tolist()

    def route(self, start: int, goal: int, walk_only: bool = False) -> list[int] | None:
        """A* over the graph from node ``start`` to node ``goal``: the node list, or None when unreachable
        (``walk_only``: no jump edges).

        The heuristic is the straight-line distance, which never exceeds a route's cost (every edge
        costs at least its length), so the route found is a shortest one.
        """
        if start == goal:
            return [start]
        indptr, indices, cost = self._adjacency
        kind = self._kinds if walk_only else None
        target = self.nodes[goal]
        h = np.linalg.norm(self.nodes - target, axis=1).tolist()  # every node's heuristic at once
        g = {start: 0.0}
        came: dict[int, int] = {}
        heap = [(float(np.linalg.norm(self.nodes[start] - target)), 0.0, start)]
        closed = set()
        inf = float("inf")
        while heap:
            _, gc, u = heapq.heappop(heap)
            if u == goal:
                path = [u]
                while u in came:
                    u = came[u]
                    path.append(u)
                return path[::-1]
            if u in closed:
                continue
            closed.add(u)
            for e in range(indptr[u], indptr[u + 1]):
                if kind is not None and kind[e] == JUMP:
                    continue
                v, nv = indices[e], gc + cost[e]
                if nv < g.get(v, inf):
                    g[v] = nv
                    came[v] = u
                    heapq.heappush(heap, (nv + h[v], nv, v))
        return None

    def route_length(self, path: list[int]) -> float:
        """Geometric length (metres, 3D, no jump penalty) of a node route."""
        if len(path) < 2:
            return 0.0
        return float(np.linalg.norm(np.diff(self.nodes[path], axis=0), axis=1).sum())

    def route_edge_kinds(self, path: list[int]) -> np.ndarray:
        """Kind (WALK/JUMP) [len(path) - 1] of each step of a route."""
        out = np.zeros(max(len(path) - 1, 0), dtype=np.int8)
        for k, (u, v) in enumerate(zip(path[:-1], path[1:])):
            lo, hi = self.indptr[u], self.indptr[u + 1]
            hit = np.flatnonzero(self.indices[lo:hi] == v)
            out[k] = self.kind[lo + hit[0]] if len(hit) else WALK
        return out

    # ------------------------------------------------------------------ storage
    def save(self, path: Path) -> None:
        with open(path, "wb") as fh:
            np.savez(fh, config=json.dumps(asdict(self.config)), nodes=self.nodes, node_cell=self.node_cell,
                     node_region=self.node_region, indptr=self.indptr, indices=self.indices, cost=self.cost,
                     kind=self.kind, bounds=self.bounds)

    @staticmethod
    def load(path: Path) -> "Affordances":
        with np.load(path, allow_pickle=False) as d:
            cfg = AffordanceConfig(**json.loads(str(d["config"])))
            return Affordances(cfg, d["nodes"], d["node_cell"], d["node_region"], d["indptr"], d["indices"],
                               d["cost"], d["kind"], d["bounds"])


# ---------------------------------------------------------------------- building


def _layers(query: SceneQuery, xs: np.ndarray, zs: np.ndarray, top: float):
    """Per cell, the upward-facing hits under a vertical ray (highest first) and the clearance above each.

    Returns (heights [nx, nz, L], clearance [nx, nz, L]) with NaN where a cell has fewer layers.
    """
    gx, gz = np.meshgrid(xs, zs, indexing="ij")
    origins = np.stack([gx.ravel(), np.full(gx.size, top), gz.ravel()], 1)
    dirs = np.tile([0.0, -1.0, 0.0], (len(origins), 1))
    locs, ray_idx, tri_idx = query.cast(origins, dirs)
    ny = query.normals[tri_idx, 1] if len(tri_idx) else np.zeros(0)
    y = locs[:, 1] if len(locs) else np.zeros(0)
    order = np.lexsort((-y, ray_idx))
    ray_idx, y, ny = ray_idx[order], y[order], ny[order]
    # clearance: distance to the previous (higher) hit on the same ray, inf for the first
    first = np.ones(len(ray_idx), dtype=bool)
    first[1:] = ray_idx[1:] != ray_idx[:-1]
    above = np.where(first, np.inf, np.r_[np.inf, y[:-1]])
    up = ny > 0.8
    ray_idx, y, clr = ray_idx[up], y[up], (above - y)[up]
    # merge coincident up-facing hits of one ray (e.g. stacked boxes): keep the upper one
    if len(ray_idx):
        start = np.r_[True, ray_idx[1:] != ray_idx[:-1]]
        rank = np.arange(len(ray_idx)) - np.maximum.accumulate(np.where(start, np.arange(len(ray_idx)), 0))
    else:
        rank = np.zeros(0, dtype=np.int64)
    depth = int(rank.max()) + 1 if len(rank) else 1
    heights = np.full((gx.size, depth), np.nan)
    clearance = np.full((gx.size, depth), np.nan)
    heights[ray_idx, rank] = y
    clearance[ray_idx, rank] = clr
    return heights.reshape(*gx.shape, depth), clearance.reshape(*gx.shape, depth)


def _steep_occupancy(query: SceneQuery, x0: float, z0: float, shape: tuple[int, int], cell: float,
                     y0: float, ny: int) -> np.ndarray:
    """Voxels [nx, nz, ny] (cell x cell x cell) that a steep (non-upward) face passes through.

    Faces are sampled at half a cell so no voxel they cross is skipped.
    """
    occ = np.zeros((*shape, ny), dtype=bool)
    steep = np.flatnonzero(np.abs(query.normals[:, 1]) <= 0.8)
    if len(steep) == 0:
        return occ
    tri = query.mesh.vertices[query.mesh.faces[steep]]
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    n = np.ceil(np.maximum(np.linalg.norm(e1, axis=1), np.linalg.norm(e2, axis=1)) / (0.5 * cell)).astype(np.int64) + 1
    n = np.minimum(n, 400)
    # barycentric grid of (n+1)(n+2)/2 points per face
    counts = (n + 1) * (n + 2) // 2
    face = np.repeat(np.arange(len(tri)), counts)
    local = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    nn = n[face]
    # row i holds nn + 1 - i points: invert local -> (i, j)
    row_start = lambda i: i * (nn + 1) - i * (i - 1) // 2  # noqa: E731
    i = np.floor(((2 * nn + 3) - np.sqrt((2 * nn + 3) ** 2 - 8 * local)) / 2).astype(np.int64)
    i = np.clip(i, 0, nn)
    i = np.where(row_start(i) > local, i - 1, i)
    i = np.where(row_start(i + 1) <= local, i + 1, i)
    j = local - row_start(i)
    u, v = i / nn, j / nn
    pts = tri[face, 0] + u[:, None] * e1[face] + v[:, None] * e2[face]
    ix = np.floor((pts[:, 0] - x0) / cell).astype(np.int64)
    iz = np.floor((pts[:, 2] - z0) / cell).astype(np.int64)
    iy = np.floor((pts[:, 1] - y0) / cell).astype(np.int64)
    ok = (ix >= 0) & (ix < shape[0]) & (iz >= 0) & (iz < shape[1]) & (iy >= 0) & (iy < ny)
    occ[ix[ok], iz[ok], iy[ok]] = True
    return occ


def _shift(a: np.ndarray, dx: int, dz: int, fill) -> np.ndarray:
    """``out[i, k] = a[i + dx, k + dz]`` (``fill`` outside)."""
    out = np.full_like(a, fill)
    nx, nz = a.shape[:2]
    xs, xd = slice(max(dx, 0), nx + min(dx, 0)), slice(max(-dx, 0), nx - max(dx, 0))
    zs, zd = slice(max(dz, 0), nz + min(dz, 0)), slice(max(-dz, 0), nz - max(dz, 0))
    out[xd, zd] = a[xs, zs]
    return out


def build_affordances(query: SceneQuery, config: AffordanceConfig | None = None, body_scale: float = 1.0) -> Affordances:
    """Surfaces and reachability graph of the scene behind ``query``.

    Args:
        query: the scene's ray queries (its triangles are the scene).
        config: sizes for a 0.45 m cat (default :class:`AffordanceConfig`); scaled by ``body_scale``.
        body_scale: the pet's ``Skeleton.body_scale``.
    """
    cfg = (config or AffordanceConfig()).scaled(body_scale)
    lo, hi = query.scene.bounds()
    c = cfg.cell
    xs = np.arange(lo[0] + c / 2, hi[0], c)
    zs = np.arange(lo[2] + c / 2, hi[2], c)
    if len(xs) == 0 or len(zs) == 0:
        xs, zs = np.array([(lo[0] + hi[0]) / 2]), np.array([(lo[2] + hi[2]) / 2])
    x0, z0 = xs[0] - c / 2, zs[0] - c / 2
    H, C = _layers(query, xs, zs, hi[1] + 1.0)
    L = H.shape[2]
    # steep faces within the body's height above a surface block it
    ny = int(np.ceil((hi[1] - lo[1]) / c)) + 2
    occ = _steep_occupancy(query, x0, z0, (len(xs), len(zs)), c, lo[1], ny)
    csum = np.concatenate([np.zeros((*occ.shape[:2], 1), np.int32), np.cumsum(occ, axis=2, dtype=np.int32)], axis=2)
    free = np.isfinite(H) & (C >= cfg.clearance)
    for layer in range(L):
        h = H[..., layer]
        a = np.clip(np.floor((np.nan_to_num(h) + cfg.step - lo[1]) / c).astype(np.int64), 0, ny)
        b = np.clip(np.floor((np.nan_to_num(h) + cfg.clearance - lo[1]) / c).astype(np.int64) + 1, 0, ny)
        gi, gk = np.indices(h.shape)
        blocked = csum[gi, gk, b] - csum[gi, gk, a] > 0
        free[..., layer] &= ~blocked
    # room for the footprint: every cell within the margin has a free surface at the same level
    r = int(np.ceil(cfg.margin / c))
    offsets = [(dx, dz) for dx in range(-r, r + 1) for dz in range(-r, r + 1) if (dx * dx + dz * dz) * c * c <= cfg.margin ** 2]
    keep = free.copy()
    Hf = np.where(free, H, np.nan)
    for dx, dz in offsets:
        if dx == 0 and dz == 0:
            continue
        hs = _shift(Hf, dx, dz, np.nan)
        ok = np.zeros_like(keep)
        for l2 in range(L):
            ok |= np.abs(hs[..., l2:l2 + 1] - H) <= cfg.step
        keep &= ok
    # nodes and walk edges (8-neighbourhood, same level)
    ids = np.full(keep.shape, -1, dtype=np.int64)
    ids[keep] = np.arange(int(keep.sum()))
    ix, iz, il = np.nonzero(keep)
    nodes = np.stack([xs[ix], H[ix, iz, il], zs[iz]], 1)
    room = C[ix, iz, il]
    src, dst = [], []
    for dx, dz in ((1, 0), (0, 1), (1, 1), (1, -1)):
        hs = _shift(np.where(keep, H, np.nan), dx, dz, np.nan)
        ids_s = _shift(ids, dx, dz, -1)
        for l1 in range(L):
            for l2 in range(L):
                m = keep[..., l1] & (ids_s[..., l2] >= 0) & (np.abs(hs[..., l2] - H[..., l1]) <= cfg.step)
                a, b = ids[..., l1][m], ids_s[..., l2][m]
                src += [a, b]
                dst += [b, a]
    src = np.concatenate(src) if src else np.zeros(0, np.int64)
    dst = np.concatenate(dst) if dst else np.zeros(0, np.int64)
    region = _components(len(nodes), src, dst)
    # drop surfaces smaller than a lying cat
    sizes = np.bincount(region, minlength=region.max() + 1 if len(region) else 0) * c * c
    good = sizes[region] >= cfg.min_area if len(region) else np.zeros(0, bool)
    remap = np.full(len(nodes), -1, dtype=np.int64)
    remap[good] = np.arange(int(good.sum()))
    e_ok = good[src] & good[dst]
    src, dst = remap[src[e_ok]], remap[dst[e_ok]]
    nodes, region, room = nodes[good], region[good], room[good]
    node_cell = np.stack([ix, iz], 1)[good]
    _, region = np.unique(region, return_inverse=True)
    kind = np.zeros(len(src), dtype=np.int8)
    jsrc, jdst = _jump_edges(nodes, room, region, node_cell, src, dst, cfg)
    src = np.concatenate([src, jsrc])
    dst = np.concatenate([dst, jdst])
    kind = np.concatenate([kind, np.full(len(jsrc), JUMP, dtype=np.int8)])
    length = np.linalg.norm(nodes[dst] - nodes[src], axis=1) if len(src) else np.zeros(0)
    cost = length + np.where(kind == JUMP, cfg.jump_penalty, 0.0)
    order = np.lexsort((dst, src))
    src, dst, cost, kind = src[order], dst[order], cost[order], kind[order]
    indptr = np.r_[0, np.cumsum(np.bincount(src, minlength=len(nodes)))].astype(np.int64)
    return Affordances(cfg, nodes, node_cell.astype(np.int64), region.astype(np.int64), indptr,
                       dst.astype(np.int64), cost, kind, np.stack([lo, hi]))


def _components(n: int, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    if n == 0:
        return np.zeros(0, dtype=np.int64)
    g = coo_matrix((np.ones(len(src)), (src, dst)), shape=(n, n))
    return connected_components(g, directed=False)[1].astype(np.int64)


def _jump_edges(nodes, room, region, node_cell, src, dst, cfg: AffordanceConfig) -> tuple[np.ndarray, np.ndarray]:
    """Jump edges from the rim of each surface to the nearest rim cell of every other surface in reach.

    A rim cell has fewer than 8 walk neighbours. An edge a -> b exists when b is within
    ``jump_reach`` horizontally and ``-jump_down <= h_b - h_a <= jump_up`` with the height change
    more than a step (smaller changes are walked), and the lower end has room above it for the pet
    at the upper end's height (no jumping up through a table top from under it). The flight's
    sideways path is not ray-checked.
    """
    from scipy.spatial import cKDTree

    if len(nodes) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    degree = np.bincount(src, minlength=len(nodes))
    rim = np.flatnonzero(degree < 8)
    # thin the rim to about one cell in three along it: jumps do not need every rim cell
    rim = rim[(node_cell[rim, 0] + node_cell[rim, 1]) % 3 == 0] if len(rim) > 3000 else rim
    out_s, out_d = [], []
    for r in np.unique(region[rim]):
        target = rim[region[rim] == r]
        tree = cKDTree(nodes[target][:, [0, 2]])
        others = rim[region[rim] != r]
        if len(others) == 0:
            continue
        d, k = tree.query(nodes[others][:, [0, 2]], k=1, distance_upper_bound=cfg.jump_reach)
        hit = np.isfinite(d)
        a, b = others[hit], target[k[hit]]
        dh = nodes[b, 1] - nodes[a, 1]
        low_room = np.where(dh > 0, room[a], room[b])
        ok = (dh <= cfg.jump_up) & (dh >= -cfg.jump_down) & (np.abs(dh) > cfg.step)
        ok &= low_room >= np.abs(dh) + cfg.clearance
        out_s.append(a[ok])
        out_d.append(b[ok])
    if not out_s:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    return np.concatenate(out_s).astype(np.int64), np.concatenate(out_d).astype(np.int64)


# ---------------------------------------------------------------------- caching


def affordance_key(scene_key: str, config: AffordanceConfig, body_scale: float) -> str:
    """Cache key of the affordances of a scene (its geometry cache key) for a pet of ``body_scale``."""
    h = hashlib.sha256(f"{_VERSION}:{scene_key}:{json.dumps(asdict(config))}:{body_scale:.6f}".encode())
    return h.hexdigest()[:32]


def cached_affordances(query: SceneQuery, scene_key: str | None, body_scale: float = 1.0,
                       config: AffordanceConfig | None = None) -> tuple[Affordances, bool]:
    """Affordances of ``query``'s scene and whether they came from the cache.

    Args:
        query: the scene's ray queries.
        scene_key: :func:`pets_usd.usd.scene_cache.stage_key` of the stage (None: no caching).
        body_scale: the pet's ``Skeleton.body_scale``.
        config: sizes for a 0.45 m cat.
    """
    from pets_usd.core.io import atomic_path
    from pets_usd.usd.scene_cache import cache_dir

    config = config or AffordanceConfig()
    if scene_key is None:
        return build_affordances(query, config, body_scale), False
    path = cache_dir() / f"{affordance_key(scene_key, config, body_scale)}.affordances.npz"
    if path.exists():
        try:
            return Affordances.load(path), True
        except (OSError, ValueError, KeyError, TypeError):
            pass  # a damaged entry is rebuilt
    aff = build_affordances(query, config, body_scale)
    try:
        with atomic_path(path, force=True) as tmp:
            aff.save(tmp)
    except OSError:
        pass  # a read-only cache folder only costs speed
    return aff, False
