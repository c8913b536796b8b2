"""The model's conditions from a scene and a start pose: P_bg, P_limb, D_fg and the start frame.

One implementation shared by the dataset (training) and the generator
(inference), so the model sees the same thing in both.

The *start frame* is gravity-aligned: origin at the start root position,
rotated by the start heading (yaw about +Y) only. P_bg and the root poses G_t
are expressed in it, which makes the model invariant to where and which way a
clip starts.

*Body units* (``ConditionConfig.body_units``): every length the model sees (P_bg, P_limb,
D_fg, root translations, the goal, the history) is divided by the pet's
:func:`~pets_usd.core.kinematics.retarget.motion_scale` (``Skeleton.body_scale``, body length /
the template's 0.45 m, times its legs' length over the template's at that body length), so a
0.3 m and a 0.8 m cat see the same template-sized world and the model's output is scaled back
to the pet's size and legs.
:func:`to_body_units` / :func:`from_body_units` are the one place this scaling happens.

The *history* is the root poses of the ``history_frames`` frames before the clip's first
frame, in the start frame (oldest first); a clip with no past repeats its start pose (the
corpus starts standing). The *goal* is where the clip should end (its last root position,
start frame), the heading there (sin, cos of its yaw in the start frame) and the behaviour
label there; ``goal_mask`` 0 means "no goal" (wander).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from pets_usd.core.geometry.rotations import yaw_matrix, yaw_of
from pets_usd.core.geometry.se3 import invert_rigid, make_rigid, transform_points
from pets_usd.core.kinematics.retarget import motion_scale
from pets_usd.core.species.template import CatTemplate
from pets_usd.usd.scene import SceneMesh


@dataclass(frozen=True)
class ConditionConfig:
    """How conditions are sampled.

    Attributes:
        n_bg: background points sampled area-weighted from the scene.
        n_limb: limb vertices of the pet's rest mesh.
        radius: background triangles within this horizontal distance (metres) of the start are sampled.
        body_units: lengths in units of the pet's body scale (see the module docstring).
        history_frames: root poses before the clip given as its history (0 = none).
        near_share: share of P_bg drawn within ``near_radius`` of the start (denser where the paws
            touch; 0 = uniform over the crop).
        near_radius: that radius for the template cat (metres; scaled by the body scale).
    """

    n_bg: int = 2048
    n_limb: int = 256
    radius: float = 3.0
    body_units: bool = False
    history_frames: int = 0
    near_share: float = 0.0
    near_radius: float = 0.6


def sample_background(pts: np.ndarray, faces: np.ndarray, centre: np.ndarray, config: "ConditionConfig",
                      scale: float, rng: np.random.Generator) -> np.ndarray:
    """P_bg in world coordinates [n_bg, 3]: area-weighted over the cropped triangles, with
    ``near_share`` of the points within ``near_radius`` x ``scale`` (horizontally) of ``centre``,
    where the paws are (rejection from an 8x oversample; any shortfall is filled with far points).
    """
    return _near_and_far(lambda count: sample_surface(pts, faces, count, rng), centre, config, scale)


def _near_and_far(draw, centre: np.ndarray, config: "ConditionConfig", scale: float) -> np.ndarray:
    """``config.n_bg`` points from ``draw(count) -> [count, 3]``, ``near_share`` of them near ``centre``."""
    n_near = int(round(config.n_bg * config.near_share))
    if n_near == 0:
        return draw(config.n_bg)
    cand = draw(8 * n_near)
    d = cand[:, [0, 2]] - centre[[0, 2]]
    near = cand[np.einsum("ij,ij->i", d, d) < (config.near_radius * scale) ** 2][:n_near]
    return np.concatenate([near, draw(config.n_bg - len(near))])


def to_body_units(poses: np.ndarray, scale: float) -> np.ndarray:
    """Root poses [..., 4, 4] with their translation divided by the body scale (a copy)."""
    out = np.array(poses, dtype=np.float64, copy=True)
    out[..., :3, 3] /= scale
    return out


def from_body_units(poses: np.ndarray, scale: float) -> np.ndarray:
    """Inverse of :func:`to_body_units`: translations multiplied by the body scale (a copy).

    Example:
        >>> g = np.eye(4)[None].copy(); g[0, :3, 3] = [0.2, 0.0, 0.4]
        >>> bool(np.allclose(from_body_units(to_body_units(g, 2.0), 2.0), g))
        True
    """
    out = np.array(poses, dtype=np.float64, copy=True)
    out[..., :3, 3] *= scale
    return out


def history_in_start_frame(past: np.ndarray, start_pose: np.ndarray, frames: int) -> np.ndarray:
    """The last ``frames`` poses of ``past`` [P, 4, 4] (world, P may be 0) in the start frame [frames, 4, 4].

    Missing frames repeat the oldest pose available (the start pose when there is no past).
    """
    past = np.asarray(past, dtype=np.float64).reshape(-1, 4, 4)[-frames:] if frames else np.zeros((0, 4, 4))
    if len(past) < frames:
        pad = past[:1] if len(past) else start_pose[None]
        past = np.concatenate([np.repeat(pad, frames - len(past), 0), past])
    return invert_rigid(start_frame(start_pose))[None] @ past


def start_frame(start_pose: np.ndarray) -> np.ndarray:
    """Gravity-aligned frame [4, 4] at the start: the start position, rotated by its yaw only."""
    return make_rigid(yaw_matrix(np.asarray(yaw_of(start_pose[:3, :3]))), start_pose[:3, 3])


def sample_surface(points: np.ndarray, faces: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """Area-weighted uniform samples [count, 3] on triangles."""
    tri = points[faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    return _sample_weighted(lambda pick: tri[pick], _area_weights(area), count, rng)


def _area_weights(area: np.ndarray) -> np.ndarray:
    """The cumulative distribution [F] of picking each triangle, area-weighted: what
    ``Generator.choice(F, p=area / area.sum())`` searches (its ``p.cumsum()`` normalised by the last
    value), made once for several draws."""
    total = area.sum()
    if not total > 0:
        raise ValueError("scene triangles have no area")
    cdf = (area / total).cumsum()
    cdf /= cdf[-1]
    return cdf


def _sample_weighted(triangles, cdf: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` points on triangles drawn by the distribution ``cdf`` (``triangles(pick) -> [count, 3, 3]``).

    The picks are ``Generator.choice``'s with the same probabilities (one uniform draw a pick,
    searched in the distribution), so the draws are the same as with it.
    """
    u = rng.random(count)
    order = np.argsort(u)  # sorted keys search faster (each starts from the last one's answer); same picks
    pick = np.empty(count, dtype=np.int64)
    pick[order] = cdf.searchsorted(u[order], side="right")
    u, v = rng.random(count), rng.random(count)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    t = triangles(pick)
    return t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])


class _ScenePrep:
    """What :func:`build_conditions` needs of a scene whatever the start: per-face areas, the vertices'
    x/z and an x/z grid of the faces. Made once per scene object (kept with it, see
    :func:`pets_usd.usd.scene_cache.scene_memo`; the areas and the grid are also stored with the scene
    cache's entry), so chained clips on one scene share it. Every value is computed as the per-crop
    functions (:func:`crop_near`, :func:`sample_background`, :func:`distance_to_scene`) compute it,
    so the conditions are bit-identical to theirs."""

    def __init__(self, scene: SceneMesh):
        from pets_usd.usd.scene_cache import derived_arrays

        self.points, self.faces = scene.points, scene.faces
        self.area = derived_arrays(scene, "face-area-1", _face_areas)["area"]
        self.columns = [np.ascontiguousarray(scene.faces[:, k]) for k in range(3)]
        self.xz = np.ascontiguousarray(scene.points[:, [0, 2]])
        self.blocks = derived_arrays(scene, f"crop-blocks-{_BLOCK}", _block_bounds)
        # weak: this prep lives in the scene's memo, which ends with the scene; a strong reference
        # would keep every scene alive (an augmented training window makes a new one per read)
        self._scene = weakref.ref(scene)
        self._grid = None

    @staticmethod
    def of(scene: SceneMesh) -> "_ScenePrep":
        from pets_usd.usd.scene_cache import scene_memo

        memo = scene_memo(scene)
        prep = memo.get("conditions")
        if prep is None or prep.points is not scene.points or prep.faces is not scene.faces:
            prep = memo["conditions"] = _ScenePrep(scene)
        return prep

    @property
    def grid(self) -> dict:
        if self._grid is None:
            from pets_usd.usd.scene_cache import derived_arrays

            self._grid = derived_arrays(self._scene(), "face-grid-1", _nearest_face_grid)
        return self._grid

    def crop(self, centre: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray | None]:
        """(face ids [K] of :func:`crop_near`'s triangles, in its order; their mask [F], None when the
        crop falls back to every face).

        Computed block by block (:data:`_BLOCK` vertices or faces): a block whose x/z bounds lie
        beyond the radius (with a margin) along x or z holds no vertex within it and is skipped,
        the others are measured as :func:`crop_near` measures, so the answer is the same."""
        c = centre[[0, 2]]
        r2 = radius * radius
        near = np.zeros(len(self.xz), dtype=bool)
        for s in _blocks_near(self.blocks["vertex"], c, radius):
            delta = self.xz[s : s + _BLOCK] - c
            near[s : s + _BLOCK] = np.einsum("ij,ij->i", delta, delta) < r2
        f0, f1, f2 = self.columns
        keep = np.zeros(len(self.faces), dtype=bool)
        for s in _blocks_near(self.blocks["face"], c, radius):
            e = s + _BLOCK
            keep[s:e] = near[f0[s:e]] | near[f1[s:e]] | near[f2[s:e]]
        ids = np.flatnonzero(keep)
        return (ids, keep) if len(ids) else (np.arange(len(self.faces)), None)

    def background(self, ids: np.ndarray, centre: np.ndarray, config: "ConditionConfig", scale: float,
                   rng: np.random.Generator) -> np.ndarray:
        """:func:`sample_background` over the faces ``ids`` (same draws, same values)."""
        cdf = _area_weights(self.area[ids])
        tri = lambda pick: self.points[self.faces[ids[pick]]]  # noqa: E731
        return _near_and_far(lambda count: _sample_weighted(tri, cdf, count, rng), centre, config, scale)

    def distance(self, ids: np.ndarray, mask: np.ndarray | None, query: np.ndarray) -> np.ndarray:
        """:func:`distance_to_scene` from ``query`` [N, 3] to the faces ``ids`` (``mask`` [F] or None:
        all), computed on only the faces near enough to hold the nearest point: an upper bound from
        the faces in the query's grid cell and its neighbours, then every face whose x/z bounds come
        within it."""
        from pets_usd.core.geometry.xz_grid import cells_in_box

        grid = self.grid
        out = []
        for q in np.atleast_2d(query):
            d = np.inf
            for reach in (0.0, float(grid["size"])):  # an upper bound from the nearest faces
                cand = self._faces_in(cells_in_box(grid, q[[0, 2]] - reach, q[[0, 2]] + reach), mask)
                if len(cand):
                    d = distance_to_scene(self.points, self.faces[cand], q[None])[0]
                    break
            if np.isfinite(d):  # every face nearer than d overlaps this box
                reach = d * (1 + 1e-9) + 1e-9
                cand = self._faces_in(cells_in_box(grid, q[[0, 2]] - reach, q[[0, 2]] + reach), mask)
                out.append(distance_to_scene(self.points, self.faces[cand], q[None])[0])
            else:  # nothing near: all of them
                out.append(distance_to_scene(self.points, self.faces[ids], q[None])[0])
        return np.array(out)

    def _faces_in(self, cells: np.ndarray, mask: np.ndarray | None) -> np.ndarray:
        ptr, face_ids = self.grid["ptr"], self.grid["face_ids"]
        got = [face_ids[ptr[c]:ptr[c + 1]] for c in cells.tolist() if ptr[c + 1] > ptr[c]]
        if not got:
            return np.zeros(0, dtype=np.int64)
        faces = np.unique(np.concatenate(got))
        return faces if mask is None else faces[mask[faces]]


#: Vertices or faces a block of :meth:`_ScenePrep.crop`'s masks (about 50 blocks of each on a
#: 1M-triangle scene; a mesh's vertices and faces lie near each other in their order).
_BLOCK = 16384


def _block_bounds(scene: SceneMesh) -> dict:
    """x/z bounds [B, 4] (min x, min z, max x, max z) of each block of :data:`_BLOCK` vertices
    (``vertex``) and of the vertices of each block of :data:`_BLOCK` faces (``face``)."""
    xz = scene.points[:, [0, 2]]

    def bounds(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        if len(lo) == 0:
            return np.zeros((0, 4))
        starts = np.arange(0, len(lo), _BLOCK)
        return np.concatenate([np.minimum.reduceat(lo, starts), np.maximum.reduceat(hi, starts)], axis=1)

    corners = [xz[scene.faces[:, k]] for k in range(3)]
    face_lo = np.minimum(np.minimum(corners[0], corners[1]), corners[2])
    face_hi = np.maximum(np.maximum(corners[0], corners[1]), corners[2])
    return {"vertex": bounds(xz, xz), "face": bounds(face_lo, face_hi)}


def _blocks_near(bounds: np.ndarray, c: np.ndarray, radius: float) -> list[int]:
    """First index of each block whose bounds [B, 4] come within ``radius`` of ``c`` [2] along x and z.

    The margin (1e-6 of the radius plus the centre's size) is far above the rounding of
    ``point - c``, so a skipped block's points all measure farther than ``radius``.
    """
    reach = radius + 1e-6 * (radius + float(np.abs(c).max()))
    far = (bounds[:, 2:] < c - reach).any(1) | (bounds[:, :2] > c + reach).any(1)
    return (np.flatnonzero(~far) * _BLOCK).tolist()


def _face_areas(scene: SceneMesh) -> dict:
    tri = scene.points[scene.faces]
    return {"area": 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)}


def _nearest_face_grid(scene: SceneMesh) -> dict:
    """x/z cells of about 500 faces (0.1 m at least, 512 along the longer side at most)."""
    from pets_usd.core.geometry.xz_grid import bin_faces

    if len(scene.faces) == 0:
        return bin_faces(scene.points, scene.faces, size=1.0)
    lo, hi = scene.points[:, [0, 2]].min(0), scene.points[:, [0, 2]].max(0)
    extent = np.maximum(hi - lo, 1e-6)
    size = max(0.1, float(np.sqrt(extent[0] * extent[1] * 500 / len(scene.faces))), float(extent.max()) / 512)
    return bin_faces(scene.points, scene.faces, size=size)


def crop_near(scene: SceneMesh, centre: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Triangles (points, faces), compacted, with a corner within ``radius`` (horizontally) of ``centre`` [3].

    Falls back to the whole scene when nothing is that near.
    """
    delta = scene.points[:, [0, 2]] - centre[[0, 2]]
    near = np.einsum("ij,ij->i", delta, delta) < radius * radius
    keep = near[scene.faces].any(1)
    faces = scene.faces[keep] if keep.any() else scene.faces
    used, inverse = np.unique(faces.ravel(), return_inverse=True)
    return scene.points[used], inverse.reshape(-1, 3)


def body_centre(template: CatTemplate) -> np.ndarray:
    """The rest mesh's centre [3] (bounding-box middle), canonical cat frame."""
    return 0.5 * (template.points.min(0) + template.points.max(0))


def limb_points(template: CatTemplate, count: int) -> np.ndarray:
    """``count`` limb vertices [count, 3] of the rest mesh, evenly spread over the limb vertex list."""
    ids = template.limb_vertex_ids()
    if len(ids) == 0:
        raise ValueError("the template has no limb vertices")
    pick = ids[np.linspace(0, len(ids) - 1, count).round().astype(int)]
    return template.points[pick]


def distance_to_scene(points: np.ndarray, faces: np.ndarray, query: np.ndarray) -> np.ndarray:
    """Exact distance [N] from query points [N, 3] to the nearest triangle (Ericson's closest point)."""
    a, b, c = (points[faces[:, k]] for k in range(3))
    out = []
    for p in np.atleast_2d(query):
        ab, ac, ap = b - a, c - a, p - a
        d1, d2 = (ab * ap).sum(1), (ac * ap).sum(1)
        bp = p - b
        d3, d4 = (ab * bp).sum(1), (ac * bp).sum(1)
        cp = p - c
        d5, d6 = (ab * cp).sum(1), (ac * cp).sum(1)
        vc = d1 * d4 - d3 * d2
        vb = d5 * d2 - d1 * d6
        va = d3 * d6 - d5 * d4
        denom = va + vb + vc
        denom = np.where(np.abs(denom) < 1e-30, 1e-30, denom)
        v, w = vb / denom, vc / denom
        closest = a + ab * v[:, None] + ac * w[:, None]  # interior
        with np.errstate(divide="ignore", invalid="ignore"):
            cases = [
                ((d1 <= 0) & (d2 <= 0), a),
                ((d3 >= 0) & (d4 <= d3), b),
                ((d6 >= 0) & (d5 <= d6), c),
                ((vc <= 0) & (d1 >= 0) & (d3 <= 0), a + ab * np.nan_to_num(d1 / (d1 - d3))[:, None]),
                ((vb <= 0) & (d2 >= 0) & (d6 <= 0), a + ac * np.nan_to_num(d2 / (d2 - d6))[:, None]),
                ((va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0),
                 b + (c - b) * np.nan_to_num((d4 - d3) / ((d4 - d3) + (d5 - d6)))[:, None]),
            ]
        for mask, point in reversed(cases):
            closest = np.where(mask[:, None], point, closest)
        out.append(np.sqrt(((closest - p) ** 2).sum(1).min()))
    return np.array(out)


def build_conditions(scene: SceneMesh, start_pose: np.ndarray, template: CatTemplate,
                     config: ConditionConfig = ConditionConfig(), rng: np.random.Generator | None = None,
                     past: np.ndarray | None = None, goal: np.ndarray | None = None, goal_label: int = 0,
                     goal_yaw: float | None = None) -> dict:
    """Conditions of one clip (numpy float32, except ``start_frame`` float64).

    Args:
        scene: the scene (world frame, metres). start_pose: the clip's first root pose [4, 4] (world).
        template: the pet. config: sampling sizes and the body-unit / history choices.
        rng: the point-sampling generator.
        past: world root poses before ``start_pose`` [P, 4, 4] (history; None = no past).
        goal: world position [3] where the clip should end, or None (no goal).
        goal_label: behaviour id (:data:`pets_usd.core.motion.BEHAVIOURS`) wanted at the goal.
        goal_yaw: world heading (radians about +Y) wanted at the goal; None: the start heading.

    Returns:
        dict with ``p_bg`` [n_bg, 3] (start frame), ``p_limb`` [n_limb, 3] (cat frame),
        ``d_fg`` [1], ``start_frame`` [4, 4] (world), ``g0`` [4, 4] (start pose in the start
        frame), ``body_scale`` (float; 1.0 unless ``config.body_units``), ``goal`` [3] (start
        frame), ``goal_mask`` [1], ``goal_label`` (int), ``goal_heading`` [2] (sin, cos of the goal's
        yaw in the start frame) and, when ``config.history_frames``,
        ``hist`` [H, 4, 4] (start frame); lengths in body units when ``config.body_units``.
    """
    rng = rng or np.random.default_rng(0)
    frame = start_frame(start_pose)
    prep = _ScenePrep.of(scene)
    ids, mask = prep.crop(start_pose[:3, 3], config.radius)  # crop_near's triangles
    s = motion_scale(template.skeleton) if config.body_units else 1.0
    world_bg = prep.background(ids, start_pose[:3, 3], config, s, rng)
    inv = invert_rigid(frame)
    centre_world = transform_points(start_pose, body_centre(template)[None])
    d_fg = prep.distance(ids, mask, centre_world)
    goal_local = np.zeros(3) if goal is None else transform_points(inv, np.asarray(goal, dtype=np.float64)[None])[0]
    turn = 0.0 if goal_yaw is None else float(goal_yaw) - float(yaw_of(frame[:3, :3]))
    out = {
        "p_bg": (transform_points(inv, world_bg) / s).astype(np.float32),
        "p_limb": (limb_points(template, config.n_limb) / s).astype(np.float32),
        "d_fg": (d_fg / s).astype(np.float32).reshape(1),
        "start_frame": frame,
        "g0": (inv @ start_pose).astype(np.float32),
        "body_scale": s,
        "goal": (goal_local / s).astype(np.float32),
        "goal_mask": np.array([0.0 if goal is None else 1.0], dtype=np.float32),
        "goal_label": int(goal_label),
        "goal_heading": np.array([np.sin(turn), np.cos(turn)], dtype=np.float32),
    }
    if config.history_frames:
        past = np.zeros((0, 4, 4)) if past is None else past
        out["hist"] = to_body_units(history_in_start_frame(past, start_pose, config.history_frames), s).astype(np.float32)
    return out
