"""Scale: a 2M-triangle scene stage and a 100,000-frame animation, at two sizes each.

Each case runs in a fresh subprocess so its peak RSS is its own. Prints time and peak RSS per
size and the time ratio between the two sizes (2.0 = linear growth for a doubling).

    python benchmarks/bench_scale.py
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent

SCENE = r"""
import json, resource, sys, time
sys.path.insert(0, sys.argv[3])
from _stages import big_room
from pets_usd.usd.scene import read_scene_geometry
path = big_room(__import__('pathlib').Path(sys.argv[1]), int(sys.argv[2]))
t0 = time.perf_counter()
mesh = read_scene_geometry(path)
dt = time.perf_counter() - t0
print(json.dumps({"seconds": dt, "triangles": mesh.num_triangles,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""

ANIM = r"""
import json, resource, sys, time
import numpy as np
from pets_usd.core.motion import Motion
from pets_usd.core.species.quad import quad_skeleton
from pets_usd.usd.animation import read_animation, write_animation
n = int(sys.argv[2])
rng = np.random.default_rng(0)
m = Motion(30.0, np.repeat(np.eye(4)[None], n, 0), rng.normal(0, 0.3, (n, 25, 3)))
t0 = time.perf_counter()
write_animation(m, sys.argv[1], quad_skeleton())
t_write = time.perf_counter() - t0
print(json.dumps({"seconds": t_write, "frames": n,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def run(code: str, *args: str) -> dict:
    out = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        rows = []
        for n in (1_000_000, 2_000_000):
            rows.append(("scene read", f"{n:,} triangles", run(SCENE, f"{tmp}/room{n}.usdc", str(n), str(HERE))))
        for n in (50_000, 100_000):
            rows.append(("animation write", f"{n:,} frames", run(ANIM, f"{tmp}/anim{n}.usdc", str(n))))
    for what, size, r in rows:
        print(f"{what:16s} {size:>20s}: {r['seconds']:7.2f} s, peak RSS {r['peak_rss_mb']:7.0f} MB")
    print(f"scene read time ratio 2M/1M: {rows[1][2]['seconds'] / rows[0][2]['seconds']:.2f} (2.0 = linear)")
    print(f"animation write time ratio 100k/50k: {rows[3][2]['seconds'] / rows[2][2]['seconds']:.2f} (2.0 = linear)")


if __name__ == "__main__":
    main()
