"""Evaluate a motion model on held-out clips: the paper's metrics and physical ones.

For each clip: the posterior-mean reconstruction (Recon) and ``num_samples`` motions sampled
from the clip's own conditions and start pose (everything else). Jump frames (ground-truth
labels jump_up/jump_down) are excluded from the floating, penetration and skating metrics; the
generated motion is judged on the ground truth's jump frames because the model does not output
labels. The same metrics of the ground-truth motion are reported as a reference row.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import torch

from pets_usd.model import metrics
from pets_usd.core.io import atomic_path, atomic_write_text, check_writable

# metric name -> (description, unit, lower_is_better)
METRICS: dict[str, tuple[str, str, bool | None]] = {
    "recon_l1_cm": ("Recon: L1 of reconstructed vs ground-truth root path (paper)", "cm", True),
    "diversity_l1_cm": ("Diversity: L1 of samples vs ground-truth root path (paper)", "cm", None),
    "floating_cm": ("Floating error: Chamfer(G_t P_limb, P_bg), jump frames excluded (paper)", "cm", True),
    "penetration_cm": ("Lowest paw below the scene surface (mean depth)", "cm", True),
    "paw_floating_cm": ("Lowest paw above the scene surface (mean height)", "cm", True),
    "skating_ratio": ("Paw skating ratio (contact < 5 cm, speed > 0.5 m/s)", "", True),
    "jerk": ("Joint jerk (mean norm of d3x/dt3)", "m/s^3", True),
    "apd_path_cm": ("APD of root paths among samples", "cm", None),
    "apd_joints_cm": ("APD of world joint positions among samples", "cm", None),
    "min_ade_path_cm": ("Best-of-N minADE, root path", "cm", True),
    "min_ade_joints_cm": ("Best-of-N minADE, world joints", "cm", True),
    "mean_ade_path_cm": ("Mean ADE of all samples to the ground truth, root path (a calibrated generator's equals its APD)",
                         "cm", None),
    # locomotion (pets_usd.model.locomotion), pooled over all samples of all clips
    "moving_fraction": ("Share of frames faster than a slow walk (Froude >= 0.02)", "", None),
    "path_m_per_10s": ("Horizontal root path per 10 s (median)", "m", None),
    "median_net_m": ("Net root displacement over the clip (median)", "m", None),
    "wasserstein_path_m": ("Wasserstein distance of clip path length to the ground truth's", "m", True),
    "wasserstein_net_m": ("Wasserstein distance of clip net displacement to the ground truth's", "m", True),
    "planted_while_moving": ("Share of moving frames with a paw in stance (body-relative speed, sole within 5 cm)", "", None),
    "stride_law_share": ("Share of locomotion runs (>= 1 s) with stride within 0.67-1.5x of 2.3 Fr^0.3", "", None),
    "glide_fraction": ("Share of locomotion runs without a complete stride (no steps)", "", True),
    "duty_factor": ("Stance share per paw in runs that step", "", None),
}
# metrics summarised over all sampled motions together (with bootstrap intervals), not averaged per clip
LOCOMOTION_METRICS = ("moving_fraction", "path_m_per_10s", "planted_while_moving", "stride_law_share", "glide_fraction",
                      "duty_factor")
PATH_METRICS = ("median_net_m", "wasserstein_path_m", "wasserstein_net_m")
Tensor = torch.Tensor
REFERENCE_METRICS = ("floating_cm", "penetration_cm", "paw_floating_cm", "skating_ratio", "jerk", "median_net_m",
                     *LOCOMOTION_METRICS)


@dataclass
class EvalResult:
    """Mean metrics over clips, the ground-truth reference, per-clip values, and bootstrap
    intervals (``intervals[row][metric] = [lo, hi]``, row ``"model"`` or ``"ground_truth"``)."""

    metrics: dict[str, float]
    reference: dict[str, float]
    per_clip: list[dict[str, float]] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)
    examples: list[dict[str, Any]] = field(default_factory=list)  # a few paths for the plots
    intervals: dict[str, dict[str, list[float]]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"metrics": self.metrics, "ground_truth_reference": self.reference, "info": self.info, "per_clip": self.per_clip,
                "intervals": self.intervals}


def _physical(g: Tensor, a: Tensor, skeleton, p_bg: Tensor, mask: Tensor, fps: float) -> dict[str, float]:
    """Paw and joint metrics of motions g [N, F, 4, 4], a [N, F, J, 3]."""
    from pets_usd.core.kinematics.skinning import joint_world_positions
    from pets_usd.core.species.quad import PAW_HEIGHT

    joints = joint_world_positions(skeleton, a.double(), g.double()).float()  # [N, F, J, 3]
    paws = joints[:, :, list(skeleton.paw_joints)]
    heights = metrics.signed_heights(paws, p_bg) - PAW_HEIGHT  # paw sole above the surface
    lowest = heights.amin(-1)
    pen, flo = metrics.penetration_floating(lowest, mask)
    return {
        "penetration_cm": 100 * pen,
        "paw_floating_cm": 100 * flo,
        "skating_ratio": metrics.skating_ratio(paws, heights, fps, mask),
        "jerk": metrics.jerk(joints, fps),
        "_joints": joints,
        "_heights": heights,
    }


def _locomotion(g: Tensor, a: Tensor, heights: Tensor, skeleton, fps: float) -> list:
    """Locomotion reports of motions g [N, F, 4, 4], a [N, F, J, 3] with paw sole heights [N, F, P]."""
    from pets_usd.model.locomotion import analyse_motion

    return [analyse_motion(g[i].double().numpy(), a[i].double().numpy(), fps, skeleton, heights[i].double().numpy())
            for i in range(g.shape[0])]



@torch.no_grad()
def evaluate(
    model,
    clips: Sequence[Mapping[str, Tensor]] | Any,
    num_samples: int = 10,
    seed: int = 0,
    max_clips: int | None = None,
    progress: bool = False,
    skeleton=None,
    limb_points: int = 64,
) -> EvalResult:
    """Evaluate ``model`` on a dataset of unbatched clips (pets_usd.data batch contract).

    Args:
        model: a MotionModel (eval mode is set).
        clips: indexable dataset of clip dicts.
        num_samples: N samples per clip (Diversity, APD, minADE).
        seed: seed of the sample draws (clip i uses seed * 100003 + i).
        max_clips: evaluate at most this many clips, spread evenly over the dataset.
        skeleton: the skeleton that A drives (default: the quad cat).
        limb_points: the floating error uses this many of P_limb's points (evenly strided; the
            Chamfer of 256 points x 2048 background points x 65 frames x N samples dominates the
            evaluation time on a CPU).

    Returns:
        EvalResult; every metric is a mean over clips.

    Example:
        >>> res = evaluate(load_default_model(), ClipDataset("corpus", split="val"))  # doctest: +SKIP
    """
    import numpy as np
    from scipy.stats import wasserstein_distance
    from tqdm import tqdm

    from pets_usd.core.species.quad import quad_skeleton
    from pets_usd.model.locomotion import summarise, window_paths

    skeleton = skeleton or quad_skeleton()
    model.eval()
    fps = float(model.cfg.fps)
    from pets_usd.model.train import spread

    chosen = spread(len(clips), max_clips)
    n = len(chosen)
    per_clip, refs, examples = [], [], []
    loco_s, loco_gt, win_s, win_gt = [], [], [], []
    for i in tqdm(chosen, desc="eval", disable=not progress):
        c = {k: torch.as_tensor(v) for k, v in clips[i].items()}
        jump = c.get("jump", torch.zeros(c["g"].shape[0], dtype=torch.bool)).bool()
        mask = ~jump
        limb = c["p_limb"][:: max(1, c["p_limb"].shape[0] // limb_points)][:limb_points]
        batch = {k: v[None] for k, v in c.items()}
        g_rec, _ = model.reconstruct(batch)
        gen = torch.Generator().manual_seed(seed * 100_003 + i)
        cond = {"p_bg": c["p_bg"], "p_limb": c["p_limb"], "d_fg": c["d_fg"], "g0": c["g"][0], "a0": c["a"][0]}
        # the clip's past, as a chained clip gets it; no goal: the paper's metrics are of free samples
        cond.update({k: c[k] for k in ("hist", "a_prev") if k in c})
        g_s, a_s = model.sample(cond, num_samples, gen)
        row = {
            "recon_l1_cm": 100 * metrics.recon_l1(g_rec[0], c["g"]),
            "diversity_l1_cm": 100 * metrics.diversity_l1(g_s, c["g"]),
            "floating_cm": 100 * metrics.floating_error(g_s, limb, c["p_bg"], mask),
        }
        phys = _physical(g_s, a_s, skeleton, c["p_bg"], mask, fps)
        joints = phys.pop("_joints")
        loco_s += _locomotion(g_s, a_s, phys.pop("_heights"), skeleton, fps)
        row.update(phys)
        path = g_s[:, :, None, :3, 3]
        gt_phys = _physical(c["g"][None], c["a"][None], skeleton, c["p_bg"], mask, fps)
        gt_joints = gt_phys.pop("_joints")[0]
        loco_gt += _locomotion(c["g"][None], c["a"][None], gt_phys.pop("_heights"), skeleton, fps)
        steps = c["g"].shape[0] - 1
        win_s += [window_paths(gi.double().numpy(), steps) for gi in g_s]
        win_gt.append(window_paths(c["g"].double().numpy(), steps))
        row["apd_path_cm"] = 100 * metrics.apd(path)
        row["apd_joints_cm"] = 100 * metrics.apd(joints)
        gt_path = c["g"][:, None, :3, 3]
        row["min_ade_path_cm"] = 100 * metrics.min_ade(path, gt_path)
        row["min_ade_joints_cm"] = 100 * metrics.min_ade(joints, gt_joints)
        row["mean_ade_path_cm"] = 100 * metrics.mean_ade(path, gt_path)
        per_clip.append(row)
        ref = {"floating_cm": 100 * metrics.floating_error(c["g"][None], limb, c["p_bg"], mask), **gt_phys}
        refs.append(ref)
        if len(examples) < 4:
            examples.append({"gt": c["g"][:, :3, 3].tolist(), "rec": g_rec[0, :, :3, 3].tolist(), "samples": g_s[:, :, :3, 3].tolist()})
    mean = lambda rows, k: float(sum(r[k] for r in rows) / max(1, len(rows)))  # noqa: E731
    averaged = [k for k in METRICS if k not in LOCOMOTION_METRICS and k not in PATH_METRICS]
    model_row = {k: mean(per_clip, k) for k in averaged}
    ref_row = {k: mean(refs, k) for k in REFERENCE_METRICS if k in averaged}
    s_sum, gt_sum = summarise(loco_s, seed=seed), summarise(loco_gt, seed=seed)
    model_row.update({k: s_sum[k]["value"] for k in LOCOMOTION_METRICS})
    ref_row.update({k: gt_sum[k]["value"] for k in LOCOMOTION_METRICS})
    ws, wg = np.concatenate(win_s) if win_s else np.zeros((0, 2)), np.concatenate(win_gt) if win_gt else np.zeros((0, 2))
    model_row["median_net_m"] = float(np.median(ws[:, 1])) if len(ws) else float("nan")
    ref_row["median_net_m"] = float(np.median(wg[:, 1])) if len(wg) else float("nan")
    for k, col in (("wasserstein_path_m", 0), ("wasserstein_net_m", 1)):
        model_row[k] = float(wasserstein_distance(ws[:, col], wg[:, col])) if len(ws) and len(wg) else float("nan")
    return EvalResult(
        metrics=model_row,
        reference=ref_row,
        per_clip=per_clip,
        info={"clips": n, "num_samples": num_samples, "seed": seed, "fps": fps, "floating_limb_points": limb_points,
              "bootstrap": "95 % percentile intervals over sampled motions (model) / clips (ground truth), 2000 resamples"},
        examples=examples,
        intervals={"model": {k: s_sum[k]["ci"] for k in LOCOMOTION_METRICS},
                   "ground_truth": {k: gt_sum[k]["ci"] for k in LOCOMOTION_METRICS}},
    )


def markdown_table(rows: Mapping[str, Mapping[str, float]], keys: Sequence[str] | None = None) -> str:
    """A Markdown table: one row per name, one column per metric (with units and direction)."""
    keys = list(keys or METRICS)
    head = []
    for k in keys:
        unit, better = METRICS[k][1], METRICS[k][2]
        arrow = " (lower better)" if better else ""
        head.append(f"{k}{' [' + unit + ']' if unit else ''}{arrow}")
    lines = ["| model | " + " | ".join(head) + " |", "|---|" + "---|" * len(keys)]
    for name, vals in rows.items():
        lines.append(f"| {name} | " + " | ".join(f"{vals[k]:.3f}" if k in vals else "-" for k in keys) + " |")
    return "\n".join(lines) + "\n"


def write_report(result: EvalResult, out_dir: str | os.PathLike, title: str = "Motion model evaluation", force: bool = False) -> list[Path]:
    """Write ``metrics.json``, ``metrics.md`` and PNG plots into ``out_dir``; returns the paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    names = ["metrics.json", "metrics.md", "paths.png", "per_clip.png"]
    for nm in names:
        check_writable(out / nm, force)
    out.mkdir(parents=True, exist_ok=True)
    written = [atomic_write_text(out / "metrics.json", json.dumps(result.to_dict(), indent=2, sort_keys=True) + "\n", force)]
    md = [f"# {title}", "", f"{result.info.get('clips')} clips, {result.info.get('num_samples')} samples each, seed {result.info.get('seed')}.", ""]
    md.append(markdown_table({"model": result.metrics, "ground truth": result.reference}))
    md += ["", "| metric | meaning |", "|---|---|"] + [f"| {k} | {v[0]} |" for k, v in METRICS.items()]
    written.append(atomic_write_text(out / "metrics.md", "\n".join(md) + "\n", force))
    # top-down paths (x, z) of a few clips
    k = max(1, len(result.examples))
    fig, axes = plt.subplots(1, k, figsize=(3.2 * k, 3.2), squeeze=False)
    for ax, ex in zip(axes[0], result.examples):
        for s in ex["samples"]:
            xs = [p[0] for p in s]
            zs = [p[2] for p in s]
            ax.plot(xs, zs, color="tab:blue", alpha=0.35, lw=1)
        ax.plot([p[0] for p in ex["gt"]], [p[2] for p in ex["gt"]], color="k", lw=2, label="ground truth")
        ax.plot([p[0] for p in ex["rec"]], [p[2] for p in ex["rec"]], color="tab:red", lw=1.5, ls="--", label="recon")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("z [m]")
    axes[0][0].legend(fontsize=7)
    fig.suptitle("root paths from above: ground truth, reconstruction, samples (blue)")
    fig.tight_layout()
    with atomic_path(out / "paths.png", force) as tmp:
        fig.savefig(tmp, dpi=100, metadata={"Software": None})
    plt.close(fig)
    written.append(out / "paths.png")
    fig, axes = plt.subplots(1, 3, figsize=(10, 3))
    for ax, key in zip(axes, ("floating_cm", "recon_l1_cm", "skating_ratio")):
        ax.hist([r[key] for r in result.per_clip], bins=20, color="tab:green")
        ax.set_title(key, fontsize=9)
    fig.tight_layout()
    with atomic_path(out / "per_clip.png", force) as tmp:
        fig.savefig(tmp, dpi=100, metadata={"Software": None})
    plt.close(fig)
    written.append(out / "per_clip.png")
    return written


def ablation_rows(results: Mapping[str, Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One object per row (``name`` + each metric by name) from {row name: metrics.json document}."""
    rows = []
    for name, doc in results.items():
        m = doc["metrics"] if "metrics" in doc else doc
        rows.append({"name": name, **{k: float(m[k]) for k in METRICS if k in m}})
    return rows


def read_report(folder: str | os.PathLike) -> dict[str, Any]:
    """The metrics.json document of one report folder; InputError naming the file if unreadable."""
    from pets_usd.core.errors import InputError

    p = Path(folder) / "metrics.json"
    try:
        return json.loads(p.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise InputError(p, f"unreadable evaluation report ({exc.__class__.__name__})") from None


def read_reports(reports: Mapping[str, str | os.PathLike]) -> dict[str, dict[str, Any]]:
    """{row name: metrics.json document} from {row name: report folder}."""
    return {name: read_report(folder) for name, folder in reports.items()}


def mean_report(docs: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The metric-by-metric mean of several metrics.json documents (e.g. one per training seed)."""
    keys = [k for k in METRICS if all(k in d["metrics"] for d in docs)]
    return {"metrics": {k: sum(float(d["metrics"][k]) for d in docs) / len(docs) for k in keys}}


def paired_difference(a_docs: Sequence[Mapping[str, Any]], b_docs: Sequence[Mapping[str, Any]], metric: str,
                      n_boot: int = 2000, seed: int = 0) -> dict[str, float]:
    """Mean per-clip difference ``a - b`` of ``metric`` between two models, with its bootstrap interval.

    ``a_docs[k]`` and ``b_docs[k]`` are metrics.json documents of the same held-out clips (one pair
    per training seed, evaluated with the same options), so each clip is compared with itself; the
    pairs of all seeds are pooled and resampled.

    Returns:
        {"mean": ..., "lo": ..., "hi": ..., "a_lower_share": share of pairs where a < b, "pairs": n}.

    Example:
        >>> a = {"per_clip": [{"floating_cm": 1.0}, {"floating_cm": 2.0}]}
        >>> b = {"per_clip": [{"floating_cm": 1.5}, {"floating_cm": 2.5}]}
        >>> paired_difference([a], [b], "floating_cm")["mean"]
        -0.5
    """
    import numpy as np

    from pets_usd.model.locomotion import bootstrap_ci

    if len(a_docs) != len(b_docs):
        raise ValueError(f"paired_difference: {len(a_docs)} documents against {len(b_docs)}")
    diffs = []
    for a, b in zip(a_docs, b_docs):
        ca, cb = a["per_clip"], b["per_clip"]
        if len(ca) != len(cb):
            raise ValueError(f"paired_difference: {len(ca)} clips against {len(cb)}; evaluate both on the same clips")
        diffs += [float(x[metric]) - float(y[metric]) for x, y in zip(ca, cb)]
    d = np.asarray(diffs)
    lo, hi = bootstrap_ci(diffs, n_boot=n_boot, seed=seed)
    return {"mean": float(d.mean()), "lo": lo, "hi": hi, "a_lower_share": float((d < 0).mean()), "pairs": len(d)}


def write_ablation_json(reports: Mapping[str, Any], path: str | os.PathLike, force: bool = False) -> list[dict[str, Any]]:
    """Write the ablation rows (one object per row: name + each metric by name) as JSON; returns them.

    Args:
        reports: {row name: report folder, or a list of folders whose metrics are averaged}.

    Example:
        >>> write_ablation_json({"full": ["runs/eval_full", "runs/eval_full_s1"]}, "docs/ablation.json")  # doctest: +SKIP
    """
    docs = {name: mean_report([read_report(f) for f in folders]) if isinstance(folders, (list, tuple)) else read_report(folders)
            for name, folders in reports.items()}
    rows = ablation_rows(docs)
    atomic_write_text(path, json.dumps(rows, indent=2) + "\n", force)
    return rows
