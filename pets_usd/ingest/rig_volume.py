"""The voxel measurements the rig is fitted from (:mod:`pets_usd.ingest.rig` step 3).

The interior of a watertight mesh as a voxel grid with its Euclidean distance transform
(:class:`VoxelGrid`); geodesic distances and tubes through it (:func:`geodesic_distance`,
:func:`tube_track`); the legs found in its horizontal slices (:func:`leg_voxels`) and
measured along themselves (:class:`Leg`); points on the medial ridge of the mirror plane
(:func:`medial_in_column`) and the tail followed as a tube (:func:`tail_joints`); and the
curve helpers they share (arc length, interpolation, smoothing). Canonical axes (Y up,
facing +Z), in the unscaled units of the oriented mesh.
"""

from __future__ import annotations

import numpy as np

#: Tail links tail1-tail2 ... tail4-tail5 as relative arc lengths along the tail's medial
#: curve: the template's (Lab4D's quad) spacing, even.
TAIL_LINKS = (1.0, 1.0, 1.0, 1.0)
#: The tail beyond tail5, in tail5-links: a leaf bone continues its link by half its length
#: (species.bones), so the tip is half a link past tail5.
TAIL_TIP = 0.5


class VoxelGrid:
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


_NEIGHBOURS = np.array([d for d in np.ndindex(3, 3, 3) if d > (1, 1, 1)]) - 1  # 13 half-directions of 26


def geodesic_distance(grid: VoxelGrid, vox: np.ndarray, sources: np.ndarray) -> np.ndarray:
    """Distances through the voxels ``vox`` [N, 3] (26-connected) from the ``sources`` (bool [N] or indices)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    lo = vox.min(0)
    shape = vox.max(0) - lo + 1
    lookup = -np.ones(tuple(shape), dtype=np.int64)
    lookup[tuple((vox - lo).T)] = np.arange(len(vox))
    rows, cols, w = [], [], []
    for d in _NEIGHBOURS:
        nb = vox - lo + d
        ok = (nb >= 0).all(1) & (nb < shape).all(1)
        tgt = np.full(len(vox), -1)
        tgt[ok] = lookup[tuple(nb[ok].T)]
        m = tgt >= 0
        rows.append(np.flatnonzero(m))
        cols.append(tgt[m])
        w.append(np.full(m.sum(), np.linalg.norm(d) * grid.pitch))
    rows, cols, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(w)
    g = coo_matrix((w, (rows, cols)), shape=(len(vox), len(vox))).tocsr()
    src = np.flatnonzero(sources) if sources.dtype == bool else np.asarray(sources)
    return dijkstra(g, directed=False, indices=src, min_only=True)


def tube_track(grid: VoxelGrid, vox: np.ndarray, sources: np.ndarray):
    """The medial curve of a tube of voxels, followed from its ``sources`` end to its far end.

    The cross-sections are the level sets of the geodesic distance from the sources
    (for a straight tube, the slices across it, whatever its direction; a bent or raised
    limb is followed round its bend), one per voxel of distance.

    Returns:
        list of (distance, centroid [3], radius) from the sources outwards.
    """
    t = geodesic_distance(grid, vox, sources)
    ok = np.isfinite(t)
    vox, t = vox[ok], t[ok]
    pts = grid.point(vox)
    d = grid.dist[tuple(vox.T)]
    b = np.floor(t / grid.pitch + 0.5).astype(int)
    track = []
    for k in np.unique(b):
        m = b == k
        track.append((k * grid.pitch, pts[m].mean(0), float(d[m].max())))
    return track


def arc_length(line: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))])


def curve_at(x, xp: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points of a curve ``points`` [N, 3] parametrised by increasing ``xp`` [N], at ``x`` (scalar or [K]), per axis."""
    return np.stack([np.interp(x, xp, points[:, a]) for a in range(3)], -1)


def point_along(line: np.ndarray, arc: np.ndarray, s: float) -> np.ndarray:
    """The point at arc length ``s`` on a polyline (clamped to its ends)."""
    return curve_at(float(np.clip(s, 0.0, arc[-1])), arc, line)


def smooth_line(line: np.ndarray, passes: int = 1) -> np.ndarray:
    """Moving average over three points, ends kept (takes the voxel staircase out of a medial line)."""
    line = line.copy()
    for _ in range(passes):
        if len(line) >= 3:
            line[1:-1] = (line[:-2] + line[1:-1] + line[2:]) / 3
    return line


def leg_voxels(grid: VoxelGrid, y0: float, height: float):
    """The voxels of each leg, each followed up from its own lowest point as a tube of the horizontal slices.

    Going up the slices, a region that touches no region of the slice below starts a tube
    (a paw; a raised paw starts higher up), a region touching one tube extends it, and where
    regions of two or more tubes join, those tubes end: a leg ends where it meets another
    leg or the body. A tube that splits going up hands its voxels to the branches on
    their sides. The legs are the tallest ended tube in each quadrant (left/right of the
    mirror plane, in front of/behind the middle of the volume).

    Returns:
        ({"LF"|"RF"|"LH"|"RH": int [N, 3] voxel indices}, y_belly, found).
    """
    from scipy.ndimage import binary_dilation, label

    xs = grid.origin[0] + np.arange(grid.shape[0]) * grid.pitch
    zs = grid.origin[2] + np.arange(grid.shape[2]) * grid.pitch
    xx, zz = np.meshgrid(xs, zs, indexing="ij")
    body_x = 0.0
    body_z = float(grid.point(np.argwhere(grid.inside))[:, 2].mean())
    j0, j_top = grid.y_level(y0), grid.y_level(y0 + 0.65 * height)
    near = np.ones((3, 3), bool)  # 26-connected between slices
    tubes: list[dict] = []  # levels: [(j, mask)], open: still growing
    for j in range(j0, j_top + 1):
        lab, n = label(grid.inside[:, j, :])
        comps = [lab == k for k in range(1, n + 1)]
        comps = [c for c in comps if c.sum() >= 2]
        open_tubes = [t for t in tubes if t["open"]]
        grown = [binary_dilation(t["levels"][-1][1], near) for t in open_tubes]
        touch = [[i for i, g in enumerate(grown) if (g & c).any()] for c in comps]
        count = np.bincount([i for tt in touch for i in tt], minlength=len(open_tubes))
        for c, tt in zip(comps, touch):
            if len(tt) == 0:
                tubes.append({"levels": [(j, c)], "open": True})
            elif len(tt) == 1 and count[tt[0]] == 1:
                open_tubes[tt[0]]["levels"].append((j, c))
            elif len(tt) == 1:  # a tube splitting going up: this branch takes its side of the voxels
                parent = open_tubes[tt[0]]
                branches = [cc for cc, t2 in zip(comps, touch) if t2 == tt]
                me = next(i for i, cc in enumerate(branches) if cc is c)
                centres = np.array([[xx[cc].mean(), zz[cc].mean()] for cc in branches])
                mine = []
                for jj, mm in parent["levels"]:
                    ik = np.argwhere(mm)
                    q = np.stack([xs[ik[:, 0]], zs[ik[:, 1]]], 1)
                    side = np.linalg.norm(q[:, None] - centres[None], axis=2).argmin(1) == me
                    sub = np.zeros_like(mm)
                    sub[ik[side, 0], ik[side, 1]] = True
                    if sub.any():
                        mine.append((jj, sub))
                tubes.append({"levels": mine + [(j, c)], "open": True, "split": parent,
                              "body": parent.get("body", False)})
            else:  # tubes join: they end here; the joined region goes on as the body
                for i in tt:
                    open_tubes[i]["open"] = False
                    open_tubes[i]["top"] = j - 1
                tubes.append({"levels": [(j, c)], "open": True, "body": True})
        for i, t in enumerate(open_tubes):
            if count[i] == 0 and t["open"]:  # nothing above: a tube ending on its own (a bump)
                t["open"] = False
                t["top"] = j - 1
        for t in tubes:
            if "split" in t and t["split"]["open"]:
                t["split"]["open"] = False
                t["split"]["dead"] = True
    voxels, tops, ranks = {}, {}, {}
    for t in tubes:
        if t["open"] or t.get("body") or t.get("dead") or len(t["levels"]) < 2:
            continue
        ik = np.concatenate([np.insert(np.argwhere(m), 1, jj, axis=1) for jj, m in t["levels"]])
        top_mask = t["levels"][-1][1]
        key = ("L" if xx[top_mask].mean() > body_x else "R") + ("F" if zz[top_mask].mean() > body_z else "H")
        rank = (len(t["levels"]), len(ik))  # the tallest, then the largest: a leg, not a bump under the belly
        if key not in voxels or rank > ranks[key]:
            voxels[key], tops[key], ranks[key] = ik, t["top"], rank
    found = len(voxels) == 4
    if found:
        j_belly = int(np.median(list(tops.values())))  # one raised or odd leg does not move it
    else:  # the four quadrants of the slices below the belly
        j_belly = grid.y_level(y0 + 0.35 * height)
        voxels = {}
        for key in ("LF", "RF", "LH", "RH"):
            qx = xx > body_x if key[0] == "L" else xx <= body_x
            qz = zz > body_z if key[1] == "F" else zz <= body_z
            block = grid.inside[:, j0 : j_belly + 1, :] & (qx & qz)[:, None, :]
            voxels[key] = np.argwhere(block) + [0, j0, 0]
    return voxels, grid.origin[1] + j_belly * grid.pitch, found


def section_radius(pts: np.ndarray, axis: np.ndarray, fallback: float) -> float:
    """Half the narrow width of a cross-section of voxel centres ``pts`` across ``axis``.

    Twice the standard deviation along the section's narrow direction (a disc of radius r
    has r / 2): smooth in the voxel size, unlike the distance field's sqrt-of-integer steps.
    """
    if len(pts) < 4:
        return fallback
    q = pts - pts.mean(0)
    q = q - np.outer(q @ axis, axis)
    ev = np.linalg.eigvalsh(q.T @ q / len(q))
    return float(2.0 * np.sqrt(max(ev[1], 0.0)))  # ev[0] ~ 0: along the axis


class Leg:
    """One leg, followed from its shoulder/hip ``top`` down its tube of voxels to its far end.

    The tube's medial curve (:func:`tube_track`) runs from where the leg leaves the body to
    its far end, so a bent or reaching leg is followed round its bend. The leg is measured
    along an axis: straight down for a leg standing on the ground (its lowest point within
    0.8 paw radii of the floor; as a standing leg's horizontal slices), else from the top
    to the tube's far end (a raised paw's tip is not at the floor). Across that axis: cross-sections, one per voxel of depth from the leg's
    extreme, each with its centroid and radius (:func:`section_radius`).
    """

    def __init__(self, grid: VoxelGrid, vox: np.ndarray, top: np.ndarray, j_ground: int):
        track = tube_track(grid, vox, vox[:, 1] == vox[:, 1].max())
        self.top = top
        self.line = np.concatenate([top[None], smooth_line(np.stack([t[1] for t in track]), passes=3)])
        self.arc = arc_length(self.line)
        self._sections(grid, vox, np.array([0.0, -1.0, 0.0]))
        # standing: its lowest point within most of a paw radius of the floor (voxels round it)
        self.planted = bool((vox[:, 1].min() - j_ground) * grid.pitch <= max(grid.pitch, 0.8 * self.r_paw))
        if not self.planted:
            axis = self.line[-1] - top
            self._sections(grid, vox, axis / max(float(np.linalg.norm(axis)), 1e-12))

    def _sections(self, grid: VoxelGrid, vox: np.ndarray, axis: np.ndarray) -> None:
        pts = grid.point(vox)
        self.axis = axis
        depth = (pts - self.top) @ axis
        self.d_top, self.d_end = float((self.line[1] - self.top) @ axis), float(depth.max())
        k = np.floor((self.d_end - depth) / grid.pitch + 0.5).astype(int)
        levels = np.unique(k)  # from the extreme up
        self.hs = self.d_end - levels * grid.pitch
        self.cents = np.stack([pts[k == q].mean(0) for q in levels])
        rad = grid.dist[tuple(vox.T)]
        radii = np.array([section_radius(pts[k == q], axis, rad[k == q].max()) for q in levels])
        # the paw's radius: the sections of the paw's quarter of the leg
        self.r_paw = max(float(np.median(radii[: max(2, len(radii) // 4)])), grid.pitch)

    def section(self, h: float) -> np.ndarray:
        """The centroid of the cross-section at depth ``h`` along the axis (interpolated)."""
        return curve_at(h, self.hs[::-1], self.cents[::-1])

    def joints(self, r_paw: float, front: bool, link: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Elbow/knee, wrist/ankle and paw [3].

        Standing: the paw half a paw radius above the sole (a front paw, whose toes reach
        forward, pushed forward by a paw radius), the wrist/ankle two paw radii above it.
        Raised: along the medial curve from its far end, the paw half a paw radius in, the
        wrist/ankle one wrist-to-paw ``link`` further (the standing partner's, else a
        standing paw's for ``r_paw``). Either way the elbow/knee is on the medial curve at a
        fraction of the arc length from the top to the wrist/ankle: halfway in front, 60%
        of the way down behind.
        """
        if self.planted:
            h_low = max(self.d_end - 2.0 * r_paw, self.d_top)
            low = self.section(h_low)
            paw = self.section(self.d_end - 0.5 * r_paw)
            if front:
                paw[2] += r_paw
            along = np.maximum.accumulate((self.line - self.top) @ self.axis) + 1e-12 * np.arange(len(self.line))
            s_low = float(np.interp(h_low, along, self.arc))
        else:
            if link is None:
                link = np.hypot(1.5, 1.0 if front else 0.0) * r_paw  # a standing paw's wrist-to-paw link
            s_paw = self.arc[-1] - 0.5 * r_paw
            paw = point_along(self.line, self.arc, s_paw)
            # back up the curve to the first point that far from the paw
            ss = np.linspace(s_paw, self.arc[1], 200)
            back = curve_at(ss, self.arc, self.line)
            far = np.linalg.norm(back - paw, axis=1) >= link
            s_low = float(ss[int(np.argmax(far))] if far.any() else ss[-1])
            low = point_along(self.line, self.arc, s_low)
        mid = point_along(self.line, self.arc, (0.5 if front else 0.6) * s_low)
        return mid, low, paw


def medial_in_column(grid: VoxelGrid, z: float, y_min: float, x: float = 0.0) -> np.ndarray:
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


def tail_joints(grid: VoxelGrid, base: np.ndarray, y_belly: float) -> np.ndarray:
    """Tail joint positions [5, 3] along the tail's medial curve, from ``base`` to the tip.

    The tail is the volume behind the base (above the belly), followed as a tube from the
    base's cross-section (:func:`tube_track`), so a curled or raised tail is followed
    round its curve. tail1 is the base, tail5 :data:`TAIL_TIP` links (and half a tip
    radius) short of the tip, and the links between in the proportions :data:`TAIL_LINKS`.
    """
    vox = np.argwhere(grid.inside)
    pts = grid.point(vox)
    keep = (pts[:, 2] <= base[2] + 0.5 * grid.pitch) & (pts[:, 1] > y_belly)
    vox, pts = vox[keep], pts[keep]
    slab = pts[:, 2] >= base[2] - 0.5 * grid.pitch
    stub = np.stack([base + [0, 0, -grid.pitch * k] for k in range(5)])  # no tail in the mesh: a voxel-spaced stub
    if len(vox) < 5 or not slab.any():
        return stub
    # the tail leaves the base's cross-section where that section is deepest (the rest of it is rump)
    d = grid.dist[tuple(vox.T)]
    src = slab & (d >= 0.5 * d[slab].max())
    vox, src = vox[src | ~slab], src[src | ~slab]
    track = tube_track(grid, vox, src)
    if len(track) < 3:
        return stub
    line = np.concatenate([base[None], smooth_line(np.stack([t[1] for t in track[1:]]), passes=3)])
    arc = arc_length(line)
    r_tip = float(np.median([t[2] for t in track[-max(2, len(track) // 4):]]))
    w = np.asarray(TAIL_LINKS, dtype=np.float64)
    # tail5's bone continues its link by half its length (species.bones): the tip beyond tail5
    span = max(arc[-1] - 0.5 * r_tip, 0.5 * arc[-1])
    end = span * w.sum() / (w.sum() + TAIL_TIP * w[-1])
    marks = end * np.concatenate([[0.0], np.cumsum(w) / w.sum()])
    return np.stack([point_along(line, arc, s) for s in marks])


__all__ = ["TAIL_LINKS", "TAIL_TIP", "Leg", "VoxelGrid", "arc_length", "curve_at", "geodesic_distance", "leg_voxels",
           "medial_in_column", "point_along", "section_radius", "smooth_line", "tail_joints", "tube_track"]
