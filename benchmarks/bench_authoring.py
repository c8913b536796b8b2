"""Animation authoring speed: ``write_animation`` vs the best per-sample ``Usd.Attribute.Set`` loop.

25 joints x 10,000 frames. The baseline is the loop a careful TD would write with the Usd API:
every per-frame array converted numpy -> Vt in one call (``Vt.QuatfArray.FromNumpy``, no
``Gf.Quatf`` per joint), the constant channels (joint translations, scales) set once, and the
same root ops, relationship, provenance and stage metadata as ``write_animation``. Both layers
are then read back and compared value for value at every time code (the benchmark fails if they
differ), so the two sides author the same content. Each side runs ``--repeats`` times,
interleaved; the best time of each is reported with the ratio.

    python benchmarks/bench_authoring.py [--frames 10000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt

from pets_usd.core.geometry.rotations import axis_angle_to_quaternion, matrix_to_quaternion
from pets_usd.core.motion import Motion
from pets_usd.core.species.quad import Skeleton, quad_skeleton
from pets_usd.usd.animation import ANIM_PRIM, OP_ORIENT, OP_TRANSLATE, write_animation
from pets_usd.usd.schema import Provenance, apply_provenance
from pets_usd.usd.stage import CANONICAL, save_stage, set_stage_metadata

CHANNELS = ("translations", "rotations", "scales")


def usd_loop(motion: Motion, skeleton: Skeleton, path: Path, prim_name: str = "Cat") -> Path:
    """The best per-sample Usd API loop: same layer content as ``write_animation`` on a canonical stage."""
    stage = Usd.Stage.CreateInMemory()
    root = stage.OverridePrim(f"/{prim_name}")
    xf = UsdGeom.Xformable(root)
    t_op, o_op = xf.AddTranslateOp(), xf.AddOrientOp(UsdGeom.XformOp.PrecisionDouble)
    skel = stage.OverridePrim(f"/{prim_name}/Skel")
    UsdSkel.BindingAPI.Apply(skel).CreateAnimationSourceRel().SetTargets([Sdf.Path(f"/{prim_name}/{ANIM_PRIM}")])
    anim = UsdSkel.Animation.Define(stage, f"/{prim_name}/{ANIM_PRIM}")
    anim.CreateJointsAttr(Vt.TokenArray(skeleton.joint_paths))
    anim.CreateTranslationsAttr().Set(Vt.Vec3fArray.FromNumpy(skeleton.local_rest_translations().astype(np.float32)))
    anim.CreateScalesAttr().Set(Vt.Vec3hArray.FromNumpy(np.ones((skeleton.num_joints, 3), dtype=np.float16)))
    rot = anim.CreateRotationsAttr()
    quats = axis_angle_to_quaternion(motion.so3).astype(np.float32)[..., [1, 2, 3, 0]]  # Vt layout (x, y, z, w)
    pose = CANONICAL.rigid_to_stage(motion.root)
    trans, orient = pose[:, :3, 3].tolist(), matrix_to_quaternion(pose[:, :3, :3]).tolist()
    for i in range(motion.num_frames):
        t = Usd.TimeCode(float(i))
        rot.Set(Vt.QuatfArray.FromNumpy(quats[i]), t)
        t_op.Set(Gf.Vec3d(*trans[i]), t)
        o_op.Set(Gf.Quatd(*orient[i]), t)
    apply_provenance(anim.GetPrim(), Provenance())
    set_stage_metadata(stage, CANONICAL, default_prim=f"/{prim_name}", fps=motion.fps, start=0.0,
                       end=float(motion.num_frames - 1), comment="pets-usd animation layer")
    return save_stage(stage, path, force=True)


def _resolved(path: Path, prim_name: str = "Cat") -> dict[str, np.ndarray]:
    """Every animated value of a layer, resolved at each of its time codes."""
    stage = Usd.Stage.Open(str(path))
    anim = UsdSkel.Animation(stage.GetPrimAtPath(f"/{prim_name}/{ANIM_PRIM}"))
    root = stage.GetPrimAtPath(f"/{prim_name}")
    times = [Usd.TimeCode(float(t)) for t in range(int(stage.GetStartTimeCode()), int(stage.GetEndTimeCode()) + 1)]
    out = {c: np.array([np.asarray(getattr(anim, f"Get{c.capitalize()}Attr")().Get(t), dtype=np.float64) for t in times])
           for c in CHANNELS}
    out["joints"] = np.array(anim.GetJointsAttr().Get())
    out[OP_TRANSLATE] = np.array([np.array(root.GetAttribute(OP_TRANSLATE).Get(t)) for t in times])
    q = [root.GetAttribute(OP_ORIENT).Get(t) for t in times]
    out[OP_ORIENT] = np.array([[x.GetReal(), *x.GetImaginary()] for x in q])
    skel = UsdSkel.BindingAPI(stage.GetPrimAtPath(f"/{prim_name}/Skel"))
    out["animationSource"] = np.array([str(p) for p in skel.GetAnimationSourceRel().GetTargets()])
    return out


def assert_same_content(a: Path, b: Path) -> None:
    """Raise if the two layers resolve to different animation values anywhere."""
    va, vb = _resolved(a), _resolved(b)
    assert va.keys() == vb.keys()
    for key in va:
        if not np.array_equal(va[key], vb[key]):
            raise AssertionError(f"{a.name} and {b.name} differ in {key}")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=10_000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    sk = quad_skeleton()
    rng = np.random.default_rng(0)
    root = np.repeat(np.eye(4)[None], args.frames, 0)
    root[:, :3, 3] = np.cumsum(rng.normal(0, 0.01, (args.frames, 3)), axis=0)  # a root that moves
    motion = Motion(30.0, root, rng.normal(0, 0.3, (args.frames, 25, 3)))
    times = {"write_animation": [], "usd_loop": []}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeats):
            t0 = time.perf_counter()
            write_animation(motion, Path(tmp) / f"batch{r}.usdc", sk)
            times["write_animation"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            usd_loop(motion, sk, Path(tmp) / f"loop{r}.usdc")
            times["usd_loop"].append(time.perf_counter() - t0)
        assert_same_content(Path(tmp) / "batch0.usdc", Path(tmp) / "loop0.usdc")
    best = {k: min(v) for k, v in times.items()}
    print(f"frames={args.frames} joints=25 repeats={args.repeats}; both layers resolve to the same values at every time code")
    print(f"write_animation (Sdf batch, pets-usd): best {best['write_animation']:.3f} s  (all {', '.join(f'{x:.3f}' for x in times['write_animation'])})")
    print(f"usd_loop (Usd.Attribute.Set, Vt.FromNumpy): best {best['usd_loop']:.3f} s  (all {', '.join(f'{x:.3f}' for x in times['usd_loop'])})")
    print(f"ratio usd_loop/write_animation: {best['usd_loop'] / best['write_animation']:.2f}x")


if __name__ == "__main__":
    main()
