"""Motion-model speed: training steps/s at batch 16 and sampling latency, with in-run baselines.

    python benchmarks/bench_model.py [--threads 2] [--steps 10]

Prints, measured side by side in this run:
  * training steps/s of the full model at batch 16, against the same model without the floating
    loss (baseline): the ratio is the cost of L_CDD;
  * sampling latency of one clip and of 10 clips in one batched call, against 10 sequential
    one-clip calls (baseline): the ratio is the speed-up of batching.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import torch


def _batch(cfg, B: int, gen: torch.Generator) -> dict[str, torch.Tensor]:
    from pets_usd.core.geometry.rotations import yaw_matrix
    from pets_usd.core.geometry.se3 import make_rigid

    T = cfg.num_steps
    yaw = torch.cumsum(torch.randn(B, T + 1, generator=gen) * 0.02, 1)
    pos = torch.cumsum(torch.rand(B, T + 1, 3, generator=gen) * 0.02, 1)
    pos[:, :, 1] = 0
    pos -= pos[:, :1].clone()
    yaw -= yaw[:, :1].clone()
    floor = torch.rand(B, cfg.num_bg_points, 3, generator=gen) * 3 - 1.5
    floor[..., 1] = 0
    return {
        "p_bg": floor,
        "p_limb": torch.rand(B, cfg.num_limb_points, 3, generator=gen) * 0.2,
        "d_fg": torch.full((B, 1), 0.15),
        "g": make_rigid(yaw_matrix(yaw), pos),
        "a": torch.randn(B, T + 1, cfg.num_joints, 3, generator=gen) * 0.1,
    }


def train_rate(cfg, steps: int, B: int = 16) -> float:
    from pets_usd.model import MotionModel, relative_steps

    torch.manual_seed(0)
    m = MotionModel(cfg)
    opt = torch.optim.Adam(m.parameters(), 5e-4)
    batch = _batch(cfg, B, torch.Generator().manual_seed(0))
    m.set_statistics(relative_steps(batch["g"]), batch["a"])
    for i in range(steps + 2):
        if i == 2:
            t0 = time.perf_counter()
        out = m(batch, torch.randn(B, cfg.latent_trajectory), torch.randn(B, cfg.latent_articulation))
        opt.zero_grad()
        out["loss"].backward()
        opt.step()
    return steps / (time.perf_counter() - t0)


def sample_latency(model, cond, n: int, repeats: int, sequential: bool = False) -> float:
    model.sample(cond, n, torch.Generator().manual_seed(99))  # warm-up (allocator, oneDNN kernels for this shape)
    best = float("inf")
    for r in range(repeats):
        gen = torch.Generator().manual_seed(r)
        t0 = time.perf_counter()
        if sequential:
            for _ in range(n):
                model.sample(cond, 1, gen)
        else:
            model.sample(cond, n, gen)
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--threads", type=int, default=2, help="torch threads (default 2)")
    ap.add_argument("--steps", type=int, default=10, help="timed training steps per variant")
    ap.add_argument("--repeats", type=int, default=5, help="repeats of each sampling measurement (best is kept)")
    ap.add_argument("--checkpoint", default="default", help="checkpoint for sampling ('default' = shipped; 'fresh' = untrained)")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    from pets_usd.model import MotionModel, ModelConfig, load_default_model, load_model

    cfg = ModelConfig()
    full = train_rate(cfg, a.steps)
    base = train_rate(dataclasses.replace(cfg, use_cdd=False), a.steps)
    print(f"threads {a.threads}, batch 16, T {cfg.num_steps}, N_bg {cfg.num_bg_points}")
    print(f"train steps/s full model     : {full:.3f}")
    print(f"train steps/s w/o L_CDD (base): {base:.3f}")
    print(f"ratio full / baseline         : {full / base:.3f}")
    if a.checkpoint == "fresh":
        model = MotionModel(cfg).eval()
    else:
        model = load_default_model() if a.checkpoint == "default" else load_model(a.checkpoint)
    b = _batch(model.cfg, 1, torch.Generator().manual_seed(1))
    cond = {"p_bg": b["p_bg"][0], "p_limb": b["p_limb"][0], "d_fg": b["d_fg"][0]}
    one = sample_latency(model, cond, 1, a.repeats)
    ten = sample_latency(model, cond, 10, a.repeats)
    seq = sample_latency(model, cond, 10, a.repeats, sequential=True)
    print(f"sample latency 1 clip         : {one * 1000:.1f} ms")
    print(f"sample latency 10 clips       : {ten * 1000:.1f} ms (one batched call)")
    print(f"sample latency 10 x 1 (base)  : {seq * 1000:.1f} ms (sequential)")
    print(f"ratio batched / sequential    : {ten / seq:.3f}")


if __name__ == "__main__":
    main()
