"""Forward kinematics, linear blend skinning and dual-quaternion skinning.

The one implementation of this maths in the project: importers, the dataset,
the model's losses, the generator and the evaluator all call it. Torch in,
torch out; numpy in, numpy out (computed in float64).

Conventions (Lab4D's): rest rotations are identity, so the bind transform of
joint i is a pure translation to its rest position, and
``global_i = global_parent(i) @ [exp(so3_i) | rest_i - rest_parent(i)]``,
with joints whose parent is -1 hanging off an identity root. The skinning
transform of joint i is ``global_i @ inverse(bind_i)``, exactly what
``UsdSkel.SkeletonQuery.ComputeSkinningTransforms`` returns for an asset
authored by :mod:`pets_usd.usd.asset`.
"""

from __future__ import annotations

import numpy as np
import torch

from pets_usd.core.geometry import as_torch, to_numpy_if
from pets_usd.core.geometry.dual_quaternion import dual_quaternion_transform_points, rigid_to_dual_quaternion
from pets_usd.core.geometry.rotations import axis_angle_to_matrix
from pets_usd.core.geometry.se3 import make_rigid, transform_points


def forward_kinematics(rest_positions, parents, so3):
    """Joint world transforms (skeleton space) [..., J, 4, 4] from axis-angle ``so3`` [..., J, 3].

    ``rest_positions`` is [J, 3], or batched [..., J, 3] broadcasting against ``so3`` (one
    skeleton per sample).

    Example:
        >>> import numpy as np
        >>> rest = np.array([[0.0, 0, 0], [0, 1, 0]])
        >>> g = forward_kinematics(rest, [-1, 0], np.array([[0, 0, np.pi / 2], [0, 0, 0]]))
        >>> g[1, :3, 3].round(6).tolist()
        [-1.0, 0.0, 0.0]
    """
    so3, was_np = as_torch(so3)
    rest, _ = as_torch(rest_positions, dtype=so3.dtype)
    parents = [int(p) for p in np.asarray(parents)]
    rot = axis_angle_to_matrix(so3)  # [..., J, 3, 3]
    local_t = torch.stack([rest[..., i, :] - (rest[..., p, :] if p >= 0 else 0) for i, p in enumerate(parents)], dim=-2)  # [..., J, 3]
    local = make_rigid(rot, local_t.expand(rot.shape[:-2] + (3,)))
    world: list[torch.Tensor] = []
    for i, p in enumerate(parents):
        world.append(local[..., i, :, :] if p < 0 else world[p] @ local[..., i, :, :])
    return to_numpy_if(torch.stack(world, dim=-3), was_np)


def skinning_transforms(rest_positions, parents, so3):
    """Per-joint skinning transforms [..., J, 4, 4] = global @ inverse(bind)."""
    world = forward_kinematics(rest_positions, parents, so3)
    world, was_np = as_torch(world)
    rest, _ = as_torch(rest_positions, dtype=world.dtype)
    out = world.clone()
    out[..., :3, 3] = world[..., :3, 3] - (world[..., :3, :3] @ rest[..., None])[..., 0]
    return to_numpy_if(out, was_np)


def skin_points(points, joint_indices, joint_weights, transforms, method: str = "dqs"):
    """Skin rest points [V, 3] by per-joint transforms [..., J, 4, 4] -> [..., V, 3].

    Args:
        points: rest positions [V, 3] in skeleton space.
        joint_indices: int [V, k] influences, the first the dominant one (sorted descending).
        joint_weights: [V, k] weights summing to 1 per row.
        transforms: skinning transforms [..., J, 4, 4] (see :func:`skinning_transforms`).
        method: ``"dqs"`` (UsdSkel ``dualQuaternion``) or ``"lbs"`` (``classicLinear``).
    """
    transforms, was_np = as_torch(transforms)
    pts, _ = as_torch(points, dtype=transforms.dtype)
    idx = torch.as_tensor(np.asarray(joint_indices) if not isinstance(joint_indices, torch.Tensor) else joint_indices).long()
    w, _ = as_torch(joint_weights, dtype=transforms.dtype)
    if method in ("lbs", "classicLinear"):
        blended = (transforms[..., idx, :3, :] * w[..., None, None]).sum(-3)  # [..., V, 3, 4]
        out = (blended[..., :3] @ pts[..., None])[..., 0] + blended[..., 3]
    elif method in ("dqs", "dualQuaternion"):
        real, dual = rigid_to_dual_quaternion(transforms)  # [..., J, 4]
        r = real[..., idx, :]  # [..., V, k, 4]
        d = dual[..., idx, :]
        # Antipodality: flip each influence to the hemisphere of the first one, as UsdSkel does.
        sign = torch.where((r * r[..., :1, :]).sum(-1, keepdim=True) < 0, -1.0, 1.0).to(r.dtype)
        ww = w[..., None] * sign
        out = dual_quaternion_transform_points((r * ww).sum(-2), (d * ww).sum(-2), pts.expand(r.shape[:-2] + (3,)))
    else:
        raise ValueError(f"unknown skinning method {method!r} (use 'dqs' or 'lbs')")
    return to_numpy_if(out, was_np)


def pose_points(skeleton, points, joint_indices, joint_weights, so3, root=None, method: str = "dqs"):
    """World positions [..., V, 3] of rest ``points`` posed by ``so3`` [..., J, 3] and root [..., 4, 4]."""
    so3_t, was_np = as_torch(so3)
    xf = skinning_transforms(skeleton.rest_positions, skeleton.parents, so3_t)
    out = skin_points(points, joint_indices, joint_weights, xf, method)
    if root is not None:
        root_t, _ = as_torch(root, dtype=out.dtype)
        out = transform_points(root_t, out)
    return to_numpy_if(out, was_np)


def joint_world_positions(skeleton, so3, root=None):
    """Joint positions [..., J, 3] in the world (root applied when given)."""
    so3_t, was_np = as_torch(so3)
    g = forward_kinematics(skeleton.rest_positions, skeleton.parents, so3_t)[..., :3, 3]
    if root is not None:
        root_t, _ = as_torch(root, dtype=g.dtype)
        g = transform_points(root_t, g)
    return to_numpy_if(g, was_np)
