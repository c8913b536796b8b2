"""Dual quaternions for dual-quaternion skinning (Kavan et al. 2007)."""

from __future__ import annotations

import torch

from pets_usd.core.geometry.rotations import matrix_to_quaternion, quaternion_multiply


def rigid_to_dual_quaternion(transform: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Rigid [..., 4, 4] -> (real [..., 4], dual [..., 4]) unit dual quaternion."""
    real = matrix_to_quaternion(transform[..., :3, :3])
    t = transform[..., :3, 3]
    tq = torch.cat([torch.zeros_like(t[..., :1]), t], dim=-1)
    dual = 0.5 * quaternion_multiply(tq, real)
    return real, dual


def dual_quaternion_transform_points(real: torch.Tensor, dual: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """Apply (non-normalised) blended dual quaternions [..., V, 4] to points [..., V, 3].

    The blend is normalised here: q = (r + eps d) / |r|.
    """
    norm = real.norm(dim=-1, keepdim=True).clamp_min(1e-12)
    r = real / norm
    d = dual / norm
    w, v = r[..., :1], r[..., 1:]
    dw, dv = d[..., :1], d[..., 1:]
    # rotation: p' = p + 2 v x (v x p + w p)
    rotated = points + 2 * torch.cross(v, torch.cross(v, points, dim=-1) + w * points, dim=-1)
    # translation: t = 2 (w dv - dw v + v x dv)
    trans = 2 * (w * dv - dw * v + torch.cross(v, dv, dim=-1))
    return rotated + trans
