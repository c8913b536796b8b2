"""Rotation conversions in torch (numpy in -> numpy out).

Quaternions are (w, x, y, z). Matrices act on column vectors. The 6D
representation is the first two columns of the matrix (Zhou et al. 2019).
"""

from __future__ import annotations

import numpy as np
import torch

from pets_usd.core.geometry import as_torch, to_numpy_if

_EPS = 1e-12


def _skew(v: torch.Tensor) -> torch.Tensor:  # [..., 3] -> [..., 3, 3]
    zero = torch.zeros_like(v[..., 0])
    x, y, z = v.unbind(-1)
    return torch.stack([zero, -z, y, z, zero, -x, -y, x, zero], dim=-1).reshape(v.shape[:-1] + (3, 3))


def axis_angle_to_matrix(aa):
    """Rodrigues' formula: axis-angle [..., 3] -> rotation [..., 3, 3].

    Example:
        >>> import numpy as np
        >>> axis_angle_to_matrix(np.array([0, 0, np.pi / 2])).round(6)[:2, :2]
        array([[ 0., -1.],
               [ 1.,  0.]])
    """
    aa, was_np = as_torch(aa)
    theta2 = (aa * aa).sum(-1, keepdim=True)[..., None]  # [..., 1, 1]
    theta = theta2.clamp_min(_EPS).sqrt()
    small = theta2 < 1e-8
    a = torch.where(small, 1 - theta2 / 6, torch.sin(theta) / theta)
    b = torch.where(small, 0.5 - theta2 / 24, (1 - torch.cos(theta)) / theta2.clamp_min(_EPS))
    k = _skew(aa)
    eye = torch.eye(3, dtype=aa.dtype, device=aa.device).expand(k.shape)
    return to_numpy_if(eye + a * k + b * (k @ k), was_np)


def matrix_to_quaternion(m):
    """Rotation [..., 3, 3] -> unit quaternion [..., 4] (w, x, y, z), w >= 0."""
    m, was_np = as_torch(m)
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    trace = m00 + m11 + m22
    cands = torch.stack(
        [
            torch.stack([1 + trace, m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]], -1),
            torch.stack([m[..., 2, 1] - m[..., 1, 2], 1 + m00 - m11 - m22, m[..., 1, 0] + m[..., 0, 1], m[..., 0, 2] + m[..., 2, 0]], -1),
            torch.stack([m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] + m[..., 0, 1], 1 - m00 + m11 - m22, m[..., 2, 1] + m[..., 1, 2]], -1),
            torch.stack([m[..., 1, 0] - m[..., 0, 1], m[..., 0, 2] + m[..., 2, 0], m[..., 2, 1] + m[..., 1, 2], 1 - m00 - m11 + m22], -1),
        ],
        dim=-2,
    )  # [..., 4 candidates, 4]
    diag = torch.stack([1 + trace, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], -1)
    best = diag.argmax(-1)
    q = torch.gather(cands, -2, best[..., None, None].expand(best.shape + (1, 4))).squeeze(-2)
    q = q / q.norm(dim=-1, keepdim=True).clamp_min(_EPS)
    q = torch.where(q[..., :1] < 0, -q, q)
    return to_numpy_if(q, was_np)


def quaternion_to_matrix(q):
    """Quaternion [..., 4] (w, x, y, z), any norm -> rotation [..., 3, 3]."""
    q, was_np = as_torch(q)
    q = q / q.norm(dim=-1, keepdim=True).clamp_min(_EPS)
    w, x, y, z = q.unbind(-1)
    m = torch.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
        ],
        dim=-1,
    ).reshape(q.shape[:-1] + (3, 3))
    return to_numpy_if(m, was_np)


def quaternion_to_axis_angle(q):
    """Quaternion [..., 4] (w, x, y, z) -> axis-angle [..., 3], angle in [0, pi]."""
    q, was_np = as_torch(q)
    q = q / q.norm(dim=-1, keepdim=True).clamp_min(_EPS)
    q = torch.where(q[..., :1] < 0, -q, q)
    v = q[..., 1:]
    s = v.norm(dim=-1, keepdim=True)
    angle = 2 * torch.atan2(s, q[..., :1])
    scale = torch.where(s < 1e-8, 2 / q[..., :1].clamp_min(_EPS), angle / s.clamp_min(_EPS))
    return to_numpy_if(v * scale, was_np)


def axis_angle_to_quaternion(aa):
    """Axis-angle [..., 3] -> quaternion [..., 4] (w, x, y, z)."""
    aa, was_np = as_torch(aa)
    theta = aa.norm(dim=-1, keepdim=True)
    half = theta / 2
    small = theta < 1e-8
    k = torch.where(small, 0.5 - theta * theta / 48, torch.sin(half) / theta.clamp_min(_EPS))
    q = torch.cat([torch.cos(half), aa * k], dim=-1)
    return to_numpy_if(q, was_np)


def matrix_to_axis_angle(m):
    """Rotation [..., 3, 3] -> axis-angle [..., 3]."""
    m, was_np = as_torch(m)
    return to_numpy_if(quaternion_to_axis_angle(matrix_to_quaternion(m)), was_np)


def quaternion_multiply(a, b):
    """Hamilton product of quaternions [..., 4] (w, x, y, z)."""
    a, was_np = as_torch(a)
    b, _ = as_torch(b)
    aw, ax, ay, az = a.unbind(-1)
    bw, bx, by, bz = b.unbind(-1)
    out = torch.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        dim=-1,
    )
    return to_numpy_if(out, was_np)


def rot6d_to_matrix(d6):
    """6D (first two columns, [..., 6] as col0 then col1) -> rotation [..., 3, 3] by Gram-Schmidt."""
    d6, was_np = as_torch(d6)
    a1, a2 = d6[..., :3], d6[..., 3:6]
    b1 = a1 / a1.norm(dim=-1, keepdim=True).clamp_min(1e-8)
    a2 = a2 - (b1 * a2).sum(-1, keepdim=True) * b1
    b2 = a2 / a2.norm(dim=-1, keepdim=True).clamp_min(1e-8)
    b3 = torch.cross(b1, b2, dim=-1)
    return to_numpy_if(torch.stack([b1, b2, b3], dim=-1), was_np)


def matrix_to_rot6d(m):
    """Rotation [..., 3, 3] -> 6D [..., 6] (first column, then second column)."""
    m, was_np = as_torch(m)
    return to_numpy_if(torch.cat([m[..., :, 0], m[..., :, 1]], dim=-1), was_np)


def yaw_of(m):
    """Heading angle [...] of rotations [..., 3, 3] about +Y (0 when facing +Z)."""
    m, was_np = as_torch(m)
    fwd = m[..., :, 2]
    return to_numpy_if(torch.atan2(fwd[..., 0], fwd[..., 2]), was_np)


def wrap_angle(angle):
    """Angles [...] (radians) wrapped into [-pi, pi): the shorter way round.

    Example:
        >>> round(wrap_angle(3 * np.pi / 2), 4), round(wrap_angle(-0.5), 4)
        (-1.5708, -0.5)
    """
    return (angle + np.pi) % (2 * np.pi) - np.pi


def turn_ways(delta: float) -> tuple[float, float]:
    """The two turns (radians, + turning +Z towards +X) that change a heading by ``delta``: the shorter
    way round (:func:`wrap_angle`), then the longer.

    Example:
        >>> [round(float(d), 4) for d in turn_ways(3 * np.pi / 2)]
        [-1.5708, 4.7124]
    """
    short = wrap_angle(delta)
    return short, short - np.sign(short) * 2 * np.pi


def yaw_matrix(yaw):
    """Rotation [..., 3, 3] about +Y by ``yaw`` radians (turning +Z towards +X)."""
    yaw, was_np = as_torch(yaw)
    c, s = torch.cos(yaw), torch.sin(yaw)
    o, z = torch.ones_like(c), torch.zeros_like(c)
    m = torch.stack([c, z, s, z, o, z, -s, z, c], dim=-1).reshape(yaw.shape + (3, 3))
    return to_numpy_if(m, was_np)
