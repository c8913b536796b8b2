"""A long directed shot: 60 s with 5 beats on the demo's room (``samples/room.usda``), its generation
time and its seams, against a 60 s wandering shot (no direction) generated in the same run.

The seams are measured as the motion issue measures them (``eval-scene``'s ``seam_within_p95`` and
``seam_to_p95``: the root's velocity change at each join against the 95th percentile of the changes
inside clips), at the frames where the shot's segments join (:attr:`GenerateResult.seams`: played
jumps and lies vary in length, so the joins are not every ``stride`` frames). Each beat with a spot
counts as visited when the root passes within the planner's arrival distance of it, in order.

    python benchmarks/bench_long_shot.py [--repeats 2] [--threads N]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BEATS = [
    {"goal_prim": "/Room/Furniture/steps_01", "behavior": "jump_up"},
    {"wait": 2},
    {"goal": [0.0, 0.0, -0.5], "behavior": "lie"},
    {"goal_prim": "/Room/Furniture/sofa_06", "behavior": "sit"},
    {"goal": [1.8, 0.0, -0.3], "behavior": "trot"},
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", str(args.threads))
    import numpy as np
    import torch

    from pets_usd.generate.direction import Direction
    from pets_usd.generate.goals import ARRIVE
    from pets_usd.generate.sampling import GenerateConfig, generate, load_generator_model
    from pets_usd.model.locomotion import seam_jumps_at

    torch.set_num_threads(args.threads)
    room, cat = ROOT / "samples" / "room.usda", ROOT / "samples" / "cat.usda"
    model = load_generator_model(None)
    cfg = GenerateConfig(samples=1, seconds=60.0, seed=0)
    with tempfile.TemporaryDirectory() as tmp:
        results = {}
        for label, direction in (("directed, 5 beats", Direction.from_data(BEATS)), ("wandering", None)):
            times = []
            for r in range(args.repeats):
                t0 = time.perf_counter()
                res = generate(room, cat, Path(tmp) / f"{label[:4]}_{r}" / "shot.usda", cfg, auto_start=True, force=True,
                               model=model, direction=direction)
                times.append(time.perf_counter() - t0)
            motion = next(iter(res.motions.values()))
            joins = np.rint(next(iter(res.seams.values())) * motion.fps).astype(int)
            seams, inner = seam_jumps_at(motion.root, motion.fps, joins)
            p95 = float(np.percentile(inner, 95))
            results[label] = min(times)
            line = (f"{label:18s}: best {min(times):.2f} s of [{', '.join(f'{t:.2f}' for t in times)}] for "
                    f"{motion.num_frames} frames; {len(seams)} seams, {np.mean(seams <= p95):.3f} within the in-clip "
                    f"p95, median seam / p95 {np.median(seams) / p95:.2f}")
            if direction is not None:
                spots = [g.position for g in res.plan.goals if g.position is not None]
                pos = motion.root[:, :3, 3]
                first, visited = 0, 0
                for spot in spots:  # in order: each after the frame the one before was first visited
                    near = np.flatnonzero(np.linalg.norm(pos[first:] - spot, axis=1) <= ARRIVE)
                    if not len(near):
                        break
                    first, visited = first + int(near[0]), visited + 1
                line += f"; beats with a spot visited in order: {visited} of {len(spots)}"
            print(line)
        print(f"ratio, same run: directed / wandering {results['directed, 5 beats'] / results['wandering']:.2f}x wall")


if __name__ == "__main__":
    sys.exit(main())
