"""End-to-end generation latency on a ~1M-triangle stage: stage reading, start checks, model, authoring;
cold (no scene cache) and with the scene cache, in one run. Prints each part and the cached/cold ratio.

    python benchmarks/bench_generate.py [--triangles 1000000] [--checkpoint CKPT]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _stages import big_room  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--triangles", type=int, default=1_000_000)
    parser.add_argument("--checkpoint", default=None, help="default: the shipped checkpoint")
    args = parser.parse_args()
    from pets_usd.generate.sampling import GenerateConfig, generate, load_generator_model
    from pets_usd.core.species.template import default_cat
    from pets_usd.usd.asset import write_cat_asset

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        os.environ["PETS_USD_CACHE_DIR"] = str(tmp / "cache")
        t0 = time.perf_counter()
        room = big_room(tmp / "room.usdc", args.triangles)
        print(f"built stage with ~{args.triangles:,} triangles in {time.perf_counter() - t0:.1f} s")
        write_cat_asset(default_cat(), tmp / "cat.usda")
        model = load_generator_model(args.checkpoint)
        runs = {}
        for label in ("cold", "cached"):
            cfg = GenerateConfig(samples=1, seconds=4.0, seed=0, use_cache=True)
            t0 = time.perf_counter()
            res = generate(room, tmp / "cat.usda", tmp / label / "shot.usda", cfg, start="-3.5,0,-4.5,90", model=model)
            total = time.perf_counter() - t0
            runs[label] = (total, res.timings, res.scene_from_cache)
        for label, (total, timings, hit) in runs.items():
            parts = ", ".join(f"{k} {v:.3f}s" for k, v in timings.items())
            print(f"{label:6s} total {total:.3f}s (scene cache hit: {hit}): {parts}")
        print(f"ratio cold/cached total: {runs['cold'][0] / runs['cached'][0]:.2f}x; "
              f"stage_read cold/cached: {runs['cold'][1]['stage_read'] / max(runs['cached'][1]['stage_read'], 1e-9):.1f}x")


if __name__ == "__main__":
    main()
