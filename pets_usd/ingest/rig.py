"""Fit the quad skeleton into an arbitrary cat mesh and skin it (``pets-usd rig``).

The paper animates unseen cat meshes; a user's mesh comes with no skeleton. The fit:

1. Orientation: ``up`` from the caller; the forward axis from ``forward`` or, when
   not given, the long horizontal principal axis of the volume, pointing to the end
   with more volume in the upper body (the head; a tail is thin). Left = up x forward.
2. Scale: ``units`` keeps the mesh's real size; without it the mesh is scaled so the
   fitted skeleton is ``body_length`` (0.45 m) from nose to tail base.
3. A voxel grid of the interior (ray-parity inside test) and its Euclidean distance
   transform give the medial structure. Legs: going up the horizontal slices, each
   region that touches nothing below starts a tube (a paw, a raised paw higher up) and
   the tube ends where it meets another leg or the body; the tallest tube in each
   quadrant is a leg. Each leg is followed as a tube from the body to its far end
   (cross-sections = level sets of the geodesic distance from where it leaves the body),
   so a raised, bent or reaching leg is measured along itself. A standing leg (down to
   the floor): the paw half a paw radius above the sole (front paws pushed forward by a
   paw radius), the wrist/ankle two paw radii above it; a raised leg: the same along its
   medial curve from its far end (the wrist/ankle-to-paw length of its standing partner).
   One paw radius for both sides. The elbow/knee on the medial curve at a fraction of the
   arc length from the shoulder/hip to the wrist/ankle (halfway in front, 60% behind);
   the shoulder/hip above where the leg leaves the body at about the spine's height.
   Spine joints sit on the ridge of the distance field in the mirror plane at the
   template's fractions of the way from the tail base (where the torso's cross-section
   behind the hips falls below a quarter of its maximum) to the head joint (the thickest
   point of the upper front). The tail is followed as a tube from the base to its tip
   (a curled tail round its curl); its joints at even arc lengths (the template's tail
   spacing), tail5 half a link short of the tip (its bone covers the rest).
4. Symmetry: left and mirrored right joints are averaged, spine and tail joints put in
   the mirror plane. A leg pair is mirrored as a whole or not at all: where the two legs
   are posed differently (a raised paw, one leg reaching back), each keeps its own
   joints (a joint of such a leg that is outside moves back along its link). Where a
   mirrored pair would leave the volume, the pair moves towards that side's own
   estimate until both are inside (else each side keeps its own); any joint still
   outside moves to the nearest voxel well inside (never onto its parent).
5. Skin weights as the template's: Gaussian bones (radii from the distance field at
   each bone) and softmax of their Mahalanobis distances, top-k.

The voxel grid, the tubes, the legs, the medial points and the tail of step 3 are measured
in :mod:`pets_usd.ingest.rig_volume`; this module orients and scales the mesh, places and
symmetrises the joints (:func:`fit_quad_skeleton`) and writes the asset (:func:`rig_mesh`).

Example:
    >>> from pets_usd.ingest.rig import RigConfig, rig_mesh
    >>> rig_mesh("cat.obj", "cat.usda", RigConfig(up="z"))        # doctest: +SKIP
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pets_usd.core.config import Direction, Skinning, Units, UpAxis, check_choice, check_range
from pets_usd.core.errors import ConfigError, InputError
from pets_usd.core.species.quad import BODY_LENGTH_RANGE, CAT_BODY_LENGTH
from pets_usd.ingest.rig_volume import Leg, VoxelGrid, leg_voxels, medial_in_column, tail_joints

_AXES = {"+x": (0, 1.0), "-x": (0, -1.0), "+y": (1, 1.0), "-y": (1, -1.0), "+z": (2, 1.0), "-z": (2, -1.0)}

# Spine joints as fractions of the way from the tail base to the head joint (the template's).
_SPINE_F = (0.37, 0.56, 0.78)


@dataclass
class RigConfig:
    """Options of :func:`fit_quad_skeleton` / :func:`rig_mesh`; checked on construction.

    Attributes:
        up: the mesh's up axis: ``"y"``, ``"z"``, ``"-y"`` (Lab4D's y-down object space) or ``"-z"``.
        forward: the direction the cat faces in the mesh's axes (``"+x"``, ``"-z"``, ...), not the up axis; None = found from the mesh.
        units: the mesh's units (``"m"``, ``"cm"``, ...) to keep its real size; None = scale to ``body_length``.
        body_length: nose to tail base, metres, when ``units`` is None (0.05 to 5).
        resolution: voxels along the body's length (24 to 400).
        top_k: skin influences per vertex (1 to 8).
        skinning: the asset's skinning method, ``"dqs"`` or ``"lbs"``.

    Raises:
        ConfigError: a field outside its choices or range (the error names the field).

    Example:
        >>> RigConfig(resolution=10)
        Traceback (most recent call last):
            ...
        pets_usd.core.errors.ConfigError: resolution 10: expected 24 to 400
        >>> RigConfig(up="z", forward="+z")
        Traceback (most recent call last):
            ...
        pets_usd.core.errors.ConfigError: forward '+z': expected a direction other than the up axis
    """

    up: UpAxis = "y"
    forward: Direction | None = None
    units: Units | None = None
    body_length: float = CAT_BODY_LENGTH
    resolution: int = 80
    top_k: int = 4
    skinning: Skinning = "dqs"

    def __post_init__(self) -> None:
        check_choice("up", self.up, UpAxis)
        if self.forward is not None and self.forward.lower() in ("x", "y", "z"):
            self.forward = "+" + self.forward.lower()
        check_choice("forward", self.forward, Direction, optional=True)
        if self.forward is not None and self.forward[-1] == self.up[-1]:
            raise ConfigError("forward", repr(self.forward), "a direction other than the up axis")
        check_choice("units", self.units, Units, optional=True)
        check_range("body_length", self.body_length, *BODY_LENGTH_RANGE, "metres")
        check_range("resolution", self.resolution, 24, 400)
        check_range("top_k", self.top_k, 1, 8)
        check_choice("skinning", self.skinning, Skinning)


@dataclass
class RigResult:
    """The rig: the oriented, scaled mesh as a template and what the fit found.

    Attributes:
        template: :class:`pets_usd.core.species.template.CatTemplate` in the canonical frame.
        source_to_canonical: [4, 4] similarity from the mesh file's coordinates.
        legs_found: whether four separate legs were found in the slices (else quadrants).
        inside: bool [J], joint inside the volume.
    """

    template: object
    source_to_canonical: np.ndarray
    legs_found: bool
    inside: np.ndarray
    notes: list[str] = field(default_factory=list)


def _orientation(points: np.ndarray, up: str, forward: str | None, mesh_for_volume) -> np.ndarray:
    """Rotation [3, 3] from source axes to canonical (Y up, facing +Z)."""
    from pets_usd.core.axes import up_axis_matrix

    r_up = up_axis_matrix(up)[:3, :3]
    if forward is not None:  # a Direction other than the up axis (RigConfig checks both)
        axis, sign = _AXES[forward.lower()]
        f = np.zeros(3)
        f[axis] = sign
        f = r_up @ f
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


def fit_quad_skeleton(points: np.ndarray, faces: np.ndarray, config: RigConfig | None = None, source: str = "<mesh>"):
    """Fit the quad skeleton into a watertight cat mesh.

    Args:
        points: [V, 3] vertices in the file's axes and units.
        faces: [F, 3] triangles.
        config: orientation, scale and resolution.
        source: the mesh's name in error messages.

    Returns:
        A 6-tuple ``(skeleton, similarity, legs_found, notes, grid, scale)``: the fitted
        :class:`~pets_usd.core.species.quad.Skeleton` in canonical metres; the [4, 4]
        source -> canonical similarity; whether four separate legs were found in the slices
        (else they were placed by quadrants); notes for the user; the interior voxel grid
        (in canonical axes before scaling, with its distance field); and the scale
        (metres per unscaled canonical unit) that ``similarity`` and ``skeleton`` include.

    Raises:
        InputError: the mesh encloses no volume, or a leg is not found below the body.
    """
    import trimesh

    from pets_usd.core.axes import unit_scale
    from pets_usd.core.species.quad import quad_from_rest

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
    grid = VoxelGrid(m, length / config.resolution)
    height = float(p[:, 1].max())
    legs, y_belly, found = leg_voxels(grid, 0.0, height)
    if not found:
        notes.append("four separate legs not found in the slices; legs placed by quadrants")
    for key in ("LF", "RF", "LH", "RH"):
        if len(legs.get(key, ())) < 2 or np.ptp(legs[key][:, 1]) < 1:
            raise InputError(source, f"no {key} leg found below the body (is the up axis right?)")
    mirror = np.array([-1.0, 1.0, 1.0])
    j_ground = int(np.argwhere(grid.inside)[:, 1].min())
    j = {}
    for end, names, top_lift in (("F", ("shoulder", "elbow", "wrist", "hand"), 0.3),
                                 ("H", ("hip", "knee", "ankle", "foot"), -0.2)):
        # shoulder/hip: above where the leg leaves the body, at about the spine's height; one pair, mirrored
        tops = {}
        for side in ("L", "R"):
            vox = legs[side + end]
            top_c = grid.point(vox[vox[:, 1] == vox[:, 1].max()]).mean(0)
            spine_y = medial_in_column(grid, top_c[2], y_belly)[1]
            tops[side] = np.array([0.75 * top_c[0], spine_y + top_lift * (spine_y - y_belly), top_c[2]])
        top_l = 0.5 * (tops["L"] + tops["R"] * mirror)
        pair = {side: Leg(grid, legs[side + end], top, j_ground) for side, top in (("L", top_l), ("R", top_l * mirror))}
        r_paw = 0.5 * (pair["L"].r_paw + pair["R"].r_paw)  # one paw size, left and right
        # a standing leg first: a raised partner's paw gets its wrist/ankle-to-paw length
        link = None
        for side in sorted(pair, key=lambda k: not pair[k].planted):
            leg = pair[side]
            mid, low, paw = leg.joints(r_paw, end == "F", link)
            if leg.planted and link is None:
                link = float(np.linalg.norm(paw - low))
            for n, pos in zip(names, (leg.top, mid, low, paw)):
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
        j["spine4"] = medial_in_column(grid, p[:, 2].max() - 0.1 * length, y_belly)
    # tail base: going back from the hips, where the upper cross-section falls below a quarter of the torso's
    zs = grid.origin[2] + np.arange(grid.shape[2]) * grid.pitch
    jb = grid.y_level(y_belly)
    area = grid.inside[:, jb:, :].sum((0, 1)).astype(float)
    torso = area[(zs > z_hip) & (zs < z_sh)]
    a_max = torso.max() if torso.size else area.max()
    behind = np.flatnonzero((zs < z_hip) & (area < 0.25 * a_max))
    z_tb = zs[behind.max()] if behind.size else z_hip - 0.1 * length
    base = medial_in_column(grid, z_tb, y_belly)
    for k, f in enumerate(_SPINE_F):
        z = base[2] + f * (j["spine4"][2] - base[2])
        j[f"spine{k + 1}"] = medial_in_column(grid, z, y_belly)
    tail = tail_joints(grid, base, y_belly)
    for k in range(5):
        j[f"tail{k + 1}"] = tail[k]
    from pets_usd.core.species.quad import QUAD_NAMES, QUAD_PARENTS, QUAD_SYMMETRY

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

    # a leg below the shoulder/hip is mirrored as a whole, or not at all: where the two legs are
    # posed differently (a raised paw, a leg reaching back), the average of the two would be in
    # neither leg, and mixing mirrored and own joints would give each leg the other's bone lengths
    own_legs = set()
    for left, right in (((5, 6, 7), (9, 10, 11)), ((18, 19, 20), (22, 23, 24))):
        agree = all(np.linalg.norm(rest[i] - own[i]) <= max(float(grid.distance_at(own[i][None])[0]), 1.5 * grid.pitch)
                    for i in left)
        if not agree:
            rest[list(left + right)] = own[list(left + right)]
            own_legs.update(left + right)
            notes.append(f"the {'front' if left[0] == 5 else 'hind'} legs are posed differently: each keeps its own joints")
    # inside, parents first: symmetric where both sides are inside, else each side on its own
    partner = {a: b for a, b in QUAD_SYMMETRY} | {b: a for a, b in QUAD_SYMMETRY}
    for i in range(len(rest)):
        if i in own_legs:
            if not is_in(rest[i]):  # back along its link until inside (a paw at the tip of a thin leg)
                back = [rest[parents[i]] + f * (rest[i] - rest[parents[i]]) for f in np.linspace(0.9, 0.3, 7)]
                rest[i] = next((q for q in back if is_in(q)), None)
                if rest[i] is None:
                    rest[i] = project(i, own[i], False)
        elif i in paired:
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

    from pets_usd.ingest.meshes import load_mesh_file
    from pets_usd.core.io import check_writable
    from pets_usd.core.species.bones import gaussian_bones, skinning_weights
    from pets_usd.core.species.template import CatTemplate
    from pets_usd.core.species.template_mesh import cylindrical_uvs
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
