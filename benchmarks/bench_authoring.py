"""Animation authoring speed: Sdf-level batch authoring vs a naive Usd.Attribute.Set loop.

25 joints x 10,000 frames, both measured in this run; prints the ratio.

    python benchmarks/bench_authoring.py [--frames 10000]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from pxr import Gf, Usd, UsdSkel, Vt

from pets_usd.core.geometry.rotations import axis_angle_to_quaternion
from pets_usd.core.motion import Motion
from pets_usd.core.species.quad import quad_skeleton
from pets_usd.usd.animation import write_animation


def naive(motion: Motion, skeleton, path: Path) -> None:
    stage = Usd.Stage.CreateNew(str(path))
    anim = UsdSkel.Animation.Define(stage, "/Cat/Motion")
    anim.CreateJointsAttr(skeleton.joint_paths)
    tr, ro, sc = anim.CreateTranslationsAttr(), anim.CreateRotationsAttr(), anim.CreateScalesAttr()
    local = Vt.Vec3fArray.FromNumpy(skeleton.local_rest_translations().astype(np.float32))
    ones = Vt.Vec3hArray([Gf.Vec3h(1, 1, 1)] * skeleton.num_joints)
    quats = axis_angle_to_quaternion(motion.so3)
    for t in range(motion.num_frames):
        tr.Set(local, t)
        ro.Set(Vt.QuatfArray([Gf.Quatf(float(q[0]), float(q[1]), float(q[2]), float(q[3])) for q in quats[t]]), t)
        sc.Set(ones, t)
    stage.Save()


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=10_000)
    args = parser.parse_args()
    sk = quad_skeleton()
    rng = np.random.default_rng(0)
    motion = Motion(30.0, np.repeat(np.eye(4)[None], args.frames, 0), rng.normal(0, 0.3, (args.frames, 25, 3)))
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        write_animation(motion, Path(tmp) / "batch.usdc", sk)
        t_batch = time.perf_counter() - t0
        t0 = time.perf_counter()
        naive(motion, sk, Path(tmp) / "naive.usdc")
        t_naive = time.perf_counter() - t0
    print(f"frames={args.frames} joints=25")
    print(f"batch (Sdf, pets-usd): {t_batch:.3f} s")
    print(f"naive (Usd.Attribute.Set loop): {t_naive:.3f} s")
    print(f"speed-up ratio naive/batch: {t_naive / t_batch:.2f}x")


if __name__ == "__main__":
    main()
