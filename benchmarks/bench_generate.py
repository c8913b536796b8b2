"""End-to-end generation latency on a ~1M-triangle stage: stage reading, start checks, model, authoring.

Three things are measured separately, in one run:

- ``first``: the first call in the process (imports, torch and USD warm-up, empty scene cache);
  reported on its own, never used as the baseline;
- ``cold``: a warm process with an emptied scene cache (the stage is read and triangulated);
- ``warm``: the same warm process with the scene cache filled by the cold run.

``cold`` and ``warm`` alternate ``--repeats`` times (the cache folder emptied before each cold
run); the best of each is reported with the cold/warm ratio, so the ratio is the scene cache's
gain alone, not the process warm-up's.

    python benchmarks/bench_generate.py [--triangles 1000000] [--checkpoint CKPT] [--repeats 2]
"""

from __future__ import annotations

import argparse
import os
import shutil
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
    parser.add_argument("--repeats", type=int, default=2)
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
        cache = tmp / "cache"

        def run(label: str) -> tuple[float, dict, bool]:
            cfg = GenerateConfig(samples=1, seconds=4.0, seed=0, use_cache=True)
            t0 = time.perf_counter()
            res = generate(room, tmp / "cat.usda", tmp / label / "shot.usda", cfg, start="-3.5,0,-4.5,90", model=model,
                           force=True)
            return time.perf_counter() - t0, res.timings, res.scene_from_cache

        runs = {"first": [run("first")], "cold": [], "warm": []}
        for _ in range(args.repeats):
            shutil.rmtree(cache, ignore_errors=True)
            runs["cold"].append(run("cold"))
            runs["warm"].append(run("warm"))
        assert not runs["first"][0][2] and not any(r[2] for r in runs["cold"]) and all(r[2] for r in runs["warm"])
        best = {label: min(rs, key=lambda r: r[0]) for label, rs in runs.items()}
        for label, (total, timings, hit) in best.items():
            parts = ", ".join(f"{k} {v:.3f}s" for k, v in timings.items())
            every = ", ".join(f"{r[0]:.3f}" for r in runs[label])
            print(f"{label:5s} best total {total:.3f}s of [{every}] (scene cache hit: {hit}): {parts}")
        cold, warm = best["cold"], best["warm"]
        print(f"warm process, ratio cold/warm scene cache: total {cold[0] / warm[0]:.2f}x; "
              f"stage_read {cold[1]['stage_read'] / max(warm[1]['stage_read'], 1e-9):.1f}x; "
              f"first call / warm-process cold: {best['first'][0] / cold[0]:.2f}x")
        _affordance_lines(room, tmp, model, cache, args.repeats)


def _affordance_lines(room, tmp: Path, model, cache: Path, repeats: int) -> None:
    """Affordances plus 3 samples x 10 s (wandering: every clip gets a planned goal), cold and cached.

    ``cold`` empties the cache folder first (scene geometry and affordances are both rebuilt);
    ``cached`` reuses both. Printed as their own lines, with the affordance part on its own.
    """
    from pets_usd.generate.sampling import GenerateConfig, generate

    def run(label: str) -> tuple[float, dict, float]:
        cfg = GenerateConfig(samples=3, seconds=10.0, seed=0, use_cache=True)
        c0 = time.process_time()  # this process's CPU seconds: comparable on a shared, loaded machine
        t0 = time.perf_counter()
        res = generate(room, tmp / "cat.usda", tmp / f"aff_{label}" / "shot.usda", cfg, start="-3.5,0,-4.5,90",
                       model=model, force=True)
        hit = res.scene_from_cache and res.plan.from_cache
        assert hit == (label == "cached"), (label, res.scene_from_cache, res.plan.from_cache)
        return time.perf_counter() - t0, res.timings, time.process_time() - c0

    runs: dict[str, list] = {"cold": [], "cached": []}
    for _ in range(repeats):
        shutil.rmtree(cache, ignore_errors=True)
        runs["cold"].append(run("cold"))
        runs["cached"].append(run("cached"))
    for label, rs in runs.items():
        total, timings, cpu = min(rs, key=lambda r: r[0])
        parts = ", ".join(f"{k} {v:.3f}s" for k, v in timings.items())
        print(f"affordances + 3 samples x 10 s, {label:6s}: best total {total:.3f}s (CPU {cpu:.3f}s) of "
              f"[{', '.join(f'{r[0]:.3f}' for r in rs)}]; affordances {timings['affordances']:.3f}s; {parts}")

if __name__ == "__main__":
    main()
