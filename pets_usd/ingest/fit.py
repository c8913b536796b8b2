"""Fit template motion to per-frame meshes or point clouds (``pets-usd fit``).

When a reconstruction gives only geometry per frame (Lab4D ``main`` per-frame meshes,
any 4D capture), the template's root poses ``G_t``, joint rotations ``A_t`` and
optionally bone-length scales are fitted in torch through the project's
dual-quaternion skinning (:mod:`pets_usd.core.kinematics.skinning`) with

- a Chamfer data term (both directions, :func:`pets_usd.core.geometry.chamfer.nearest_distance`),
- temporal smoothness (second differences of rotations and root path),
- a joint-limit prior (rotation magnitude beyond ``joint_limit`` radians) and a weak pull to rest,
- symmetry: bone-length scales are shared by each left/right pair,

coarse to fine over frames: the root alone on keyframes (a heading search on the first),
then keyframes jointly, then every frame initialised by interpolation.

Example:
    >>> from pets_usd.ingest.fit import FitConfig, fit_motion, load_frames
    >>> frames = load_frames("capture/frame_*.ply")                  # doctest: +SKIP
    >>> result = fit_motion(frames, default_cat(), FitConfig())       # doctest: +SKIP
"""

from __future__ import annotations

import glob
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pets_usd.core.config import UpAxis, Units, check_at_least, check_choice, check_positive
from pets_usd.core.errors import InputError

FRAME_SUFFIXES = (".obj", ".ply", ".stl", ".glb", ".gltf", ".xyz", ".npy")


@dataclass
class FitConfig:
    """Options of :func:`fit_motion`; checked on construction.

    Attributes:
        fps: frame rate of the output motion (positive).
        model_points: template vertices used (random subset, fixed seed; at least 1).
        data_points: points per frame used (random subset; at least 1).
        keyframe_step: every k-th frame is a keyframe of the coarse stage (at least 1).
        steps_root: Adam iterations of the root-only stage (at least 1).
        steps_coarse: Adam iterations of the keyframe stage (at least 1).
        steps_fine: Adam iterations of the every-frame stage (at least 1).
        lr: Adam learning rate (positive).
        w_smooth: weight of the temporal smoothness prior (at least 0).
        w_limit: weight of the joint-limit prior (at least 0).
        w_rest: weight of the pull to the rest pose (at least 0).
        joint_limit: radians of free rotation per joint before the limit prior acts (positive).
        fit_bone_lengths: also fit per-bone length scales (symmetric pairs shared).
        seed: subsampling seed.

    Raises:
        ConfigError: a field outside its range (the error names the field).

    Example:
        >>> FitConfig(steps_fine=0)
        Traceback (most recent call last):
            ...
        pets_usd.core.errors.ConfigError: steps_fine 0: expected at least 1
    """

    fps: float = 30.0
    model_points: int = 600
    data_points: int = 1200
    keyframe_step: int = 4
    steps_root: int = 60
    steps_coarse: int = 150
    steps_fine: int = 150
    lr: float = 0.02
    w_smooth: float = 0.003
    w_limit: float = 1.0
    w_rest: float = 1e-3
    joint_limit: float = 1.6
    fit_bone_lengths: bool = False
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("fps", "lr", "joint_limit"):
            check_positive(name, getattr(self, name))
        for name in ("model_points", "data_points", "keyframe_step", "steps_root", "steps_coarse", "steps_fine"):
            check_at_least(name, getattr(self, name), 1)
        for name in ("w_smooth", "w_limit", "w_rest"):
            check_at_least(name, getattr(self, name), 0)


@dataclass
class FitResult:
    """Fitted motion and fit quality.

    Attributes:
        motion: :class:`pets_usd.core.motion.Motion` (canonical frame) on the template's skeleton.
        skeleton: the skeleton with fitted bone lengths (the template's when not fitted).
        bone_scales: [J] length scale of each joint's link to its parent.
        chamfer: [T] final mean symmetric Chamfer distance per frame (metres).
    """

    motion: object
    skeleton: object
    bone_scales: np.ndarray
    chamfer: np.ndarray
    history: list[float] = field(default_factory=list)


def frame_paths(source: str | os.PathLike) -> list[Path]:
    """The per-frame files of a folder (sorted) or a glob pattern.

    Raises:
        InputError: nothing matches.
    """
    s = os.fspath(source)
    if os.path.isdir(s):
        paths = sorted(p for p in Path(s).iterdir() if p.suffix.lower() in FRAME_SUFFIXES and not p.name.endswith("-bone.obj"))
    else:
        paths = sorted(Path(p) for p in glob.glob(s))
        if not paths and not any(c in s for c in "*?["):
            raise InputError(s, "no such file or folder")
    if not paths:
        raise InputError(s, "no frame files (.obj .ply .stl .glb .xyz .npy) found")
    return paths


def load_frame_points(path: Path) -> np.ndarray:
    """Points [N, 3] of one frame: mesh vertices, a PLY point cloud, ``.xyz`` text or ``.npy``."""
    suffix = path.suffix.lower()
    try:
        if suffix == ".npy":
            pts = np.load(path, allow_pickle=False)
        elif suffix == ".xyz":
            pts = np.loadtxt(path, ndmin=2)[:, :3]
        else:
            import trimesh

            geom = trimesh.load(str(path), process=False, force=None)
            if isinstance(geom, trimesh.Scene):
                geom = geom.to_geometry() if hasattr(geom, "to_geometry") else geom.dump(concatenate=True)
            pts = np.asarray(geom.vertices)
    except (ValueError, OSError) as exc:
        raise InputError(path, f"cannot read points ({exc.__class__.__name__}: {str(exc).splitlines()[0] if str(exc) else ''})") from None
    pts = np.asarray(pts, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 10:
        raise InputError(path, f"expected at least 10 points of 3 coordinates, got shape {list(pts.shape)}")
    if not np.isfinite(pts).all():
        raise InputError(path, "holds NaN or infinite coordinates")
    return pts


def load_frames(source: str | os.PathLike, up: UpAxis = "y", units: Units = "m", scale: float | None = None) -> list[np.ndarray]:
    """Per-frame points [N_t, 3] in the canonical frame (Y-up, metres).

    ``scale`` (metres per file unit, e.g. a Lab4D import's world scale) overrides ``units``.

    Raises:
        ConfigError: ``up``, ``units`` or ``scale`` is not a valid choice or positive number.
        InputError: no frame files, or one that cannot be read.
    """
    from pets_usd.core.axes import unit_scale, up_axis_matrix

    check_choice("up", up, UpAxis)
    check_choice("units", units, Units)
    check_positive("scale", scale, optional=True)
    r = up_axis_matrix(up)[:3, :3] * (scale if scale is not None else unit_scale(units))
    return [load_frame_points(p) @ r.T for p in frame_paths(source)]


def _sample(points: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    if len(points) <= n:
        return points
    return points[np.sort(rng.choice(len(points), n, replace=False))]


def fit_motion(frames: list[np.ndarray], template, config: FitConfig | None = None, progress: bool = False) -> FitResult:
    """Fit root poses and joint rotations (and optionally bone lengths) to per-frame points.

    Args:
        frames: T arrays of points [N_t, 3], canonical frame (Y-up, metres).
        template: :class:`pets_usd.core.species.template.CatTemplate` (skeleton, mesh, weights).
        config: stages, weights, sizes.
        progress: show a tqdm bar.

    Returns:
        :class:`FitResult`.
    """
    import torch
    from tqdm import tqdm

    from pets_usd.core.geometry.chamfer import nearest_distance
    from pets_usd.core.geometry.rotations import matrix_to_rot6d, rot6d_to_matrix, yaw_matrix
    from pets_usd.core.geometry.se3 import make_rigid, transform_points
    from pets_usd.core.motion import Motion
    from pets_usd.core.kinematics.skinning import skin_points, skinning_transforms

    config = config or FitConfig()
    if len(frames) < 1:
        raise ValueError("fit_motion needs at least one frame")
    rng = np.random.default_rng(config.seed)
    skel = template.skeleton
    j = skel.num_joints
    t_count = len(frames)
    vid = np.sort(rng.choice(template.num_vertices, min(config.model_points, template.num_vertices), replace=False))
    dtype = torch.float32
    model = torch.tensor(template.points[vid], dtype=dtype)
    idx = torch.tensor(template.joint_indices[vid], dtype=torch.long)
    wts = torch.tensor(template.joint_weights[vid], dtype=dtype)
    data = [torch.tensor(_sample(f, config.data_points, rng), dtype=dtype) for f in frames]
    sizes = {len(d) for d in data}
    n_data = min(sizes)
    data = torch.stack([d[:n_data] for d in data])  # [T, N, 3]
    parents = np.asarray(skel.parents)
    rest = torch.tensor(skel.rest_positions, dtype=dtype)
    local = torch.tensor(skel.local_rest_translations(), dtype=dtype)
    # symmetric bone-scale parameters: one per joint, the right side shares its left partner's
    share = np.arange(j)
    for a, b in skel.symmetry:
        share[b] = a

    def scaled_rest(log_scale: torch.Tensor) -> torch.Tensor:
        s = torch.exp(log_scale[torch.as_tensor(share)])
        out = []
        for i, p in enumerate(parents):
            lt = local[i] * (s[i] if p >= 0 else 1.0)
            out.append(lt if p < 0 else out[p] + lt)
        return torch.stack(out)

    def pose(root6, root_t, so3, log_scale):
        r = scaled_rest(log_scale)
        xf = skinning_transforms(r, parents, so3)  # global(r) @ inv(bind(r))
        if config.fit_bone_lengths:  # the mesh is bound at the template's rest: global(r) @ inv(bind(rest))
            shift = make_rigid(torch.eye(3, dtype=dtype).expand(j, 3, 3), r - rest)
            xf = xf @ shift
        pts = skin_points(model, idx, wts, xf, "dqs")  # [T, V, 3]
        root = make_rigid(rot6d_to_matrix(root6), root_t)
        return transform_points(root, pts), root, r

    def chamfer_both(pred, target):
        return nearest_distance(pred, target).mean(-1) + nearest_distance(target, pred).mean(-1)  # [T]

    def smooth(x):
        if x.shape[0] < 3:
            return x.new_zeros(())
        return (x[2:] - 2 * x[1:-1] + x[:-2]).square().sum(-1).mean()

    total = config.steps_root + config.steps_coarse + config.steps_fine
    bar = tqdm(total=total, desc="fit", disable=not progress, unit="step")
    history: list[float] = []
    keys = np.unique(np.concatenate([np.arange(0, t_count, config.keyframe_step), [t_count - 1]]))
    k_data = data[keys]

    # Stage 0: root only on keyframes, rest pose, heading search on the first keyframe.
    best = None
    for yaw in (0.0, 0.5 * np.pi, np.pi, 1.5 * np.pi):
        rot = torch.tensor(yaw_matrix(np.array([yaw]))[0], dtype=dtype)
        pts = model @ rot.T
        t0 = k_data[0].mean(0) - pts.mean(0)
        err = float(chamfer_both((pts + t0)[None], k_data[:1])[0])
        if best is None or err < best[0]:
            best = (err, rot)
    rot0 = best[1]
    root6 = matrix_to_rot6d(rot0).expand(len(keys), 6).clone().requires_grad_(True)
    root_t = (k_data.mean(1) - (model @ rot0.T).mean(0)).clone().requires_grad_(True)
    so3 = torch.zeros(len(keys), j, 3, dtype=dtype)
    log_scale = torch.zeros(j, dtype=dtype)
    opt = torch.optim.Adam([root6, root_t], lr=config.lr)
    for _ in range(config.steps_root):
        opt.zero_grad()
        pred, _, _ = pose(root6, root_t, so3, log_scale)
        loss = chamfer_both(pred, k_data).mean()
        loss.backward()
        opt.step()
        bar.update()
        history.append(float(loss.detach()))

    def priors(root6_, root_t_, so3_):
        mag = so3_.norm(dim=-1)
        limit = torch.relu(mag - config.joint_limit).square().mean()
        rest_pull = so3_.square().sum(-1).mean()
        sm = smooth(so3_.reshape(so3_.shape[0], -1)) + smooth(root_t_) * 10 + smooth(root6_)
        return config.w_smooth * sm + config.w_limit * limit + config.w_rest * rest_pull

    def run(params, steps, target, root6_, root_t_, so3_, log_scale_, smooth_scale):
        opt = torch.optim.Adam(params, lr=config.lr)
        sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, max(steps, 1), eta_min=config.lr * 0.05)
        for _ in range(steps):
            opt.zero_grad()
            pred, _, _ = pose(root6_, root_t_, so3_, log_scale_)
            loss = chamfer_both(pred, target).mean() + smooth_scale * priors(root6_, root_t_, so3_)
            if config.fit_bone_lengths:
                loss = loss + 1e-2 * log_scale_.square().mean()
            loss.backward()
            opt.step()
            sched.step()
            bar.update()
            history.append(float(loss.detach()))

    # Stage 1: keyframes jointly (their spacing makes smoothness weaker).
    so3 = torch.zeros(len(keys), j, 3, dtype=dtype, requires_grad=True)
    log_scale = torch.zeros(j, dtype=dtype, requires_grad=config.fit_bone_lengths)
    params = [root6, root_t, so3] + ([log_scale] if config.fit_bone_lengths else [])
    run(params, config.steps_coarse, k_data, root6, root_t, so3, log_scale, 1.0 / max(config.keyframe_step, 1) ** 2)

    # Stage 2: every frame, initialised by linear interpolation between keyframes.
    def interp(x: torch.Tensor) -> torch.Tensor:
        x = x.detach().reshape(len(keys), -1).numpy()
        out = np.stack([np.interp(np.arange(t_count), keys, x[:, c]) for c in range(x.shape[1])], 1)
        return torch.tensor(out, dtype=dtype)

    root6_f = interp(root6).requires_grad_(True)
    root_t_f = interp(root_t).requires_grad_(True)
    so3_f = interp(so3).reshape(t_count, j, 3).requires_grad_(True)
    params = [root6_f, root_t_f, so3_f] + ([log_scale] if config.fit_bone_lengths else [])
    run(params, config.steps_fine, data, root6_f, root_t_f, so3_f, log_scale, 1.0)
    bar.close()

    with torch.no_grad():
        pred, root, r = pose(root6_f, root_t_f, so3_f, log_scale)
        cd = (0.5 * chamfer_both(pred, data)).numpy().astype(np.float64)
    from dataclasses import replace

    fitted = replace(skel, rest_positions=r.detach().numpy().astype(np.float64)) if config.fit_bone_lengths else skel
    motion = Motion(config.fps, root.detach().numpy().astype(np.float64), so3_f.detach().numpy().astype(np.float64))
    scales = np.exp(log_scale.detach().numpy()[share]).astype(np.float64)
    return FitResult(motion, fitted, scales, cd, history)


def fit_frames(source: str | os.PathLike, out: str | os.PathLike, asset: str | os.PathLike | None = None,
               config: FitConfig | None = None, up: str = "y", units: str = "m", force: bool = False,
               progress: bool = False, scale: float | None = None) -> tuple[Path, FitResult]:
    """Fit the template to per-frame files and write an animation layer (``pets-usd fit``).

    The layer composes onto ``asset`` (default: the default cat's ``/Cat``).
    """
    import torch

    from pets_usd.core.io import check_writable
    from pets_usd.usd.animation import write_animation
    from pets_usd.usd.schema import Provenance

    check_writable(out, force)
    frames = load_frames(source, up, units, scale)
    if asset is not None:
        from pets_usd.usd.asset import open_stage, read_cat_asset

        stage = open_stage(asset)
        template = read_cat_asset(stage)
        prim_name = stage.GetDefaultPrim().GetName() if stage.GetDefaultPrim() else "Cat"
    else:
        from pets_usd.core.species.template import default_cat

        template, prim_name = default_cat(), "Cat"
    torch.manual_seed((config or FitConfig()).seed)
    result = fit_motion(frames, template, config, progress)
    prov = Provenance(model_id="fit", seed=(config or FitConfig()).seed, source=os.fspath(source))
    path = write_animation(result.motion, out, result.skeleton, provenance=prov, force=force, prim_name=prim_name)
    return path, result
