"""Fit the quad skeleton into an arbitrary cat mesh and skin it (``pets-usd rig``).

The paper animates unseen cat meshes; a user's mesh comes with no skeleton. The fit:

1. Orientation: ``up`` from the caller; the forward axis from ``forward`` or, when
   not given, the long horizontal principal axis of the volume, pointing to the end
   with more volume in the upper body (the head; a tail is thin). Left = up x forward.
2. Scale: ``units`` keeps the mesh's real size; without it the mesh is scaled so the
   fitted skeleton is ``body_length`` (0.45 m) from nose to tail base.
3. A voxel grid of the interior (ray-parity inside test) and its Euclidean distance
   transform give the medial structure. Legs are the four connected regions of the
   horizontal slices below the belly; each leg's medial line is the centroid of its
   slice region per height, its radius the distance field along it. On that line: the
   paw joint at the paw (front paws pushed forward by a paw radius), wrist/ankle two paw
   radii above the sole, elbow/knee between them and the shoulder/hip (halfway in front,
   40% behind), the shoulder/hip above the leg's top at about the spine's height.
   Spine joints sit on the ridge of the distance field in the mirror plane at the
   template's fractions of the way from the tail base (where the torso's cross-section
   behind the hips falls below a quarter of its maximum) to the head joint (the thickest
   point of the upper front); tail joints at even arc lengths along the tail's geodesic
   centre line from the base to the farthest voxel.
4. Symmetry: left and mirrored right joints are averaged, spine and tail joints put in
   the mirror plane. Where the mesh itself is not symmetric and a mirrored pair would
   leave the volume, the pair moves towards that side's own estimate until both are
   inside (else each side keeps its own); any joint still outside moves to the nearest
   voxel well inside (never onto its parent).
5. Skin weights as the template's: Gaussian bones (radii from the distance field at
   each bone) and softmax of their Mahalanobis distances, top-k.

Example:
    >>> from pets_usd.rigging import RigConfig, rig_mesh
    >>> rig_mesh("cat.obj", "cat.usda", RigConfig(up="z"))        # doctest: +SKIP
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pets_usd.errors import InputError, PetsError

_AXES = {"+x": (0, 1.0), "-x": (0, -1.0), "+y": (1, 1.0), "-y": (1, -1.0), "+z": (2, 1.0), "-z": (2, -1.0),
         "x": (0, 1.0), "y": (1, 1.0), "z": (2, 1.0)}

# Spine joints as fractions of the way from the tail base to the head joint (the template's).
_SPINE_F = (0.37, 0.56, 0.78)


@dataclass
class RigConfig:
    """Options of :func:`fit_quad_skeleton` / :func:`rig_mesh`.

    Attributes:
        up: the mesh's up axis, ``"y"`` or ``"z"``.
        forward: the direction the cat faces in the mesh's axes (``"+x"``, ``"-z"``, ...); None = auto.
        units: the mesh's units (``"m"``, ``"cm"``, ...) to keep its real size; None = scale to ``body_length``.
        body_length: nose to tail base, metres, when ``units`` is None.
        resolution: voxels along the body's length.
        top_k: skin influences per vertex.
        skinning: ``"dqs"`` or ``"lbs"``.
    """

    up: str = "y"
    forward: str | None = None
    units: str | None = None
    body_length: float = 0.45
    resolution: int = 80
    top_k: int = 4
    skinning: str = "dqs"


@dataclass
class RigResult:
    """The rig: the oriented, scaled mesh as a template and what the fit found.

    Attributes:
        template: :class:`pets_usd.species.template.CatTemplate` in the canonical frame.
        source_to_canonical: [4, 4] similarity from the mesh file's coordinates.
        legs_found: whether four separate legs were found in the slices (else quadrants).
        inside: bool [J], joint inside the volume.
    """

    template: object
    source_to_canonical: np.ndarray
    legs_found: bool
    inside: np.ndarray
    notes: list[str] = field(default_factory=list)


class _Grid:
    """Interior voxels of a watertight mesh and their distance to the surface."""

    def __init__(self, mesh, pitch: float):
        from scipy.ndimage import distance_transform_edt

        lo = mesh.bounds[0] - 2 * pitch
        hi = mesh.bounds[1] + 2 * pitch
        self.pitch = pitch
        self.origin = lo
        self.shape = tuple(np.ceil((hi - lo) / pitch).astype(int) + 1)
        idx = np.indices(self.shape).reshape(3, -1).T
        centres = lo + idx * pitch
        inside = np.zeros(len(centres), bool)
        for s in range(0, len(centres), 200_000):
            inside[s : s + 200_000] = mesh.contains(centres[s : s + 200_000])
        self.inside = inside.reshape(self.shape)
        self.dist = distance_transform_edt(self.inside) * pitch

    def point(self, ijk) -> np.ndarray:
        return self.origin + np.asarray(ijk, dtype=np.float64) * self.pitch

    def index(self, p) -> np.ndarray:
        return np.clip(np.round((np.asarray(p) - self.origin) / self.pitch).astype(int), 0, np.array(self.shape) - 1)

    def distance_at(self, p: np.ndarray) -> np.ndarray:
        idx = self.index(p)
        return self.dist[tuple(idx.T)]

    def y_level(self, y: float) -> int:
        return int(np.clip(round((y - self.origin[1]) / self.pitch), 0, self.shape[1] - 1))


def _orientation(points: np.ndarray, up: str, forward: str | None, mesh_for_volume) -> np.ndarray:
    """Rotation [3, 3] from source axes to canonical (Y up, facing +Z)."""
    from pets_usd.importers.conventions import up_axis_matrix

    r_up = up_axis_matrix(up)[:3, :3]
    if forward is not None:
        if forward.lower() not in _AXES:
            raise PetsError(f"--forward must be one of +x -x +y -y +z -z, not {forward!r}")
        axis, sign = _AXES[forward.lower()]
        f = np.zeros(3)
        f[axis] = sign
        f = r_up @ f
        if abs(f[1]) > 0.9:
            raise PetsError(f"--forward {forward} is the up axis")
        yaw = np.arctan2(f[0], f[2])
    else:
        p = mesh_for_volume @ r_up.T
        xz = p[:, [0, 2]] - p[:, [0, 2]].mean(0)
        _, vecs = np.linalg.eigh(xz.T @ xz)
        a = vecs[:, -1]
        t = xz @ a
        y = p[:, 1]
        upper = y > y.min() + 0.45 * (y.max() - y.min())
        lo, hi = t.min(), t.max()
        band = 0.2 * (hi - lo)
        vol_hi = np.count_nonzero(upper & (t > hi - band))
        vol_lo = np.count_nonzero(upper & (t < lo + band))
        if vol_lo > vol_hi:
            a = -a
        yaw = np.arctan2(a[0], a[1])
    c, s = np.cos(-yaw), np.sin(-yaw)
    r_yaw = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return r_yaw @ r_up


def _leg_tracks(grid: _Grid, y0: float, height: float):
    """Per leg (LF, RF, LH, RH): list of (y, centroid [3], radius) from the bottom up; belly y; found flag."""
    from scipy.ndimage import label

    xs = grid.origin[0] + np.arange(grid.shape[0]) * grid.pitch
    zs = grid.origin[2] + np.arange(grid.shape[2]) * grid.pitch
    xx, zz = np.meshgrid(xs, zs, indexing="ij")
    j0 = grid.y_level(y0)
    j_top = grid.y_level(y0 + 0.65 * height)
    levels = []
    for j in range(j0, j_top + 1):
        sl = grid.inside[:, j, :]
        lab, n = label(sl)
        comps = []
        for k in range(1, n + 1):
            m = lab == k
            if m.sum() >= 2:
                comps.append(m)
        levels.append((j, comps))
    # belly: the top of the first run of levels (from the bottom) with >= 4 regions
    run = [j for j, comps in levels if len(comps) >= 4]
    found = len(run) >= 2
    if found:
        j_belly = run[0]
        for j in run[1:]:
            if j == j_belly + 1:
                j_belly = j
            else:
                break
    else:
        j_belly = grid.y_level(y0 + 0.35 * height)
    body_x = 0.0
    all_pts = np.argwhere(grid.inside)
    body_z = float(grid.point(all_pts)[:, 2].mean())
    tracks: dict[str, list] = {k: [] for k in ("LF", "RF", "LH", "RH")}
    for j, comps in levels:
        if j > j_belly:
            break
        sl = grid.inside[:, j, :]
        if found and len(comps) >= 4:
            comps = sorted(comps, key=lambda m: -m.sum())[:4]
            groups = {}
            for m in comps:
                cx, cz = xx[m].mean(), zz[m].mean()
                key = ("L" if cx > body_x else "R") + ("F" if cz > body_z else "H")
                groups.setdefault(key, []).append(m)
            if len(groups) != 4:
                continue
            masks = {k: v[0] for k, v in groups.items()}
        else:
            masks = {}
            for key in tracks:
                qx = xx > body_x if key[0] == "L" else xx <= body_x
                qz = zz > body_z if key[1] == "F" else zz <= body_z
                masks[key] = sl & qx & qz
        y = grid.origin[1] + j * grid.pitch
        for key, m in masks.items():
            if m.sum() == 0:
                continue
            c = np.array([xx[m].mean(), y, zz[m].mean()])
            r = float(grid.dist[:, j, :][m].max())
            tracks[key].append((y, c, r))
    y_belly = grid.origin[1] + j_belly * grid.pitch
    return tracks, y_belly, found


def _at_height(track, y: float) -> np.ndarray:
    ys = np.array([t[0] for t in track])
    cs = np.stack([t[1] for t in track])
    if y >= ys[-1]:
        return np.array([cs[-1, 0], y, cs[-1, 2]])
    return np.array([np.interp(y, ys, cs[:, 0]), y, np.interp(y, ys, cs[:, 2])])


def _medial_in_column(grid: _Grid, z: float, y_min: float, x: float = 0.0) -> np.ndarray:
    i = grid.index([x, 0, z])
    col = grid.dist[i[0], :, i[2]].copy()
    ys = grid.origin[1] + np.arange(grid.shape[1]) * grid.pitch
    col[ys < y_min] = 0
    if col.max() <= 0:
        # fall back: the thickest point of the slice at z
        sl = grid.dist[:, :, i[2]]
        a, b = np.unravel_index(int(np.argmax(sl)), sl.shape)
        return grid.point([a, b, i[2]])
    return np.array([x, ys[int(np.argmax(col))], z])


def _tail_joints(grid: _Grid, base: np.ndarray, z_hips: float, y_belly: float) -> np.ndarray:
    """Tail joint positions [5, 3] at even geodesic distances from ``base`` through the tail's voxels."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    vox = np.argwhere(grid.inside)
    pts = grid.point(vox)
    keep = (pts[:, 2] <= base[2] + grid.pitch) & (pts[:, 1] > y_belly)
    vox, pts = vox[keep], pts[keep]
    if len(vox) < 5:
        return np.stack([base + [0, 0, -grid.pitch * k] for k in range(5)])
    lookup = -np.ones(grid.shape, dtype=np.int64)
    lookup[tuple(vox.T)] = np.arange(len(vox))
    rows, cols, w = [], [], []
    for d in np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [1, 0, 1], [0, 1, 1], [1, -1, 0], [1, 0, -1], [0, 1, -1]]):
        nb = vox + d
        ok = (nb >= 0).all(1) & (nb < np.array(grid.shape)).all(1)
        tgt = np.full(len(vox), -1)
        tgt[ok] = lookup[tuple(nb[ok].T)]
        m = tgt >= 0
        rows.append(np.flatnonzero(m))
        cols.append(tgt[m])
        w.append(np.full(m.sum(), np.linalg.norm(d) * grid.pitch))
    rows, cols, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(w)
    g = coo_matrix((w, (rows, cols)), shape=(len(vox), len(vox))).tocsr()
    start = int(np.argmin(np.linalg.norm(pts - base, axis=1)))
    geo, pred = dijkstra(g, directed=False, indices=start, return_predecessors=True)
    cand = np.isfinite(geo)
    tip = int(np.argmax(np.where(cand, geo, -1)))
    path = [tip]
    while path[-1] != start and pred[path[-1]] >= 0:
        path.append(int(pred[path[-1]]))
    line = pts[path[::-1]]
    line[0] = base
    if len(line) >= 5:  # smooth the voxel staircase
        k = np.ones(3) / 3
        line[1:-1] = np.stack([np.convolve(line[:, a], k, mode="same") for a in range(3)], 1)[1:-1]
    arc = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))])
    out = [base]
    for q in range(1, 5):
        target = arc[-1] * (q / 4) * 0.95
        out.append(np.stack([np.interp(target, arc, line[:, a]) for a in range(3)]))
    return np.stack(out)


def fit_quad_skeleton(points: np.ndarray, faces: np.ndarray, config: RigConfig | None = None, source: str = "<mesh>"):
    """Fit the quad skeleton into a watertight cat mesh.

    Args:
        points: [V, 3] vertices in the file's axes and units.
        faces: [F, 3] triangles.
        config: orientation, scale and resolution.

    Returns:
        (skeleton in canonical metres, [4, 4] source -> canonical similarity, legs_found, notes).
    """
    import trimesh

    from pets_usd.importers.conventions import unit_scale
    from pets_usd.species.quad import quad_from_rest

    config = config or RigConfig()
    mesh = trimesh.Trimesh(points, faces, process=False)
    notes: list[str] = []
    if not mesh.is_watertight:
        notes.append("mesh is not watertight: inside tests may be approximate")
    # rough interior samples for the orientation (volume, not surface)
    lo, hi = mesh.bounds
    rng = np.random.default_rng(0)
    samples = lo + rng.random((20000, 3)) * (hi - lo)
    inside = samples[mesh.contains(samples)]
    if len(inside) < 50:
        raise InputError(source, "the mesh encloses no volume (not a closed surface?)")
    rot = _orientation(points, config.up, config.forward, inside)
    p = points @ rot.T
    # mirror plane: the interior's mean x; ground at y = 0
    p_in = inside @ rot.T
    shift = np.array([-p_in[:, 0].mean(), -p[:, 1].min(), -0.5 * (p[:, 2].min() + p[:, 2].max())])
    p = p + shift
    m = trimesh.Trimesh(p, faces, process=False)
    length = float(np.ptp(p[:, 2]))
    grid = _Grid(m, length / config.resolution)
    height = float(p[:, 1].max())
    tracks, y_belly, found = _leg_tracks(grid, 0.0, height)
    if not found:
        notes.append("four separate legs not found in the slices; legs placed by quadrants")
    for key, tr in tracks.items():
        if len(tr) < 2:
            raise InputError(source, f"no {key} leg found below the body (is --up right?)")
    j = {}
    for side in ("L", "R"):
        for end, names, top_lift in (("F", ("shoulder", "elbow", "wrist", "hand"), 0.3),
                                     ("H", ("hip", "knee", "ankle", "foot"), -0.2)):
            tr = tracks[side + end]
            ys = np.array([t[0] for t in tr])
            rs = np.array([t[2] for t in tr])
            top_c = tr[-1][1]
            spine_y = _medial_in_column(grid, top_c[2], y_belly)[1]
            top = np.array([0.75 * top_c[0], spine_y + top_lift * (spine_y - y_belly), top_c[2]])
            r_paw = max(float(np.median(rs[: max(2, len(rs) // 4)])), grid.pitch)
            sole = ys[0]
            low = _at_height(tr, min(sole + (2.0 if end == "F" else 2.0) * r_paw, ys[-1]))
            mid_y = low[1] + (0.5 if end == "F" else 0.4) * (top[1] - low[1])
            mid = _at_height(tr, mid_y)
            paw = _at_height(tr, sole + 0.5 * r_paw)
            paw[2] += r_paw if end == "F" else 0.0
            for n, pos in zip(names, (top, mid, low, paw)):
                j[f"{side}_{n}"] = pos
    # spine
    z_sh = 0.5 * (j["L_shoulder"][2] + j["R_shoulder"][2])
    z_hip = 0.5 * (j["L_hip"][2] + j["R_hip"][2])
    # head: the thickest point of the upper front
    vox = np.argwhere(grid.inside)
    pts = grid.point(vox)
    d = grid.dist[tuple(vox.T)]
    head_region = (pts[:, 2] > z_sh + 0.25 * (p[:, 2].max() - z_sh)) & (pts[:, 1] > y_belly)
    if head_region.any():
        hp = pts[head_region]
        hd = d[head_region]
        best = hd >= hd.max() - grid.pitch
        j["spine4"] = hp[best].mean(0)
    else:
        j["spine4"] = _medial_in_column(grid, p[:, 2].max() - 0.1 * length, y_belly)
    # tail base: going back from the hips, where the upper cross-section falls below a quarter of the torso's
    zs = grid.origin[2] + np.arange(grid.shape[2]) * grid.pitch
    jb = grid.y_level(y_belly)
    area = grid.inside[:, jb:, :].sum((0, 1)).astype(float)
    torso = area[(zs > z_hip) & (zs < z_sh)]
    a_max = torso.max() if torso.size else area.max()
    behind = np.flatnonzero((zs < z_hip) & (area < 0.25 * a_max))
    z_tb = zs[behind.max()] if behind.size else z_hip - 0.1 * length
    base = _medial_in_column(grid, z_tb, y_belly)
    for k, f in enumerate(_SPINE_F):
        z = base[2] + f * (j["spine4"][2] - base[2])
        j[f"spine{k + 1}"] = _medial_in_column(grid, z, y_belly)
    tail = _tail_joints(grid, base, z_hip, y_belly)
    for k in range(5):
        j[f"tail{k + 1}"] = tail[k]
    from pets_usd.species.quad import QUAD_NAMES, QUAD_PARENTS, QUAD_SYMMETRY

    own = np.stack([j[n] for n in QUAD_NAMES])  # each side from its own leg
    rest = own.copy()
    # symmetry: average left with mirrored right; the rest into the mirror plane
    mirror = np.array([-1.0, 1.0, 1.0])
    for a, b in QUAD_SYMMETRY:
        avg = 0.5 * (rest[a] + rest[b] * mirror)
        rest[a], rest[b] = avg, avg * mirror
    paired = {i for pair in QUAD_SYMMETRY for i in pair}
    for i in range(len(rest)):
        if i not in paired:
            rest[i, 0] = 0.0
    parents = np.array(QUAD_PARENTS)
    deep = pts[d >= min(1.5 * grid.pitch, 0.5 * d.max())]

    def is_in(q: np.ndarray) -> bool:
        return bool(m.contains(q[None])[0]) and float(grid.distance_at(q[None])[0]) >= 0.5 * grid.pitch

    def project(i: int, q: np.ndarray, plane: bool) -> np.ndarray:
        cand = deep[np.abs(deep[:, 0]) <= 0.5 * grid.pitch] if plane else deep
        cand = cand if len(cand) else deep
        p_i = parents[i]
        if p_i >= 0:  # never collapse onto the parent
            want = np.linalg.norm(own[i] - own[p_i])
            far = np.linalg.norm(cand - rest[p_i], axis=1) >= 0.3 * want
            cand = cand[far] if far.any() else cand
        out = cand[int(np.argmin(np.linalg.norm(cand - q, axis=1)))].copy()
        if plane:
            out[0] = 0.0
        return out

    # inside, parents first: symmetric where both sides are inside, else each side on its own
    partner = {a: b for a, b in QUAD_SYMMETRY} | {b: a for a, b in QUAD_SYMMETRY}
    for i in range(len(rest)):
        if i in paired:
            k = partner[i]
            if is_in(rest[i]) and is_in(rest[k]):
                continue
            # move from the symmetric position towards this side's own estimate until both sides are inside
            sym = rest[i].copy()
            for f in np.linspace(0.1, 1.0, 10):
                q = (1 - f) * sym + f * own[i]
                if is_in(q) and is_in(q * mirror):
                    rest[i] = q
                    rest[k] = q * mirror
                    break
            else:
                rest[i] = own[i] if is_in(own[i]) else project(i, own[i], False)
        elif not is_in(rest[i]):
            rest[i] = project(i, rest[i], True)
    skel = quad_from_rest(rest)
    if config.units is not None:
        s = unit_scale(config.units)
    else:
        s = config.body_length / skel.body_length
    sim = np.eye(4)
    sim[:3, :3] = s * rot
    sim[:3, 3] = s * shift
    return skel.scaled(s), sim, found, notes, grid, s


def rig_mesh(path: str | os.PathLike, out: str | os.PathLike, config: RigConfig | None = None, force: bool = False,
             progress: bool = False) -> tuple[Path, RigResult]:
    """Rig a cat mesh file and write the cat asset (``pets-usd rig``).

    Returns:
        (the written asset, the :class:`RigResult`).
    """
    from tqdm import tqdm

    from pets_usd.importers.meshes import load_mesh_file
    from pets_usd.io import check_writable
    from pets_usd.species.bones import gaussian_bones, skinning_weights
    from pets_usd.species.template import CatTemplate
    from pets_usd.species.template_mesh import cylindrical_uvs
    from pets_usd.usd.asset import write_cat_asset

    config = config or RigConfig()
    check_writable(out, force)
    bar = tqdm(total=3, desc="rig", disable=not progress, unit="step")
    try:
        meshes = load_mesh_file(path)
        points = np.concatenate([mm.points for mm in meshes])
        faces = np.concatenate([mm.faces + sum(len(x.points) for x in meshes[:i]) for i, mm in enumerate(meshes)])
        skel, sim, found, notes, grid, s = fit_quad_skeleton(points, faces, config, str(path))
        bar.update()
        canon = points @ sim[:3, :3].T + sim[:3, 3]
        # bone radii from the distance field at each bone's centre (grid is in unscaled canonical units)
        bones0 = gaussian_bones(skel)
        radii = grid.distance_at(bones0.centers / s) * s
        default_r = bones0.scales[:, 0]
        radii = np.clip(np.where(radii > 0, radii, default_r), 0.5 * default_r, 2.0 * default_r)
        bones = gaussian_bones(skel, radii)
        idx, w = skinning_weights(canon, bones, top_k=config.top_k)
        normals = np.concatenate([mm.normals for mm in meshes]) @ sim[:3, :3].T
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        uvs = [mm.uvs for mm in meshes]
        uv = np.concatenate(uvs) if all(u is not None for u in uvs) else cylindrical_uvs(canon, skel)
        template = CatTemplate(skel, canon, faces.astype(np.int32), normals.astype(np.float32),
                               uv.astype(np.float32), idx, w)
        bar.update()
        import trimesh

        inside = trimesh.Trimesh(canon, faces, process=False).contains(skel.rest_positions)
        written = write_cat_asset(template, out, skinning=config.skinning, force=force, source=f"rig:{Path(path).name}")
        bar.update()
    finally:
        bar.close()
    return written, RigResult(template, sim, found, inside, notes)
