"""Benchmark the procedural corpus and the dataset on this machine.

1. Corpus build time: ``--scenes`` rooms x ``--clips`` clips, with 1 worker (the baseline)
   and with ``--workers`` workers, in the same run; prints the speed-up ratio and the time
   extrapolated (linearly in rooms, which are independent jobs) to 200 rooms x 20 clips.
   ``--full`` builds the real 200 x 20 instead of extrapolating (about an hour on 2 cores).
2. Dataset throughput (samples/s and shots/s): opening the corpus and drawing every sample,
   cold (no cache, USD read) against cached (safetensors cache written by the cold pass),
   in the same run; prints the ratio.

Usage: python benchmarks/bench_synth.py [--scenes 4] [--clips 20] [--workers 2] [--full]
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path


def build(out: Path, scenes: int, clips: int, workers: int, seed: int = 0) -> float:
    from pets_usd.synth.corpus import CorpusConfig, build_corpus

    if out.exists():
        shutil.rmtree(out)
    t = time.perf_counter()
    build_corpus(out, CorpusConfig(scenes=scenes, clips_per_scene=clips, seed=seed), workers=workers)
    return time.perf_counter() - t


def load(folder: Path, cache: Path | None) -> tuple[float, float, int, int]:
    from pets_usd.data import ClipDataset, DataConfig

    t = time.perf_counter()
    ds = ClipDataset(folder, DataConfig(cache_dir=cache, augment=True), split="all")
    t_open = time.perf_counter() - t
    t = time.perf_counter()
    for i in range(len(ds)):
        ds[i]
    t_draw = time.perf_counter() - t
    return t_open, t_draw, len(ds), len(ds.clips)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", type=int, default=4)
    ap.add_argument("--clips", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--full", action="store_true", help="build 200 x 20 for real")
    args = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    torch.set_num_threads(1)
    from pets_usd.core.species.template import default_cat

    default_cat()  # build the template once (forked workers inherit it)
    scenes = 200 if args.full else args.scenes
    tmp = Path(tempfile.mkdtemp(prefix="bench_synth_"))
    try:
        t1 = build(tmp / "one", scenes, args.clips, 1) if not args.full else float("nan")
        tw = build(tmp / "many", scenes, args.clips, args.workers)
        n = scenes * args.clips
        print(f"corpus build, {scenes} rooms x {args.clips} clips ({n} clips):")
        if not args.full:
            print(f"  1 worker  : {t1:7.1f} s  ({t1 / n:.2f} s/clip)   [baseline]")
        print(f"  {args.workers} workers : {tw:7.1f} s  ({tw / n:.2f} s/clip)")
        if not args.full:
            print(f"  speed-up {args.workers} workers vs 1: {t1 / tw:.2f}x")
            est = tw * 200 / scenes
            print(f"  200 x 20 extrapolated from {scenes} rooms with {args.workers} workers: {est / 60:.1f} min")
        corpus = tmp / "many"
        cache = tmp / "cache"
        o_cold, d_cold, samples, shots = load(corpus, cache)
        o_warm, d_warm, _, _ = load(corpus, cache)
        print(f"dataset, {shots} shots, {samples} samples (T = 64):")
        print(f"  cold   : open {o_cold:6.2f} s ({shots / o_cold:7.1f} shots/s), "
              f"draw {samples / d_cold:7.1f} samples/s, end to end {samples / (o_cold + d_cold):7.1f} samples/s [baseline]")
        print(f"  cached : open {o_warm:6.2f} s ({shots / o_warm:7.1f} shots/s), "
              f"draw {samples / d_warm:7.1f} samples/s, end to end {samples / (o_warm + d_warm):7.1f} samples/s")
        print(f"  cached vs cold, end to end: {(o_cold + d_cold) / (o_warm + d_warm):.2f}x; open: {o_cold / o_warm:.1f}x")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
