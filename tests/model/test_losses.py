"""ELBO terms and the floating loss L_CDD."""

from __future__ import annotations

import torch

from pets_usd.model.losses import floating_loss, kl_normal, l1, limb_chamfer
from tests.model.conftest import stack, synthetic_clip


def test_kl_zero_at_prior_and_positive_elsewhere():
    assert torch.allclose(kl_normal(torch.zeros(3, 5), torch.zeros(3, 5)), torch.zeros(3))
    assert (kl_normal(torch.ones(3, 5), torch.zeros(3, 5)) > 0).all()
    assert (kl_normal(torch.zeros(3, 5), torch.full((3, 5), -1.0)) > 0).all()


def test_l1_per_sample():
    a = torch.zeros(2, 4, 3)
    b = torch.ones(2, 4, 3)
    b[1] *= 2
    assert torch.allclose(l1(a, b), torch.tensor([1.0, 2.0]))


def test_floating_loss_zero_for_ground_truth_and_grows_with_floating():
    b = stack([synthetic_clip(i) for i in range(3)])
    g = b["g"]
    zero = floating_loss(g, g.clone(), b["p_limb"], b["p_bg"])
    assert torch.allclose(zero, torch.zeros(3), atol=1e-7)
    losses = []
    for h in (0.02, 0.1, 0.3):
        lifted = g.clone()
        lifted[:, :, 1, 3] += h
        losses.append(floating_loss(g, lifted, b["p_limb"], b["p_bg"]))
    assert (losses[0] > 0).all()
    assert (losses[1] > losses[0]).all() and (losses[2] > losses[1]).all()


def test_floating_loss_gradient_pushes_down_to_ground_truth():
    b = stack([synthetic_clip(0)])
    lifted = b["g"].clone()
    lifted[:, :, 1, 3] += 0.2
    lifted.requires_grad_(True)
    floating_loss(b["g"], lifted, b["p_limb"], b["p_bg"]).sum().backward()
    assert (lifted.grad[:, :, 1, 3] > 0).all()  # descent lowers the root


def test_limb_chamfer_matches_direct_definition():
    b = stack([synthetic_clip(1)])
    c = limb_chamfer(b["g"][:, :2], b["p_limb"], b["p_bg"])
    posed = b["p_limb"][0] @ b["g"][0, 1, :3, :3].T + b["g"][0, 1, :3, 3]
    direct = torch.cdist(posed, b["p_bg"][0]).amin(-1).mean()
    assert torch.allclose(c[0, 1], direct, atol=1e-6)


def test_kl_between_normals_matches_closed_form():
    from pets_usd.model.losses import kl_normal_normal

    # KL(N(1, e^0) || N(0, e^{log 4})) per dim = 0.5 * (log 4 - 0 + (1 + 1) / 4 - 1)
    mu_q, lv_q = torch.ones(1, 3), torch.zeros(1, 3)
    mu_p, lv_p = torch.zeros(1, 3), torch.full((1, 3), float(torch.log(torch.tensor(4.0))))
    expected = 3 * 0.5 * (float(torch.log(torch.tensor(4.0))) + 0.5 - 1.0)
    assert abs(float(kl_normal_normal(mu_q, lv_q, mu_p, lv_p)[0]) - expected) < 1e-6


def test_paw_losses_see_a_sliding_stance_paw_and_a_misplaced_paw():
    from pets_usd.core.species.quad import quad_skeleton
    from pets_usd.model.losses import paw_losses

    sk = quad_skeleton()
    rest = torch.tensor(sk.rest_positions, dtype=torch.float32)[None]
    F = 10
    a = torch.zeros(1, F, 25, 3)
    g_gt = torch.eye(4).repeat(1, F, 1, 1)  # the ground truth stands still: every paw stands
    pos, slide = paw_losses(rest, sk.parents, sk.paw_joints, a, a, g_gt, g_gt, 0.003)
    assert float(pos[0]) == 0.0 and float(slide[0]) == 0.0
    # the same legs on a root gliding 1 cm per frame: each standing paw slides 1 cm per frame
    g_glide = g_gt.clone()
    g_glide[0, :, 2, 3] = 0.01 * torch.arange(F)
    _, slide = paw_losses(rest, sk.parents, sk.paw_joints, a, a, g_gt, g_glide, 0.003)
    assert abs(float(slide[0]) - 0.01) < 1e-6
    # where the ground-truth paws move faster than the stance speed, sliding is not counted
    _, slide = paw_losses(rest, sk.parents, sk.paw_joints, a, a, g_glide, g_glide, 0.003)
    assert float(slide[0]) == 0.0
    # a bent shoulder moves the fore paws relative to the root: the position term sees it
    bent = a.clone()
    bent[..., sk.names.index("L_shoulder"), 0] = 0.5
    pos, _ = paw_losses(rest, sk.parents, sk.paw_joints, a, bent, g_gt, g_gt, 0.003)
    assert float(pos[0]) > 0.001
