"""Motion metrics: the paper's (Recon L1, Diversity, Floating error) and stronger physical ones.

Conventions: torch tensors in, Python floats / tensors out; distances in metres unless a name
says otherwise; a "frame mask" [F] is True for frames that count (jump frames excluded).

Signed paw height: the scene is known only through the background points P_bg, so the signed
distance of a paw to the scene is its distance to the nearest background point, negative when
that point lies above the paw (the paw is inside the surface) -- exact for horizontal surfaces
sampled densely, an approximation elsewhere.
"""

from __future__ import annotations

import itertools

import torch
from torch import Tensor

from pets_usd.core.geometry.chamfer import nearest_distance
from pets_usd.model.losses import limb_chamfer

CONTACT_HEIGHT_M = 0.05  # OmniControl: a foot is in contact below 5 cm in two adjacent frames
SKATE_SPEED_MPS = 0.5  # ... and skates when moving faster than 0.5 m/s horizontally


def _masked_mean(x: Tensor, mask: Tensor | None) -> float:
    if mask is None:
        return float(x.mean())
    m = mask.to(x.dtype).expand_as(x)
    return float((x * m).sum() / m.sum().clamp_min(1))


def recon_l1(g_pred: Tensor, g_gt: Tensor, mask: Tensor | None = None) -> float:
    """Paper's Recon: mean L1 between root positions of reconstruction and ground truth.

    Args:
        g_pred, g_gt: [..., F, 4, 4]; mask: [F] frames counted.

    Example:
        >>> g = torch.eye(4).repeat(3, 1, 1); h = g.clone(); h[:, 0, 3] = 1.0
        >>> round(recon_l1(h, g), 4)
        0.3333
    """
    err = (g_pred[..., :3, 3] - g_gt[..., :3, 3]).abs().mean(-1)  # [..., F]
    return _masked_mean(err, mask)


def diversity_l1(g_samples: Tensor, g_gt: Tensor, mask: Tensor | None = None) -> float:
    """Paper's Diversity: mean L1 between the ground-truth path and each of N samples [N, F, 4, 4]."""
    return recon_l1(g_samples, g_gt.expand_as(g_samples), mask)


def floating_error(g: Tensor, p_limb: Tensor, p_bg: Tensor, mask: Tensor | None = None) -> float:
    """Paper's Floating error: Chamfer(G_t P_limb, P_bg) averaged over the (non-jump) frames.

    Args:
        g: [N, F, 4, 4] root poses; p_limb: [N_limb, 3]; p_bg: [N_bg, 3]; mask: [F].
    """
    c = torch.cat([limb_chamfer(gi[None], p_limb[None], p_bg[None]) for gi in g])  # [N, F], one sample at a time (memory)
    return _masked_mean(c, mask)


def signed_heights(points: Tensor, p_bg: Tensor) -> Tensor:
    """Signed distance of points [..., K, 3] to the scene points p_bg [M, 3] -> [..., K] (see module doc)."""
    flat = points.reshape(-1, 3)
    d2 = torch.cdist(flat, p_bg)
    idx = d2.argmin(-1)
    dist = nearest_distance(flat[None], p_bg[None])[0]
    sign = torch.where(flat[:, 1] >= p_bg[idx, 1], 1.0, -1.0).to(flat.dtype)
    return (dist * sign).reshape(points.shape[:-1])


def penetration_floating(lowest: Tensor, mask: Tensor | None = None) -> tuple[float, float]:
    """Mean penetration depth and floating height of the lowest paw: lowest [..., F] signed heights."""
    return _masked_mean((-lowest).clamp_min(0), mask), _masked_mean(lowest.clamp_min(0), mask)


def skating_ratio(paws: Tensor, heights: Tensor, fps: float, mask: Tensor | None = None) -> float:
    """Share of paw-contact frame pairs in which the paw slides (OmniControl's foot skating ratio).

    Args:
        paws: [..., F, P, 3] paw positions; heights: [..., F, P] signed heights above the scene.
        mask: [F] frames counted (a pair counts when both frames count).
    """
    contact = (heights[..., 1:, :] < CONTACT_HEIGHT_M) & (heights[..., :-1, :] < CONTACT_HEIGHT_M)
    v = paws[..., 1:, :, :] - paws[..., :-1, :, :]
    speed = torch.stack([v[..., 0], v[..., 2]], -1).norm(dim=-1) * fps
    skate = contact & (speed > SKATE_SPEED_MPS)
    if mask is not None:
        pair = (mask[1:] & mask[:-1])[:, None].expand_as(contact)
        contact, skate = contact & pair, skate & pair
    n = int(contact.sum())
    return float(skate.sum()) / n if n else 0.0


def jerk(x: Tensor, fps: float) -> float:
    """Mean jerk magnitude |x[t+3] - 3x[t+2] + 3x[t+1] - x[t]| * fps^3 of positions [..., F, K, 3] (m/s^3)."""
    d3 = x[..., 3:, :, :] - 3 * x[..., 2:-1, :, :] + 3 * x[..., 1:-2, :, :] - x[..., :-3, :, :]
    return float(d3.norm(dim=-1).mean() * fps**3)


def apd(samples: Tensor) -> float:
    """Average pairwise distance among N samples [N, F, K, 3]: mean over pairs of the mean point distance."""
    n = samples.shape[0]
    if n < 2:
        return 0.0
    pairs = [float((samples[i] - samples[j]).norm(dim=-1).mean()) for i, j in itertools.combinations(range(n), 2)]
    return sum(pairs) / len(pairs)


def ade(samples: Tensor, gt: Tensor) -> Tensor:
    """Average displacement error of each of N samples [N, F, K, 3] against gt [F, K, 3] -> [N] (mean |x - gt|)."""
    return (samples - gt).norm(dim=-1).mean(dim=(1, 2))


def min_ade(samples: Tensor, gt: Tensor) -> float:
    """Best-of-N average displacement error: the smallest :func:`ade` of the N samples."""
    return float(ade(samples, gt).min())


def mean_ade(samples: Tensor, gt: Tensor) -> float:
    """The mean :func:`ade` of the N samples [N, F, K, 3] against gt [F, K, 3].

    The ground truth of a calibrated generator is one more draw from the samples' distribution,
    so its mean ADE equals the samples' :func:`apd` in expectation; a larger one means samples too alike.

    Example:
        >>> s = torch.stack([torch.zeros(2, 1, 3), torch.ones(2, 1, 3)])
        >>> round(mean_ade(s, torch.zeros(2, 1, 3)) ** 2, 6)
        0.75
    """
    return float(ade(samples, gt).mean())
