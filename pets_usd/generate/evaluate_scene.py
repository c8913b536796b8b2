"""Scene-level evaluation: run the generator on any stages and measure what comes out.

For each stage the generator (:func:`pets_usd.generate.sampling.generate`, seeded automatic
start) makes ``samples`` motions of ``seconds``, once as the raw model output and, unless
asked not to, once with the default contact clean-up. Each motion is measured with
:mod:`pets_usd.model.locomotion` (moving fraction, path, planted paws, stride law, duty,
glide, seams) and against its scene:

- **stance within 3 cm**: share of stance (frame, paw) pairs whose sole (the paw joint less
  its height above a flat sole, :func:`pets_usd.core.kinematics.legs.paw_sole_heights`, the
  height the clean-up plants it at) is within
  :data:`STANCE_SURFACE_M` of the surface it stands on: the top of the closed object it is
  sunk into, else the highest upward-facing surface below it (the underside of furniture over
  a paw is never taken for its floor). Stance here is the locomotion
  module's body-relative speed rule alone (no height test, which would make the measure
  circular), with the body speed floored at a slow walk so standing paws count too.
- **paw inside furniture**: share of frames with a paw joint (the paw's centre, 1.2 cm above
  its sole) inside a closed object: an upward ray from it first meets a face from behind
  (the test :class:`pets_usd.generate.scene_query.SceneQuery` uses for start spots) and, where
  the floor is under it (an object modelled open at the bottom, like a bed over the paw), most
  horizontal rays do too.
- **floating** (the paper's Chamfer(G_t P_limb, P_bg), :func:`pets_usd.generate.scene_metrics.motion_floating_error`),
  **penetration / paw floating** of the lowest paw (:func:`pets_usd.model.metrics.penetration_floating`),
  **APD** among the samples of a stage (:func:`pets_usd.model.metrics.apd`).
- **seams**: root velocity change at each seam, where one chained segment ends and the next begins
  (:attr:`~pets_usd.generate.sampling.GenerateResult.seams`: every
  :func:`~pets_usd.generate.sampling.chain_stride` model frames between model clips, other spacings
  around played jumps and lies; until session 16 every ``chain_stride`` frames from the start),
  against the 95th percentile of the frame-to-frame change inside clips.

With a reference corpus the same measures of its ground-truth clips (a
:class:`pets_usd.data.dataset.ClipDataset` split, its held-out rooms by default) are given,
with the Wasserstein distance of path length and net displacement over windows of one model
clip (``num_steps`` frames), generated vs ground truth.

Every summary figure carries a seeded percentile bootstrap interval over clips.
"""

from __future__ import annotations

import dataclasses
import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from pets_usd.core.errors import InputError
from pets_usd.model import locomotion as loco

STANCE_SURFACE_M = 0.03  # issue 13: stance paws within 3 cm of a surface
FLOATING_FRAME_STRIDE = 5  # the paper's floating error on every 5th frame (CPU memory and time)
FLOATING_SCENE_POINTS = 4096  # background points for it (the model sees 2048)

__all__ = ["ClipRecord", "SCENE_SUMMARY", "evaluate_scene", "measure_motion", "reference_records", "root_pops",
           "summarise_records", "write_json"]


@dataclass
class ClipRecord:
    """Everything measured on one motion (a generated sample or a ground-truth clip).

    Attributes:
        name: where it came from (stage and sample, or shot and variant).
        loco: its :class:`pets_usd.model.locomotion.LocomotionReport`.
        stance_pairs, stance_near: stance (frame, paw) pairs, and those within 3 cm of a surface.
        frames, inside_frames: frames, and frames with a paw inside furniture.
        floating_cm: the paper's floating error (cm).
        penetration_cm, paw_floating_cm: lowest paw below / above the surface (mean, cm).
        seam_changes, inside_changes: root velocity changes at seams and inside clips (m/s per frame).
        windows: [W, 2] path length and net displacement of one-clip windows (m).
        pop_frames: frames whose root height pops (:func:`root_pops`).
    """

    name: str
    loco: loco.LocomotionReport
    stance_pairs: int
    stance_near: int
    frames: int
    inside_frames: int
    floating_cm: float
    penetration_cm: float
    paw_floating_cm: float
    seam_changes: np.ndarray = field(default_factory=lambda: np.zeros(0))
    inside_changes: np.ndarray = field(default_factory=lambda: np.zeros(0))
    windows: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    pop_frames: int = 0

    def to_dict(self) -> dict[str, Any]:
        d = {k: getattr(self, k) for k in ("name", "stance_pairs", "stance_near", "frames", "inside_frames", "floating_cm",
                                           "penetration_cm", "paw_floating_cm", "pop_frames")}
        d["locomotion"] = self.loco.to_dict()
        d["seam_changes"] = self.seam_changes.tolist()
        d["windows"] = self.windows.tolist()
        return d


def paws_inside(query, points: np.ndarray) -> np.ndarray:
    """bool [...]: points [..., 3] inside a closed object (:meth:`~pets_usd.generate.scene_query.SceneQuery.enclosed`)."""
    points = np.asarray(points)
    return query.enclosed(points.reshape(-1, 3))[0].reshape(points.shape[:-1])


def _support_under(query, points: np.ndarray) -> np.ndarray:
    """Height [N] of the surface each sole point [N, 3] stands on or is sunk into (nan: none).

    A point inside a closed object (:meth:`~pets_usd.generate.scene_query.SceneQuery.enclosed`) is sunk into the face above it, the
    object's top; any other point stands on the highest upward-facing surface below it, so the
    underside of a shelf, bed or table over a paw is never taken for its floor.
    """
    up = np.array([0.0, 1.0, 0.0])
    out = np.full(len(points), np.nan)
    if not len(points):
        return out
    sunk, top = query.enclosed(points)
    out[sunk] = top[sunk]
    free = np.flatnonzero(~sunk)
    if len(free):
        o = np.asarray(points, dtype=np.float64)[free] + up * 1e-4
        locs, ray, tri = query.cast(o, np.tile(-up, (len(free), 1)))
        keep = query.normals[tri] @ up > 0.2
        best = np.full(len(free), -np.inf)
        np.maximum.at(best, ray[keep], locs[keep, 1])
        out[free] = np.where(np.isfinite(best), best, np.nan)
    return out


def measure_motion(name: str, root: np.ndarray, so3: np.ndarray, fps: float, template, query, scene,
                   rng: np.random.Generator, seam_period: float | None = None, window_frames: int = 64,
                   seams: np.ndarray | None = None) -> ClipRecord:
    """Measure one motion in its scene.

    Args:
        name: a label for the record.
        root: [F, 4, 4] world root poses (canonical frame); so3: [F, J, 3].
        fps: its frame rate.
        template: the pet (:class:`pets_usd.core.species.template.CatTemplate`).
        query: a :class:`pets_usd.generate.scene_query.SceneQuery` of the scene.
        scene: the :class:`pets_usd.usd.scene.SceneMesh` (floating error's scene points).
        rng: draws the floating error's scene points.
        seam_period: frames between chained-clip seams (None: no seams, ground truth).
        window_frames: frames of a path window (one model clip).
        seams: the frames [S] where the motion's segments join, in place of ``seam_period``
            (:attr:`~pets_usd.generate.sampling.GenerateResult.seams`: played jumps and lies vary in
            length, so a generated shot's joins are not evenly spaced).
    """
    import torch

    from pets_usd.core.kinematics.legs import leg_chains, paw_sole_heights
    from pets_usd.core.motion import Motion
    from pets_usd.generate.scene_metrics import motion_floating_error
    from pets_usd.model.metrics import penetration_floating

    sk = template.skeleton
    legs = leg_chains(sk)
    paws = loco.paw_positions(root, so3, sk)  # [F, P, 3]
    f, p = paws.shape[:2]
    # each paw joint's height above its flat sole (a raised rest paw's is not its rest height), as the clean-up plants it
    sole = paws[..., 1] - paw_sole_heights(sk, legs)
    flat = paws.reshape(-1, 3)
    soles = flat.copy()
    soles[:, 1] = sole.reshape(-1)
    support = _support_under(query, soles).reshape(f, p)
    height = sole - support  # nan where no surface is under the paw
    report = loco.analyse_motion(root, so3, fps, sk, sole_heights=height)
    h = report.leg_height
    speed = np.maximum(loco.body_speed(root, fps), np.sqrt(loco.MOVING_FROUDE * loco.G * h))
    stance = loco.stance_mask(paws, speed, fps)
    near = stance & (np.where(np.isfinite(height), np.abs(height), np.inf) < STANCE_SURFACE_M)
    inside = paws_inside(query, paws).any(1)
    lowest = np.where(np.isfinite(height), height, np.inf).min(1)
    ok = np.isfinite(lowest)
    pen, flo = penetration_floating(torch.from_numpy(lowest[ok])) if ok.any() else (float("nan"), float("nan"))
    strided = Motion(fps, root[::FLOATING_FRAME_STRIDE], so3[::FLOATING_FRAME_STRIDE])
    floating = motion_floating_error(strided, template, scene, rng, jump_excluded=False, num_points=FLOATING_SCENE_POINTS)
    if seams is not None:
        seams, inner = loco.seam_jumps_at(root, fps, seams)
    else:
        seams, inner = (loco.seam_jumps(root, fps, seam_period) if seam_period
                        else (np.zeros(0), loco.seam_jumps(root, fps, f + 1)[1]))
    return ClipRecord(name, report, int(stance.sum()), int(near.sum()), f, int(inside.sum()), 100 * floating, 100 * pen,
                      100 * flo, seams, inner, loco.window_paths(root, window_frames),
                      int(root_pops(root[:, 1, 3], fps, sk.body_scale).sum()))


def root_pops(height: np.ndarray, fps: float, body_scale: float = 1.0) -> np.ndarray:
    """bool [F]: frames whose root ``height`` [F] departs for at most
    :data:`~pets_usd.generate.contact.POP_SECONDS` from its running median by more than
    :data:`~pets_usd.generate.contact.POP_HEIGHT` (x ``body_scale``): what
    :func:`~pets_usd.generate.contact.drop_pops` would drop; no gait or jump does that.

    Example:
        >>> root_pops(np.array([0.2, 0.2, 0.2, 0.45, 0.2, 0.2, 0.2, 0.2]), 30.0).tolist()
        [False, False, False, True, False, False, False, False]
    """
    from pets_usd.generate.contact import drop_pops

    h = np.asarray(height, dtype=np.float64)
    return drop_pops(h, fps, body_scale) != h


def _pooled(records: Sequence[ClipRecord], num: Callable[[ClipRecord], float], den: Callable[[ClipRecord], float]) -> float:
    d = sum(den(r) for r in records)
    return float(sum(num(r) for r in records) / d) if d else float("nan")


def _mean(xs) -> float:
    a = np.asarray(list(xs), dtype=np.float64)
    a = a[np.isfinite(a)]
    return float(a.mean()) if len(a) else float("nan")


def _seam_share(records: Sequence[ClipRecord]) -> float:
    inner = np.concatenate([r.inside_changes for r in records]) if records else np.zeros(0)
    seams = np.concatenate([r.seam_changes for r in records]) if records else np.zeros(0)
    if not len(seams) or not len(inner):
        return float("nan")
    return float((seams <= np.percentile(inner, 95)).mean())


def _seam_ratio(records: Sequence[ClipRecord]) -> float:
    inner = np.concatenate([r.inside_changes for r in records]) if records else np.zeros(0)
    seams = np.concatenate([r.seam_changes for r in records]) if records else np.zeros(0)
    if not len(seams) or not len(inner):
        return float("nan")
    return float(np.median(seams) / max(np.percentile(inner, 95), 1e-12))


# scene-level statistic name -> (description, function of a list of records)
SCENE_SUMMARY: dict[str, tuple[str, Callable[[Sequence[ClipRecord]], float]]] = {
    **{k: (d, (lambda fn: lambda rs: fn([r.loco for r in rs]))(fn)) for k, (d, fn) in loco.SUMMARY.items()},
    "stance_within_3cm": ("share of stance paw-frames (body-relative speed rule) with the sole within 3 cm of a surface",
                          lambda rs: _pooled(rs, lambda r: r.stance_near, lambda r: r.stance_pairs)),
    "paw_inside_frames": ("share of frames with a paw inside furniture", lambda rs: _pooled(rs, lambda r: r.inside_frames,
                                                                                         lambda r: r.frames)),
    "floating_cm": ("paper's floating error, Chamfer(G_t P_limb, P_bg) (cm, mean over clips)",
                    lambda rs: _mean(r.floating_cm for r in rs)),
    "penetration_cm": ("lowest paw below the surface under it (cm, mean)", lambda rs: _mean(r.penetration_cm for r in rs)),
    "paw_floating_cm": ("lowest paw above the surface under it (cm, mean)", lambda rs: _mean(r.paw_floating_cm for r in rs)),
    "root_pop_frames": ("share of frames whose root height pops for at most 0.1 s (root_pops)",
                        lambda rs: _pooled(rs, lambda r: r.pop_frames, lambda r: r.frames)),
    "seam_within_p95": ("share of seams whose root velocity change is within the 95th percentile inside clips", _seam_share),
    "seam_to_p95": ("median seam velocity change / 95th percentile inside clips", _seam_ratio),
}


def summarise_records(records: Sequence[ClipRecord], n_boot: int = 2000, seed: int = 0) -> dict[str, dict[str, Any]]:
    """Each :data:`SCENE_SUMMARY` statistic with its percentile bootstrap interval over clips."""
    records = list(records)
    out = {}
    for name, (_, fn) in SCENE_SUMMARY.items():
        lo, hi = loco.bootstrap_ci(records, fn, n_boot, 0.95, seed)
        out[name] = {"value": fn(records), "ci": [lo, hi]}
    return out


def _apd_cm(motions: Sequence[tuple[np.ndarray, np.ndarray]], skeleton, frames: int | None) -> float:
    import torch

    from pets_usd.core.kinematics.skinning import joint_world_positions
    from pets_usd.model.metrics import apd

    joints = np.stack([joint_world_positions(skeleton, so3[:frames], root[:frames]) for root, so3 in motions])
    return 100 * apd(torch.from_numpy(joints))


def reference_records(corpus: str | os.PathLike, split: str, num_steps: int, model_fps: float, seed: int = 0,
                      progress: bool = False) -> list[ClipRecord]:
    """Records of the ground-truth clips of a corpus split (whole clips, in their rooms)."""
    from pets_usd.data.dataset import ClipDataset, DataConfig
    from pets_usd.generate.scene_query import SceneQuery
    from pets_usd.usd.asset import open_stage

    ds = ClipDataset(corpus, DataConfig(T=num_steps, augment=False), split=split, progress=progress)
    if len(ds) == 0:
        raise InputError(corpus, f"no clips of at least {num_steps + 1} frames in split {split!r}")
    first = {}
    for i, (ci, _) in enumerate(ds.windows):
        first.setdefault(ci, i)
    queries: dict[int, Any] = {}
    out = []
    rng = np.random.default_rng([seed, 17])
    for ci, idx in sorted(first.items()):
        clip = ds.clips[ci]
        scene, template = ds.scene_of(idx), ds.template_of(idx)
        q = queries.setdefault(id(scene), SceneQuery(scene, template.skeleton.body_length))
        stage = open_stage(clip.shot)
        fps = stage.GetTimeCodesPerSecond() if stage.HasAuthoredMetadata("timeCodesPerSecond") else model_fps
        window = int(round(num_steps * fps / model_fps))
        name = f"{Path(clip.shot).name}:{clip.variant}"
        out.append(measure_motion(name, clip.root, clip.so3.astype(np.float64), fps, template, q, scene, rng,
                                  None, window))
    return out


def _generate_stage(stage: Path, pet: Path, model, samples: int, seconds: float, seed: int, cleanup: bool, work: Path,
                    wandering, seam_easing: bool = True):
    from pets_usd.generate.sampling import GenerateConfig, generate

    # the raw figures are the model's alone: its own clips play the jumps and rests too
    cfg = GenerateConfig(samples=samples, seconds=seconds, seed=seed, contact_cleanup=cleanup, wandering=wandering,
                         seam_easing=seam_easing, jumps="ballistic" if cleanup else "model",
                         lies="loaf" if cleanup else "model", sits="synth" if cleanup else "model",
                         turns="synth" if cleanup else "model", approaches="synth" if cleanup else "model")
    res = generate(stage, pet, work / f"shot_{'clean' if cleanup else 'raw'}.usda", cfg, auto_start=True, force=True,
                   model=model)
    motions = list(res.motions.values())
    return motions, [np.rint(res.seams[name] * m.fps).astype(int) for name, m in res.motions.items()]


def evaluate_scene(stages: Sequence[str | os.PathLike], pet: str | os.PathLike | None = None, samples: int = 10,
                   seconds: float = 10.0, seed: int = 0, cleanup: bool = True, checkpoint: str | None = None,
                   reference: str | os.PathLike | None = None, reference_split: str = "val", n_boot: int = 2000,
                   starts: int = 1, progress: Callable[[str], None] | None = None, wandering=None,
                   seam_easing: bool = True) -> dict[str, Any]:
    """Run the generator on ``stages`` and measure its motions (raw, and cleaned unless ``cleanup`` is False).

    Args:
        stages: USD stages (rooms) to generate in.
        pet: the pet asset (default: the template cat).
        samples, seconds, seed: per stage, as ``pets-usd generate`` (seeded automatic start).
        cleanup: also measure the motions with the default contact clean-up.
        checkpoint: motion-model checkpoint (None: the shipped default).
        reference: a corpus folder whose ground-truth clips are measured for comparison.
        reference_split: its ``"val"`` (held-out rooms), ``"train"`` or ``"all"`` clips.
        n_boot: bootstrap resamples of the intervals.
        starts: automatic starts per stage: seeds ``seed`` .. ``seed + starts - 1``, ``samples`` each
            (APD is among the samples of one start).
        progress: called with a short line per finished step (None: silent).
        wandering: how the pet wanders (:class:`~pets_usd.generate.goals.WanderConfig`; None: its default).
        seam_easing: :attr:`~pets_usd.generate.sampling.GenerateConfig.seam_easing`.

    Returns:
        A JSON-ready document: ``info``, ``raw`` (and ``cleaned``) with ``summary``, ``per_stage``
        and ``clips``, and ``reference`` with its summary and the Wasserstein distances.

    Example:
        >>> doc = evaluate_scene(["room.usda"], samples=4, seconds=10, seed=1)  # doctest: +SKIP
        >>> doc["raw"]["summary"]["moving_fraction"]["value"]  # doctest: +SKIP
    """
    from scipy.stats import wasserstein_distance

    from pets_usd.core.species.template import default_cat
    from pets_usd.generate.goals import WanderConfig
    from pets_usd.generate.sampling import load_generator_model, model_id
    from pets_usd.generate.scene_query import SceneQuery
    from pets_usd.usd.asset import read_cat_asset, write_cat_asset
    from pets_usd.usd.scene import read_scene_geometry

    wandering = wandering or WanderConfig()
    say = progress or (lambda _msg: None)
    paths = [Path(s) for s in stages]
    for s in paths:
        if not s.is_file():
            raise InputError(s, "stage not found")
    if samples < 1 or not seconds > 0 or starts < 1:
        raise InputError(paths[0] if paths else "stages", "need at least one sample, one start and a positive length")
    model = load_generator_model(checkpoint)
    from pets_usd.generate.sampling import chain_stride

    steps, model_fps = model.cfg.num_steps, float(model.cfg.fps)
    stride = chain_stride(model.cfg)
    modes = [False, True] if cleanup else [False]
    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="pets_eval_scene_") as tmp:
        work = Path(tmp)
        pet_path = Path(pet) if pet else write_cat_asset(default_cat(), work / "cat.usda")
        template = read_cat_asset(pet_path)
        h = loco.leg_height(template.skeleton)
        for clean in modes:
            key = "cleaned" if clean else "raw"
            records, per_stage = [], {}
            for si, stage in enumerate(paths):
                scene = read_scene_geometry(stage)
                query = SceneQuery(scene, template.skeleton.body_length, float(template.points[:, 1].max()))
                for j in range(starts):
                    k_seed = seed + j
                    motions, joins = _generate_stage(stage, pet_path, model, samples, seconds, k_seed, clean, work,
                                                     wandering, seam_easing)
                    rng = np.random.default_rng([k_seed, si, 29])
                    recs = []
                    for i, (m, seams) in enumerate(zip(motions, joins)):
                        recs.append(measure_motion(f"{stage.name}:seed_{k_seed}:sample_{i}", m.root, m.so3, m.fps, template,
                                                   query, scene, rng, None, int(round(steps * m.fps / model_fps)),
                                                   seams=seams))
                    pairs = [(m.root, m.so3) for m in motions]
                    first = int(round(steps * motions[0].fps / model_fps)) + 1
                    per_stage[f"{stage}:seed_{k_seed}"] = {
                        "start": [float(v) for v in motions[0].root[0, :3, 3]],
                        "summary": {k: fn(recs) for k, (_, fn) in SCENE_SUMMARY.items()},
                        "apd_joints_cm": _apd_cm(pairs, template.skeleton, None),
                        "apd_joints_first_clip_cm": _apd_cm(pairs, template.skeleton, first),
                        "apd_path_first_clip_cm": _apd_path_cm(pairs, first),
                    }
                    records += recs
                    say(f"{key}: {stage.name} seed {k_seed}: {len(motions)} samples measured")
            apd = {k: float(np.mean([s[k] for s in per_stage.values()]))
                   for k in ("apd_joints_cm", "apd_joints_first_clip_cm", "apd_path_first_clip_cm")}
            out[key] = {"summary": summarise_records(records, n_boot, seed), "apd": apd, "per_stage": per_stage,
                        "clips": [r.to_dict() for r in records], "_records": records}
    info = {"stages": [str(p) for p in paths], "pet": str(pet) if pet else "template cat", "samples": samples,
            "seconds": seconds, "seed": seed, "starts": starts, "checkpoint": model_id(model), "leg_height_m": h, "model_fps": model_fps,
            "wandering": dataclasses.asdict(wandering),
            "seam_period_model_frames": stride, "seams": "where each motion's segments join (GenerateResult.seams)",
            "seam_easing": seam_easing,
            "bootstrap": {"resamples": n_boot, "level": 0.95, "seed": seed},
            "definitions": {k: d for k, (d, _) in SCENE_SUMMARY.items()}}
    doc: dict[str, Any] = {"info": info}
    if reference is not None:
        refs = reference_records(reference, reference_split, steps, model_fps, seed)
        gt_w = np.concatenate([r.windows for r in refs])
        ref_doc = {"corpus": str(reference), "split": reference_split, "clips": len(refs),
                   "summary": summarise_records(refs, n_boot, seed), "window_frames": steps, "wasserstein": {}}
        for key in out:
            gen_w = np.concatenate([r.windows for r in out[key]["_records"]])
            ref_doc["wasserstein"][key] = {
                "path_m": float(wasserstein_distance(gen_w[:, 0], gt_w[:, 0])) if len(gen_w) and len(gt_w) else float("nan"),
                "net_m": float(wasserstein_distance(gen_w[:, 1], gt_w[:, 1])) if len(gen_w) and len(gt_w) else float("nan"),
                "median_window_path_m": float(np.median(gen_w[:, 0])) if len(gen_w) else float("nan"),
                "median_window_net_m": float(np.median(gen_w[:, 1])) if len(gen_w) else float("nan"),
            }
        ref_doc["median_window_path_m"] = float(np.median(gt_w[:, 0]))
        ref_doc["median_window_net_m"] = float(np.median(gt_w[:, 1]))
        ref_doc["per_clip"] = [r.to_dict() for r in refs]
        doc["reference"] = ref_doc
    for key in out:
        out[key].pop("_records")
        doc[key] = out[key]
    return doc


def _apd_path_cm(motions: Sequence[tuple[np.ndarray, np.ndarray]], frames: int) -> float:
    import torch

    from pets_usd.model.metrics import apd

    paths = np.stack([root[:frames, None, :3, 3] for root, _ in motions])
    return 100 * apd(torch.from_numpy(paths))


def _finite(obj):
    """JSON-safe copy: nan and inf become None."""
    if isinstance(obj, float):
        return obj if np.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def write_json(doc: dict[str, Any], path: str | os.PathLike, force: bool = False) -> Path:
    """Write the evaluation document (nan as null), atomically; refuses to overwrite without ``force``."""
    from pets_usd.core.io import atomic_write_text

    return atomic_write_text(path, json.dumps(_finite(doc), indent=2, sort_keys=True) + "\n", force)
