"""Loss terms: ELBO pieces (L1 reconstruction, KL) and the floating loss L_CDD.

Every function returns one value per sample ([B]), so a batch mean is the same whether the
batch is split across data-parallel processes or not.
"""

from __future__ import annotations

import torch
from torch import Tensor

from pets_usd.core.geometry.chamfer import chamfer
from pets_usd.core.geometry.se3 import transform_points


def kl_normal(mu: Tensor, logvar: Tensor) -> Tensor:
    """KL(N(mu, exp(logvar)) || N(0, I)) summed over latent dims: mu, logvar [B, Z] -> [B].

    Example:
        >>> float(kl_normal(torch.zeros(1, 4), torch.zeros(1, 4))[0])
        0.0
    """
    return kl_normal_normal(mu, logvar, torch.zeros_like(mu), torch.zeros_like(logvar))


def kl_normal_normal(mu_q: Tensor, logvar_q: Tensor, mu_p: Tensor, logvar_p: Tensor) -> Tensor:
    """KL(N(mu_q, exp(logvar_q)) || N(mu_p, exp(logvar_p))) summed over latent dims -> [B].

    Example:
        >>> z = torch.zeros(1, 4)
        >>> float(kl_normal_normal(z + 1, z, z, z)[0])  # 4 dims x (1 - 0)^2 / 2
        2.0
    """
    return 0.5 * (logvar_p - logvar_q + (logvar_q.exp() + (mu_q - mu_p).square()) / logvar_p.exp() - 1.0).sum(dim=-1)


def l1(pred: Tensor, target: Tensor) -> Tensor:
    """Mean absolute error per sample: [B, ...] -> [B]."""
    return (pred - target).abs().flatten(1).mean(dim=1)


def heading_error(g_pred: Tensor, g: Tensor) -> Tensor:
    """Mean absolute heading difference (radians, about +Y, wrapped to [0, pi]) of root poses
    [B, T, 4, 4] -> [B]. The path term sees where the root goes, this one which way it faces: a
    turn on the spot moves no position.

    Example:
        >>> from pets_usd.core.geometry.rotations import yaw_matrix
        >>> g = torch.eye(4).repeat(1, 2, 1, 1)
        >>> turned = g.clone(); turned[:, :, :3, :3] = yaw_matrix(torch.tensor(3.0))
        >>> round(float(heading_error(turned, g)[0]), 4), float(heading_error(g, g)[0])
        (3.0, 0.0)
    """
    fp, ft = g_pred[..., :3, 2], g[..., :3, 2]  # forward (+Z) axes
    cross = fp[..., 2] * ft[..., 0] - fp[..., 0] * ft[..., 2]
    dot = fp[..., 0] * ft[..., 0] + fp[..., 2] * ft[..., 2]
    return torch.atan2(cross, dot).abs().flatten(1).mean(dim=1)


def tilt_error(g_pred: Tensor, g: Tensor, frames: Tensor | None = None) -> Tensor:
    """Mean tilt difference (about radians for small angles: the change in the vertical component of
    the forward and right axes, i.e. sin(pitch) and sin(roll)) of root poses [B, T, 4, 4] -> [B].
    The heading term sees yaw only; a sit pitches the body up and a lie or a jump arc tilts it.

    Example:
        >>> g = torch.eye(4).repeat(1, 2, 1, 1)
        >>> c, s = torch.cos(torch.tensor(0.3)), torch.sin(torch.tensor(0.3))
        >>> up = g.clone(); up[:, :, 1, 1], up[:, :, 1, 2], up[:, :, 2, 1], up[:, :, 2, 2] = c, s, -s, c
        >>> round(float(tilt_error(up, g)[0]), 4), float(tilt_error(g, g)[0])
        (0.2955, 0.0)
    """
    diff = (g_pred[..., 1, 0] - g[..., 1, 0]).abs() + (g_pred[..., 1, 2] - g[..., 1, 2]).abs()
    if frames is not None:  # [B, T] weights: only those frames count (still averaged over all T)
        diff = diff * frames
    return diff.flatten(1).mean(dim=1)


def height_error(g_pred: Tensor, g: Tensor) -> Tensor:
    """Mean |root height difference| of root poses [B, T, 4, 4] -> [B] (a lie lowers the body).

    Example:
        >>> g = torch.eye(4).repeat(1, 4, 1, 1); low = g.clone(); low[:, 2:, 1, 3] = -0.08
        >>> round(float(height_error(low, g)[0]), 4)
        0.04
    """
    return (g_pred[..., 1, 3] - g[..., 1, 3]).abs().flatten(1).mean(dim=1)


def goal_end_error(g_pred: Tensor, g: Tensor, scale_m: float, scale_rad: float) -> Tensor:
    """How far the last pose of g_pred misses the last pose of g (the hindsight goal): position
    L1 / ``scale_m`` + heading difference / ``scale_rad``, root poses [B, T, 4, 4] -> [B].

    Example:
        >>> g = torch.eye(4).repeat(1, 3, 1, 1)
        >>> off = g.clone(); off[:, -1, 0, 3] = 0.3
        >>> round(float(goal_end_error(off, g, 0.1, 0.2)[0]), 4), float(goal_end_error(g, g, 0.1, 0.2)[0])
        (3.0, 0.0)
    """
    pos = (g_pred[:, -1, :3, 3] - g[:, -1, :3, 3]).abs().sum(dim=-1) / scale_m
    return pos + heading_error(g_pred[:, -1:], g[:, -1:]) / scale_rad


def limb_chamfer(g: Tensor, p_limb: Tensor, p_bg: Tensor) -> Tensor:
    """Chamfer(G_t P_limb, P_bg) per frame: g [B, F, 4, 4], p_limb [B, N, 3], p_bg [B, M, 3] -> [B, F].

    Uses the foundation's one-directional Chamfer (mean nearest distance, limb -> background).
    """
    posed = transform_points(g, p_limb[:, None].expand(-1, g.shape[1], -1, -1))  # [B, F, N, 3]
    return chamfer(posed, p_bg[:, None].expand(-1, g.shape[1], -1, -1))


def floating_loss(g_gt: Tensor, g_pred: Tensor, p_limb: Tensor, p_bg: Tensor, frame_stride: int = 1) -> Tensor:
    """The paper's L_CDD = 1/T sum_t |Chamfer(G_t^GT P_limb, P_bg) - Chamfer(G_t^pred P_limb, P_bg)|.

    Args:
        g_gt, g_pred: root poses [B, T+1, 4, 4].
        p_limb: limb vertices [B, N, 3] (canonical frame); p_bg: background points [B, M, 3].
        frame_stride: use frames 0, s, 2s, ... (a CPU-speed choice; 1 = every frame).

    Returns:
        [B], zero when the prediction equals the ground truth, growing as the limbs float away.

    Example:
        >>> import torch
        >>> g = torch.eye(4).expand(1, 3, 4, 4)
        >>> pts = torch.rand(1, 10, 3)
        >>> float(floating_loss(g, g, pts, pts)[0])
        0.0
    """
    idx = torch.arange(0, g_gt.shape[1], frame_stride, device=g_gt.device)
    with torch.no_grad():
        c_gt = limb_chamfer(g_gt[:, idx], p_limb, p_bg)
    c_pred = limb_chamfer(g_pred[:, idx], p_limb, p_bg)
    return (c_gt - c_pred).abs().mean(dim=1)


def paw_losses(rest: Tensor, parents, paw_joints, a_gt: Tensor, a_pred: Tensor, g_gt: Tensor, g_pred: Tensor,
               stance_step: float) -> tuple[Tensor, Tensor]:
    """Paw terms of the articulation through the skeleton's forward kinematics.

    Args:
        rest: rest joint positions [B, J, 3]; parents: the joint parents; paw_joints: paw ids.
        a_gt, a_pred: joint axis-angle [B, F, J, 3]; g_gt, g_pred: the root poses each is posed on.
        stance_step: a ground-truth paw moving less than this per frame (world) stands.

    Returns:
        (paw position L1 relative to the root [B], mean world displacement per frame of the
        predicted paws where the ground-truth paw stands [B]; 0 where none stands).

    Example:
        >>> import torch
        >>> from pets_usd.core.species.quad import quad_skeleton
        >>> sk = quad_skeleton(); rest = torch.tensor(sk.rest_positions, dtype=torch.float32)[None]
        >>> a = torch.zeros(1, 5, 25, 3); g = torch.eye(4).expand(1, 5, 4, 4)
        >>> pos, slide = paw_losses(rest, sk.parents, sk.paw_joints, a, a, g, g, 0.01)
        >>> float(pos[0]), float(slide[0])
        (0.0, 0.0)
    """
    from pets_usd.core.kinematics.skinning import forward_kinematics

    ids = list(paw_joints)
    local_gt = forward_kinematics(rest[:, None], parents, a_gt)[..., ids, :3, 3]  # [B, F, P, 3]
    local_pred = forward_kinematics(rest[:, None], parents, a_pred)[..., ids, :3, 3]
    pos = (local_pred - local_gt).abs().flatten(1).mean(dim=1)
    world_gt = transform_points(g_gt, local_gt)
    world_pred = transform_points(g_pred, local_pred)
    stands = ((world_gt[:, 1:] - world_gt[:, :-1]).norm(dim=-1) < stance_step).to(a_gt.dtype)  # [B, F-1, P]
    step = (world_pred[:, 1:] - world_pred[:, :-1]).norm(dim=-1)
    slide = (step * stands).flatten(1).sum(dim=1) / stands.flatten(1).sum(dim=1).clamp_min(1.0)
    return pos, slide
