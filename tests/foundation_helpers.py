"""Small helpers for the foundation tests (random poses, motions)."""

from __future__ import annotations

import numpy as np

from pets_usd.core.geometry.rotations import axis_angle_to_matrix
from pets_usd.core.geometry.se3 import make_rigid
from pets_usd.core.motion import Motion


def random_motion(num_frames: int, num_joints: int = 25, seed: int = 0, scale: float = 0.4) -> Motion:
    rng = np.random.default_rng(seed)
    so3 = rng.normal(0, scale, (num_frames, num_joints, 3))
    root = make_rigid(axis_angle_to_matrix(rng.normal(0, 1, (num_frames, 3))), rng.normal(0, 1, (num_frames, 3)))
    labels = [("walk", "jump_up", "idle")[i * 3 // num_frames] for i in range(num_frames)]
    return Motion(30.0, root, so3, labels)


def usd_skinned_world_points(stage, root_path: str, time: float) -> np.ndarray:
    """UsdSkel's own skinning of the first skinned mesh under ``root_path``, in stage world space [V, 3]."""
    from pxr import Usd, UsdGeom, UsdSkel

    cache = UsdSkel.Cache()
    root = UsdSkel.Root(stage.GetPrimAtPath(root_path))
    cache.Populate(root, Usd.TraverseInstanceProxies())
    binding = cache.ComputeSkelBindings(root, Usd.TraverseInstanceProxies())[0]
    skel_query = cache.GetSkelQuery(binding.GetSkeleton())
    query = binding.GetSkinningTargets()[0]
    pts = UsdGeom.Mesh(query.GetPrim()).GetPointsAttr().Get(time)
    if not query.ComputeSkinnedPoints(skel_query.ComputeSkinningTransforms(time), pts, time):
        raise AssertionError(f"UsdSkel could not skin {query.GetPrim().GetPath()} at {time}")
    world = np.array(UsdGeom.Xformable(root.GetPrim()).ComputeLocalToWorldTransform(time)).T
    return np.asarray(pts, dtype=np.float64) @ world[:3, :3].T + world[:3, 3]
