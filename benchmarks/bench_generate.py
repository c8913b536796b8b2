"""End-to-end generation latency on a ~1M-triangle stage: stage reading, start checks, model, authoring.

Three things are measured separately, in one run:

- ``first``: the first call in the process (imports, torch and USD warm-up, empty scene cache);
  reported on its own, never used as the baseline;
- ``cold``: a warm process with an emptied scene cache (the stage is read and triangulated);
- ``warm``: the same warm process with the scene cache filled by the cold run.

``cold`` and ``warm`` alternate ``--repeats`` times (the cache folder emptied before each cold
run); the best of each is reported with the cold/warm ratio, so the ratio is the scene cache's
gain alone, not the process warm-up's.

Then affordances plus 3 samples x 10 s (wandering), as ``cold`` (empty cache folder), ``cached``
(this process's scene and what is derived from it reused), ``cached, new process`` (the scene and
its derived arrays read from the cache folder, ray structures rebuilt: what a second CLI run does)
and ``baseline``: the cached path without per-scene reuse, as before it (a fresh scene object every
call, so normals, tiles and ray structures are rebuilt; conditions cropped, sampled and measured per
clip by the per-crop functions), measured in the same run so its ratio holds on a loaded machine.

    python benchmarks/bench_generate.py [--triangles 1000000] [--checkpoint CKPT] [--repeats 2] [--threads N]
"""

from __future__ import annotations

import argparse
import contextlib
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
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: leave as is)")
    args = parser.parse_args()
    if args.threads:
        import torch

        torch.set_num_threads(args.threads)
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
    """Affordances plus 3 samples x 10 s (wandering: every clip gets a planned goal): cold, cached,
    cached as a new process would be, and the pre-reuse baseline (see the module docstring).

    ``cold`` empties the cache folder first (scene geometry and affordances are both rebuilt); the
    others reuse both. Printed as their own lines, with the affordance part on its own, then the ratios.
    """
    from pets_usd.generate.sampling import GenerateConfig, generate
    from pets_usd.usd import scene_cache

    def run(label: str) -> tuple[float, dict, float]:
        cfg = GenerateConfig(samples=3, seconds=10.0, seed=0, use_cache=True)
        if label == "new process":
            scene_cache.clear_memory()
        c0 = time.process_time()  # this process's CPU seconds: comparable on a shared, loaded machine
        t0 = time.perf_counter()
        with _baseline() if label == "baseline" else contextlib.nullcontext():
            res = generate(room, tmp / "cat.usda", tmp / f"aff_{label.replace(' ', '_')}" / "shot.usda", cfg,
                           start="-3.5,0,-4.5,90", model=model, force=True)
        hit = res.scene_from_cache and res.plan.from_cache
        assert hit == (label != "cold"), (label, res.scene_from_cache, res.plan.from_cache)
        return time.perf_counter() - t0, res.timings, time.process_time() - c0, res

    runs: dict[str, list] = {"cold": [], "cached": [], "new process": [], "baseline": []}
    for _ in range(repeats):
        shutil.rmtree(cache, ignore_errors=True)
        for label in runs:
            runs[label].append(run(label))
    layers = {label: [Path(p).read_bytes() for p in rs[0][3].animations.values()] for label, rs in runs.items()}
    assert all(v == layers["cold"] for v in layers.values()), "the cached paths wrote other layers than the cold one"
    best = {}
    for label, rs in runs.items():
        total, timings, cpu, _ = best[label] = min(rs, key=lambda r: r[0])
        parts = ", ".join(f"{k} {v:.3f}s" for k, v in timings.items())
        print(f"affordances + 3 samples x 10 s, {label:11s}: best total {total:.3f}s (CPU {cpu:.3f}s) of "
              f"[{', '.join(f'{r[0]:.3f}' for r in rs)}]; affordances {timings['affordances']:.3f}s; {parts}")
    ratio = lambda a, b, i: best[a][i] / max(best[b][i], 1e-9)  # noqa: E731
    print(f"ratios, same run: baseline/cached {ratio('baseline', 'cached', 0):.2f}x wall, "
          f"{ratio('baseline', 'cached', 2):.2f}x CPU; baseline/new process {ratio('baseline', 'new process', 0):.2f}x wall, "
          f"{ratio('baseline', 'new process', 2):.2f}x CPU; cold/cached {ratio('cold', 'cached', 0):.2f}x wall, "
          f"{ratio('cold', 'cached', 2):.2f}x CPU; layers identical on every path")


@contextlib.contextmanager
def _baseline():
    """The cached path without per-scene reuse: each call gets a fresh copy of the cached scene (nothing
    derived from it is kept or read from the disk), and build_conditions crops, samples and measures
    each clip with the per-crop functions (crop_near, sample_background, distance_to_scene)."""
    import pets_usd.usd.scene_cache as sc
    from pets_usd.data import conditions as cond
    from pets_usd.usd.scene import SceneMesh

    cached, prep = sc.cached_scene_geometry, cond._ScenePrep.of

    def fresh(*args, **kwargs):
        scene, hit = cached(*args, **kwargs)
        return SceneMesh(scene.points.copy(), scene.faces.copy()), hit

    class PerCrop:
        def __init__(self, scene):
            self.scene = scene

        def crop(self, centre, radius):
            self.pts, self.faces = cond.crop_near(self.scene, centre, radius)
            return None, None

        def background(self, ids, centre, config, scale, rng):
            return cond.sample_background(self.pts, self.faces, centre, config, scale, rng)

        def distance(self, ids, mask, query):
            return cond.distance_to_scene(self.pts, self.faces, query)

    sc.cached_scene_geometry, cond._ScenePrep.of = fresh, staticmethod(PerCrop)
    try:
        yield
    finally:
        sc.cached_scene_geometry, cond._ScenePrep.of = cached, staticmethod(prep)


if __name__ == "__main__":
    main()
