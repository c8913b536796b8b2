"""Support surfaces and clearance in a scene: where a pet can stand.

Ray queries run on trimesh (Embree when ``embreex`` is installed, else its
rtree-backed intersector). A large scene (more than :data:`TILE_FACES` triangles) is split
into x/z tiles whose ray structures are built on first use, so a generation that stays in
part of a big stage builds only the tiles the pet visits.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from pets_usd.core.species.quad import CAT_BODY_LENGTH
from pets_usd.usd.scene import SceneMesh

UP = np.array([0.0, 1.0, 0.0])
TILE_FACES = 200_000  # above this many triangles, ray structures are built per tile, lazily
TILE_TARGET = 50_000  # about this many triangles per tile (tiles are at least 1 m square)


def _bin_tiles(points: np.ndarray, faces: np.ndarray, target: int | None = None, min_size: float = 1.0) -> dict:
    """The arrays of :class:`_Tiles` (:func:`pets_usd.core.geometry.xz_grid.bin_faces`)."""
    from pets_usd.core.geometry.xz_grid import bin_faces

    return bin_faces(points, faces, per_cell=TILE_TARGET if target is None else target, min_size=min_size)


class _Tiles:
    """Faces binned into square x/z tiles (a face in every tile its x/z bounds overlap), with a
    trimesh (and its ray structure) per tile made on first use."""

    def __init__(self, points: np.ndarray, faces: np.ndarray, target: int | None = None, min_size: float = 1.0,
                 binned: dict | None = None):
        import trimesh  # noqa: F401  (imported here so tiles build without a later import cost)

        self.points, self.faces = points, faces
        b = binned if binned is not None else _bin_tiles(points, faces, target, min_size)
        self.origin, self.size, self.shape = b["origin"], float(b["size"]), b["shape"]
        self.face_ids, self.ptr = b["face_ids"], b["ptr"]
        self._meshes: dict[int, tuple] = {}

    def of(self, xz: np.ndarray) -> np.ndarray:
        """Tile index [N] of points (x, z) [N, 2]; -1 outside the grid."""
        i = np.floor((xz - self.origin) / self.size).astype(np.int64)
        ok = (i >= 0).all(1) & (i < self.shape).all(1)
        return np.where(ok, i[:, 0] * self.shape[1] + i[:, 1], -1)

    def overlapping(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Tile indices overlapping the x/z box lo..hi [2]."""
        a = np.clip(np.floor((lo - self.origin) / self.size).astype(np.int64), 0, self.shape - 1)
        b = np.clip(np.floor((hi - self.origin) / self.size).astype(np.int64), 0, self.shape - 1)
        gx, gz = np.meshgrid(np.arange(a[0], b[0] + 1), np.arange(a[1], b[1] + 1), indexing="ij")
        return (gx * self.shape[1] + gz).ravel()

    def mesh(self, t: int):
        """(trimesh of tile ``t``, its global face ids), or None for an empty tile."""
        if t not in self._meshes:
            import trimesh

            ids = self.face_ids[self.ptr[t]:self.ptr[t + 1]]
            if len(ids) == 0:
                self._meshes[t] = None
            else:
                used, inv = np.unique(self.faces[ids].ravel(), return_inverse=True)
                self._meshes[t] = (trimesh.Trimesh(self.points[used], inv.reshape(-1, 3), process=False), ids)
        return self._meshes[t]


@dataclass(frozen=True)
class StartCheck:
    """Whether a start spot is usable, and why not."""

    ok: bool
    support_height: float | None
    problem: str = ""


def _unit_normals(points: np.ndarray, faces: np.ndarray):
    """(triangles [F, 3, 3], cross products [F, 3], their norms [F], unit normals [F, 3] as wound)."""
    tri = points[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(cross, axis=1)
    return tri, cross, norm, cross / np.maximum(norm, 1e-300)[:, None]


def inward_faces(points: np.ndarray, faces: np.ndarray, _parts=None) -> np.ndarray:
    """Bool [F]: the faces of closed parts wound inwards (see :func:`outward_normals`)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    tri, cross, norm, _ = _parts if _parts is not None else _unit_normals(points, faces)
    if len(faces) == 0:
        return np.zeros(0, dtype=bool)
    # parts: connected components of the vertex graph (edges v0-v1, v1-v2 of every face)
    a = np.concatenate([faces[:, 0], faces[:, 1]])
    b = np.concatenate([faces[:, 1], faces[:, 2]])
    graph = coo_matrix((np.ones(len(a), dtype=np.int8), (a, b)), shape=(len(points), len(points)))
    _, vlabel = connected_components(graph, directed=False)
    part = vlabel[faces[:, 0]]
    count = np.bincount(part)
    # signed volume about each part's centre (vertex mean of its faces), from per-face sums:
    # sum det(v0 - c, v1 - c, v2 - c) = sum det(v0, v1, v2) - c . sum cross
    det = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2]))
    centre = np.stack([np.bincount(part, tri[:, :, k].mean(1)) for k in range(3)], 1) / count[:, None]
    sum_cross = np.stack([np.bincount(part, cross[:, k]) for k in range(3)], 1)
    vol = (np.bincount(part, det) - np.einsum("ij,ij->i", centre, sum_cross)) / 6.0
    area = np.bincount(part, 0.5 * norm)
    inward = vol < -1e-3 * area ** 1.5
    return inward[part]


def outward_normals(points: np.ndarray, faces: np.ndarray, inward: np.ndarray | None = None) -> np.ndarray:
    """Unit face normals [F, 3] (zero for degenerate faces), each closed part's turned outwards.

    Scenes come wound either way (a box authored counter-clockwise from inside faces in). The
    faces are split into parts that share vertices; a part enclosing a negative signed volume
    is wound inwards and its normals are flipped. Open parts (a floor plane) enclose no volume
    and keep their winding. ``inward``: :func:`inward_faces` when already known (e.g. cached).
    """
    parts = _unit_normals(points, faces)
    normals = parts[3]
    if len(faces) == 0:
        return normals
    flip = inward_faces(points, faces, parts) if inward is None else np.asarray(inward, dtype=bool)
    normals[flip] *= -1.0
    return normals


class _Structures:
    """What every :class:`SceneQuery` of one scene shares: the trimesh (and its ray structure), the
    tiles (and theirs), the outward normals and the support faces. Built once per scene object
    (:func:`pets_usd.usd.scene_cache.scene_memo`); the arrays that are slow to build (which faces
    are wound inwards, the tile binning) are also stored with the scene cache's entry on disk."""

    def __init__(self, scene: SceneMesh):
        import trimesh

        from pets_usd.usd.scene_cache import derived_arrays

        self.mesh = trimesh.Trimesh(scene.points, scene.faces, process=False)
        self.tiles = None
        if len(scene.faces) > TILE_FACES:
            binned = derived_arrays(scene, f"tiles-{TILE_TARGET}-1", lambda s: _bin_tiles(s.points, s.faces))
            self.tiles = _Tiles(scene.points, scene.faces, binned=binned)
        inward = derived_arrays(scene, "inward-1", lambda s: {"inward": inward_faces(s.points, s.faces)})["inward"]
        self.normals = outward_normals(scene.points, scene.faces, inward)
        self.normals.setflags(write=False)
        self.support = np.flatnonzero(self.normals @ UP > 0.8)


# A point under an open-bottomed shell (a bed or cabinet modelled without its underside) has a
# back face above it like a point inside a closed object; its four horizontal rays decide: inside
# when at least this many first meet a face from behind (a majority vote of ray stabbing, as in
# volumetric mesh repair, Nooruddin & Turk 2003; 3 of 4 leaves one open side, an open shelf).
ENCLOSED_VOTES = 3


@lru_cache(maxsize=1)
def _template_paws() -> np.ndarray:
    """Ground points [4, 3] of the template cat's standing paws (:func:`pets_usd.core.kinematics.legs.rest_ground_points`)."""
    from pets_usd.core.kinematics.legs import leg_chains, rest_ground_points
    from pets_usd.core.species.quad import quad_skeleton

    tpl = quad_skeleton()
    return rest_ground_points(tpl, leg_chains(tpl))


@lru_cache(maxsize=1)
def _template_paw_joints() -> np.ndarray:
    """Paw joints [4, 3] of the template cat standing on a surface at height 0 at the origin, facing +z
    (:func:`pets_usd.core.kinematics.legs.standing_start`, as generation starts it)."""
    from pets_usd.core.kinematics.legs import standing_start
    from pets_usd.core.kinematics.skinning import joint_world_positions
    from pets_usd.core.species.quad import quad_skeleton

    tpl = quad_skeleton()
    root, so3 = standing_start(tpl, np.eye(4))
    return np.asarray(joint_world_positions(tpl, so3[None], root[None]))[0, list(tpl.paw_joints)]


class SceneQuery:
    """Ray and surface queries over a :class:`SceneMesh` (canonical frame).

    Queries of one scene object share their ray structures and normals: a second query (another
    pet, another generation on an unchanged stage) builds none of them again.

    Args:
        scene: the scene triangles.
        body_length: the pet's nose-to-tail-base length (metres); sets clearance volumes.
        height: the pet's standing height (metres).
    """

    def __init__(self, scene: SceneMesh, body_length: float = CAT_BODY_LENGTH, height: float = 0.33):
        from pets_usd.usd.scene_cache import scene_memo

        self.scene = scene
        memo = scene_memo(scene)
        slot = ("scene_query", len(scene.faces) > TILE_FACES, TILE_TARGET)
        shared = memo.get(slot)
        if shared is None:
            shared = memo[slot] = _Structures(scene)
        self.mesh = shared.mesh
        self._tiles = shared.tiles
        self.body_length = body_length
        self.height = height
        self.normals = shared.normals  # unit face normals [F, 3], read-only
        self._support = shared.support

    def cast(self, origins: np.ndarray, directions: np.ndarray, max_distance: float = np.inf):
        """Every hit of each ray: (locations [H, 3], ray index [H], face index [H]), like trimesh's
        ``intersects_location(multiple_hits=True)``. Rays that are not vertical look only
        ``max_distance`` far on a tiled scene (hits further may or may not be reported)."""
        origins = np.asarray(origins, dtype=np.float64)
        directions = np.asarray(directions, dtype=np.float64)
        if self._tiles is None or len(origins) == 0:
            return self.mesh.ray.intersects_location(origins, directions, multiple_hits=True)
        tiles = self._tiles
        vertical = np.abs(directions[:, 1]) > 0.9999
        jobs: dict[int, list] = {}
        vt = tiles.of(origins[:, [0, 2]])
        vr = np.flatnonzero(vertical & (vt >= 0))
        order = vr[np.argsort(vt[vr], kind="stable")]
        keys, starts = np.unique(vt[order], return_index=True)
        for t, rays in zip(keys.tolist(), np.split(order, starts[1:])):
            jobs[t] = list(rays)
        for r in np.flatnonzero(~vertical):
            reach = max_distance if np.isfinite(max_distance) else 1e9
            end = origins[r, [0, 2]] + directions[r, [0, 2]] * reach
            lo, hi = np.minimum(origins[r, [0, 2]], end), np.maximum(origins[r, [0, 2]], end)
            for t in tiles.overlapping(lo, hi):
                jobs.setdefault(int(t), []).append(int(r))
        out_l, out_r, out_f = [np.zeros((0, 3))], [np.zeros(0, np.int64)], [np.zeros(0, np.int64)]
        for t, rays in jobs.items():
            got = tiles.mesh(t)
            if got is None:
                continue
            mesh, ids = got
            rays = np.asarray(rays)
            locs, ri, fi = mesh.ray.intersects_location(origins[rays], directions[rays], multiple_hits=True)
            out_l.append(locs)
            out_r.append(rays[ri])
            out_f.append(ids[fi])
        return np.concatenate(out_l), np.concatenate(out_r), np.concatenate(out_f)

    def first_hits(self, origins: np.ndarray, directions: np.ndarray, max_distance: float = np.inf,
                   min_distance: float = -np.inf) -> tuple[np.ndarray, np.ndarray]:
        """The first face [N] each ray meets further than ``min_distance`` (-1: none) and its distance [N] (inf: none)."""
        origins = np.asarray(origins, dtype=np.float64)
        directions = np.asarray(directions, dtype=np.float64)
        locs, ray, tri = self.cast(origins, directions, max_distance)
        dist = np.full(len(origins), np.inf)
        face = np.full(len(origins), -1)
        if len(ray):
            d = np.einsum("ij,ij->i", locs - origins[ray], directions[ray])
            keep = d > min_distance
            ray, tri, d = ray[keep], tri[keep], d[keep]
            order = np.lexsort((d, ray))
            ray, tri, d = ray[order], tri[order], d[order]
            first = np.r_[True, ray[1:] != ray[:-1]] if len(ray) else np.zeros(0, dtype=bool)
            dist[ray[first]] = d[first]
            face[ray[first]] = tri[first]
        return face, dist

    def enclosed(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """bool [N]: points [N, 3] inside a closed object, and the height [N] of the face above each (nan: none).

        The scene's outward normals (:attr:`normals`; a mesh's own winding may be flipped part by
        part) tell a face met from behind. A point is a candidate when its upward ray first meets an
        upward-facing face from behind; then its downward ray decides: nothing below (under the
        floor) or a face met from behind (the object's underside) is inside; an upward-facing surface
        below (the floor under a shelf, bed or cabinet modelled open at the bottom) leaves it to the
        horizontal rays (:data:`ENCLOSED_VOTES`), so a paw on the floor under a bed is not inside it
        while one inside a bottomless cabinet is.
        """
        n = len(points)
        inside = np.zeros(n, dtype=bool)
        top = np.full(n, np.nan)
        if not n:
            return inside, top
        normals = self.normals
        o = np.asarray(points, dtype=np.float64) + UP * 1e-4

        def first(origins, direction):
            return self.first_hits(origins, np.tile(direction, (len(origins), 1)))

        face, dist = first(o, UP)
        hit = face >= 0
        top[hit] = o[hit, 1] + dist[hit]
        cand = np.flatnonzero(hit & (normals[np.maximum(face, 0)] @ UP > 0.2))
        if not len(cand):
            return inside, top
        below, _ = first(o[cand], -UP)
        closed = (below < 0) | (normals[np.maximum(below, 0)] @ -UP > 0.2)
        inside[cand[closed]] = True
        open_ = cand[~closed]
        if len(open_):
            votes = np.zeros(len(open_), dtype=int)
            for d in (np.array([1.0, 0, 0]), np.array([-1.0, 0, 0]), np.array([0, 0, 1.0]), np.array([0, 0, -1.0])):
                f, _ = first(o[open_], d)
                votes += (f >= 0) & (normals[np.maximum(f, 0)] @ d > 0.0)
            inside[open_[votes >= ENCLOSED_VOTES]] = True
        return inside, top

    def _first_hits(self, origins: np.ndarray, directions: np.ndarray, max_distance: float = np.inf) -> np.ndarray:
        """Distance [N] to the first hit along each ray (inf where none)."""
        return self.first_hits(origins, directions, max_distance, min_distance=1e-6)[1]

    def _inside(self, p: np.ndarray) -> bool:
        """True when an upward ray from ``p`` first meets a face from behind (p is inside a closed object)."""
        locs, ray_idx, tri_idx = self.cast(p[None] + UP * 1e-4, UP[None])
        if not len(tri_idx):
            return False
        first = np.argmin(locs[:, 1])
        return bool(self.normals[tri_idx[first]] @ UP > 0.2)

    def support_height(self, xz: np.ndarray, below: np.ndarray) -> np.ndarray:
        """Height [N] of the highest surface under each (x, z) [N, 2] at or below ``below`` [N] (nan: none)."""
        origins = np.stack([xz[:, 0], below, xz[:, 1]], 1)
        dist = self._first_hits(origins, np.tile(-UP, (len(xz), 1)))
        return np.where(np.isfinite(dist), below - dist, np.nan)

    def check_start(self, position: np.ndarray, yaw: float, tolerance: float = 0.05) -> StartCheck:
        """Is ``position`` [3] (canonical) on a support surface with room for the pet facing ``yaw``?"""
        p = np.asarray(position, dtype=np.float64)
        if self._inside(p):
            return StartCheck(False, None, "inside an obstacle")
        h = self.support_height(p[None, [0, 2]], np.array([p[1] + tolerance]))[0]
        if not np.isfinite(h) or abs(p[1] - h) > tolerance:
            return StartCheck(False, None, "in mid-air (no support surface within %.0f cm below)" % (tolerance * 100))
        fwd = np.array([np.sin(yaw), 0.0, np.cos(yaw)])
        side = np.cross(UP, fwd)
        half = 0.5 * self.body_length
        along = np.linspace(-half, half, 5)
        pts = np.array([[p[0], h, p[2]]]) + along[:, None] * fwd
        # Room above: vertical rays from just above the surface must clear the pet's height.
        up_hits = self._first_hits(pts + UP * 0.02, np.tile(UP, (len(pts), 1)))
        if (up_hits < self.height - 0.02).any():
            return StartCheck(False, h, "inside or under an obstacle (less than %.0f cm of headroom)" % (self.height * 100))
        # Room along the body: horizontal rays at mid-height along and across the heading.
        mid = np.array([p[0], h + 0.5 * self.height, p[2]])
        dirs = np.stack([fwd, -fwd, side, -side])
        scale = self.body_length / CAT_BODY_LENGTH
        # across the body: the template's 8 cm (its mesh is 8.9 cm half-wide), scaled to this body
        reach = np.array([half, half, 0.08 * scale, 0.08 * scale])
        hits = self._first_hits(np.tile(mid, (4, 1)), dirs, float(reach.max()))
        if (hits < reach).any():
            return StartCheck(False, h, "too close to an obstacle for the pet's body")
        # Support under the paws: the whole footprint must stand on the same surface: the body's
        # line and the four paws where a pet stands (the template's rest wrists and ankles,
        # legs.rest_ground_points, scaled to this body), a paw beside the line included.
        paws = _template_paws() * scale  # [4, 3]: x across, z along the body
        foot = np.array([p[0], h, p[2]]) + np.concatenate([np.array([[0.6 * half], [-0.6 * half]]) * fwd,
                                                           paws[:, :1] * side + paws[:, 2:] * fwd])
        under = self.support_height(foot[:, [0, 2]], foot[:, 1] + tolerance)
        if not np.isfinite(under).all() or (np.abs(under - h) > 0.03).any():
            return StartCheck(False, h, "the pet's footprint does not fit on the surface")
        # the paws themselves clear of furniture (what a generated motion is measured by): a seat's
        # footprint can fit beside an armchair's arm that the paw joints, above and beside it, are in
        joints = _template_paw_joints() * scale  # [4, 3]: x across, y above the surface, z along the body
        paws_at = np.array([p[0], h, p[2]]) + joints[:, :1] * side + joints[:, 1:2] * UP + joints[:, 2:] * fwd
        if self.enclosed(paws_at)[0].any():
            return StartCheck(False, h, "so close to an obstacle that a paw would stand inside it")
        return StartCheck(True, float(h))

    def free_distance(self, position: np.ndarray, yaw: float, max_distance: float = 3.0) -> float:
        """How far (metres, at most ``max_distance``) the pet can go straight ahead at mid-body height."""
        fwd = np.array([np.sin(yaw), 0.0, np.cos(yaw)])
        side = np.cross(UP, fwd)
        mid = np.asarray(position, dtype=np.float64) + UP * (0.5 * self.height)
        origins = np.stack([mid, mid + 0.06 * side, mid - 0.06 * side, mid - UP * 0.3 * self.height])
        hits = self._first_hits(origins, np.tile(fwd, (len(origins), 1)), max_distance)
        return float(min(hits.min(), max_distance))

    def candidate_starts(self, count: int, rng: np.random.Generator, tries: int = 4000) -> np.ndarray:
        """Up to ``count`` valid start spots [N, 4] (x, y, z, yaw), area-weighted over support surfaces."""
        tris = self.mesh.triangles[self._support]
        if len(tris) == 0:
            return np.zeros((0, 4))
        area = self.mesh.area_faces[self._support]
        pick = rng.choice(len(tris), size=tries, p=area / area.sum())
        u, v = rng.random(tries), rng.random(tries)
        flip = u + v > 1
        u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
        t = tris[pick]
        pts = t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])
        yaws = rng.uniform(-np.pi, np.pi, tries)
        out = []
        for p, yaw in zip(pts, yaws):
            check = self.check_start(p, yaw)
            if check.ok:
                out.append([p[0], check.support_height, p[2], yaw])
                if len(out) >= count:
                    break
        return np.array(out).reshape(-1, 4)

    def nearest_valid(self, position: np.ndarray, yaw: float, rng: np.random.Generator) -> np.ndarray | None:
        """The valid start spot [4] nearest to ``position`` (searched over sampled candidates)."""
        cands = self.candidate_starts(64, rng)
        if len(cands) == 0:
            return None
        return cands[np.argmin(np.linalg.norm(cands[:, :3] - position, axis=1))]
