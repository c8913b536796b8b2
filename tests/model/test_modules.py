"""Shapes and gradients of every module of the motion model."""

from __future__ import annotations

import math

import pytest

import torch

from pets_usd.model.articulation_vae import ArticulationVAE
from pets_usd.model.embeddings import FourierEmbedding, TemporalConv, time_embedding
from pets_usd.model.motion_model import MotionModel, compose_steps, relative_steps
from pets_usd.model.pointnet import PointNet
from pets_usd.model.trajectory_vae import TrajectoryVAE
from tests.model.conftest import stack, synthetic_clip, tiny_config


def _grads_flow(module, loss):
    loss.backward()
    params = [p for p in module.parameters() if p.requires_grad]
    assert params
    missing = [n for n, p in module.named_parameters() if p.grad is None or not torch.isfinite(p.grad).all()]
    assert not missing, missing
    assert any(p.grad.abs().sum() > 0 for p in params)


def test_pointnet_shape_grad_and_order_invariance():
    net = PointNet((8, 16), 12)
    pts = torch.randn(3, 50, 3, requires_grad=True)
    out = net(pts)
    assert out.shape == (3, 12)
    perm = torch.randperm(50)
    assert torch.allclose(net(pts[:, perm]), out, atol=1e-6)
    _grads_flow(net, out.square().sum())
    assert pts.grad is not None and pts.grad.abs().sum() > 0


def test_fourier_and_time_embeddings():
    e = FourierEmbedding(9, 3)
    x = torch.randn(2, 7, 9)
    y = e(x)
    assert y.shape == (2, 7, 9 * 7) and torch.equal(y[..., :9], x)
    tau = time_embedding(65, 128)
    assert tau.shape == (65, 128)
    assert torch.unique(tau, dim=0).shape[0] == 65  # every frame distinct


def test_temporal_conv_shapes_and_grads():
    tc = TemporalConv(8, blocks=2, downsample=2)
    x = torch.randn(2, 16, 8, requires_grad=True)
    y = tc(x)
    assert y.shape == (2, 4, 8)
    _grads_flow(tc, y.sum())


def test_trajectory_vae_shapes_and_grads():
    cfg = tiny_config()
    vae = TrajectoryVAE(cfg)
    b = stack([synthetic_clip(i) for i in range(2)])
    cond = vae.conditions(b["p_bg"], b["p_limb"], b["d_fg"], torch.randn(2, 9))
    assert cond.shape == (2, 6 * cfg.code_dim)  # bg, limb, G_0, D_fg, history, goal
    mu, lv = vae.encode(b["dg"], cond)
    assert mu.shape == lv.shape == (2, cfg.latent_trajectory)
    out = vae.decode(mu + lv.exp(), cond)
    assert out.shape == (2, cfg.num_steps, 9)
    mu_p, lv_p = vae.prior(cond)
    assert mu_p.shape == lv_p.shape == mu.shape
    _grads_flow(vae, out.square().sum() + mu_p.square().sum() + lv_p.sum())


def test_trajectory_vae_without_dfg_has_smaller_condition():
    cfg = tiny_config(use_dfg=False)
    vae = TrajectoryVAE(cfg)
    assert vae.mlp_fg is None and vae.cond_dim == 5 * cfg.code_dim
    legacy = TrajectoryVAE(tiny_config(use_dfg=False, history_frames=0, use_goal=False, conditional_prior=False))
    assert legacy.cond_dim == 3 * cfg.code_dim and legacy.prior_head is None


def test_articulation_vae_shapes_and_grads():
    cfg = tiny_config()
    vae = ArticulationVAE(cfg)
    T, J = cfg.num_steps, cfg.num_joints
    zg = vae.trajectory_codes(torch.randn(2, T + 1, 18))
    za0 = vae.start_code(torch.randn(2, J * 3), torch.randn(2, J * 3))
    mu, lv = vae.encode(torch.randn(2, T, J * 3), zg, za0)
    assert mu.shape == (2, cfg.latent_articulation)
    out = vae.decode(mu + lv.exp(), zg, za0)
    assert out.shape == (2, T, J * 3)
    _grads_flow(vae, out.square().sum())


def test_compose_and_relative_steps_are_inverse():
    b = stack([synthetic_clip(i) for i in range(3)])
    dg = relative_steps(b["g"])
    assert torch.allclose(dg, b["dg"], atol=1e-5)
    assert torch.allclose(compose_steps(b["g"][:, 0], dg), b["g"], atol=1e-4)


def test_motion_model_forward_all_terms_and_grads():
    cfg = tiny_config()
    m = MotionModel(cfg)
    b = stack([synthetic_clip(i) for i in range(4)])
    m.set_statistics(b["dg"], b["a"])
    out = m(b, torch.randn(4, cfg.latent_trajectory), torch.randn(4, cfg.latent_articulation), torch.randn(4, cfg.latent_trajectory))
    for k in ("loss", "recon_dg", "path", "heading", "kl_g", "cdd", "cdd_prior", "recon_a", "kl_a"):
        assert out[k].dim() == 0 and torch.isfinite(out[k]), k
    assert out["cdd"] > 0 and out["cdd_prior"] > 0
    assert out["g_pred"].shape == b["g"].shape and out["a_pred"].shape == b["a"].shape
    assert torch.equal(out["a_pred"][:, 0], b["a"][:, 0])
    _grads_flow(m, out["loss"])


def test_sample_shapes_start_pose_and_determinism():
    cfg = tiny_config()
    m = MotionModel(cfg).eval()
    c = synthetic_clip(0)
    g0 = c["g"][3]
    a0 = c["a"][0]
    cond = {"p_bg": c["p_bg"], "p_limb": c["p_limb"], "d_fg": c["d_fg"], "g0": g0, "a0": a0}
    g1, a1 = m.sample(cond, 5, torch.Generator().manual_seed(3))
    g2, a2 = m.sample(cond, 5, torch.Generator().manual_seed(3))
    assert g1.shape == (5, cfg.num_steps + 1, 4, 4) and a1.shape == (5, cfg.num_steps + 1, 25, 3)
    assert torch.equal(g1, g2) and torch.equal(a1, a2)
    assert torch.allclose(g1[:, 0], g0.expand(5, 4, 4)) and torch.allclose(a1[:, 0], a0.expand(5, 25, 3))
    r = g1[..., :3, :3]
    assert torch.allclose(r @ r.transpose(-1, -2), torch.eye(3).expand_as(r), atol=1e-4)
    g3, _ = m.sample(cond, 5, torch.Generator().manual_seed(4))
    assert not torch.equal(g1, g3)


def test_floating_terms_unit_and_prior_draw():
    b = stack([synthetic_clip(i) for i in range(4)])
    eps = (torch.randn(4, 8), torch.randn(4, 8), torch.randn(4, 8))
    outs = {}
    for name, kw in {"cm": {}, "m": {"cdd_unit_m": 1.0}, "off": {"use_cdd": False}, "posterior": {"cdd_prior_weight": 0.0}}.items():
        torch.manual_seed(0)
        m = MotionModel(tiny_config(**kw))
        m.set_statistics(b["dg"], b["a"])
        outs[name] = m(b, *eps)
    # the same network measured in cm and in m: a factor 100, for both floating terms
    assert torch.allclose(outs["cm"]["cdd"], 100 * outs["m"]["cdd"], rtol=1e-5)
    assert torch.allclose(outs["cm"]["cdd_prior"], 100 * outs["m"]["cdd_prior"], rtol=1e-5)
    # the prior draw decodes a different trajectory than the posterior sample
    assert outs["cm"]["cdd_prior"] > 0 and not torch.isclose(outs["cm"]["cdd_prior"], outs["cm"]["cdd"])
    assert outs["off"]["cdd"] == 0 and outs["off"]["cdd_prior"] == 0
    assert outs["posterior"]["cdd_prior"] == 0 and outs["posterior"]["cdd"] > 0
    # the prior term alone reaches the trajectory decoder
    m = MotionModel(tiny_config())
    m.set_statistics(b["dg"], b["a"])
    m(b, *eps)["cdd_prior"].backward()
    assert m.trajectory.dec_out.weight.grad.abs().sum() > 0
    assert all(p.grad is None or p.grad.abs().sum() == 0 for p in m.articulation.parameters())


def test_goal_heading_enters_the_condition_only_with_a_goal():
    cfg = tiny_config()
    assert cfg.goal_heading
    vae = TrajectoryVAE(cfg)
    b = stack([synthetic_clip(i) for i in range(2)])
    g0 = torch.randn(2, 9)
    goal, label = torch.randn(2, 3), torch.zeros(2, dtype=torch.long)
    left, right = torch.tensor([[1.0, 0.0]] * 2), torch.tensor([[-1.0, 0.0]] * 2)

    def code(mask, heading):
        return vae.conditions(b["p_bg"], b["p_limb"], b["d_fg"], g0, goal=goal, goal_mask=mask, goal_label=label,
                              goal_heading=heading)

    on, off = torch.ones(2, 1), torch.zeros(2, 1)
    assert not torch.allclose(code(on, left), code(on, right))  # which way to face is seen
    assert torch.equal(code(off, left), code(off, right))  # and ignored without a goal
    ahead = torch.tensor([[0.0, 1.0]] * 2)
    assert torch.equal(code(on, None), code(on, ahead))  # default: the start heading
    legacy = TrajectoryVAE(tiny_config(goal_heading=False))
    assert legacy.mlp_goal[0].in_features == vae.mlp_goal[0].in_features - 2


def _goal_batch(n: int) -> dict:
    """n synthetic clips whose goal (kept) is their own end."""
    b = stack([synthetic_clip(i) for i in range(n)])
    b["goal"] = b["g"][:, -1, :3, 3].clone()
    b["goal_mask"] = torch.ones(n, 1)
    b["goal_label"] = torch.ones(n, dtype=torch.long)
    b["goal_heading"] = torch.tensor([[0.0, 1.0]] * n)
    return b


def test_goal_end_trains_the_prior_draw_where_the_goal_is_kept():
    b = _goal_batch(4)
    torch.manual_seed(0)
    m = MotionModel(tiny_config(goal_end_weight=1.0))
    m.set_statistics(b["dg"], b["a"])
    eps = (torch.randn(4, 8), torch.randn(4, 8), torch.randn(4, 8))
    keep_two = torch.tensor([[0.9, 0.9], [0.9, 0.9], [0.1, 0.9], [0.1, 0.9]])  # goal dropout 0.25: clips 2, 3 lose it
    out = m(b, *eps, aux=keep_two)
    assert out["goal_end"] > 0
    # the term is the mean over clips of the kept ones' misses: dropping every goal zeroes it
    assert m(b, *eps, aux=torch.full((4, 2), 0.1))["goal_end"] == 0
    # it reaches the prior (the sampling path), which the posterior's terms never train
    out["goal_end"].backward()
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in m.trajectory.prior_head.parameters())
    assert MotionModel(tiny_config())(b, *eps, aux=keep_two)["goal_end"] == 0  # off by default


def test_tilt_term_sees_a_pitch_the_heading_term_does_not():
    from pets_usd.model.losses import heading_error, tilt_error

    g = torch.eye(4).repeat(2, 5, 1, 1)
    sat = g.clone()
    c, s = math.cos(0.3), math.sin(0.3)
    sat[:, 2:, 1, 1], sat[:, 2:, 1, 2], sat[:, 2:, 2, 1], sat[:, 2:, 2, 2] = c, s, -s, c  # nose up from frame 2
    assert torch.allclose(heading_error(sat, g), torch.zeros(2))
    assert torch.allclose(tilt_error(sat, g), torch.full((2,), 3 / 5 * s))
    # in the model the term trains the trajectory decoder only when weighted
    b = stack([synthetic_clip(i) for i in range(2)])
    torch.manual_seed(0)
    m = MotionModel(tiny_config(tilt_weight=1.0))
    m.set_statistics(b["dg"], b["a"])
    out = m(b)
    assert out["tilt"] > 0  # an untrained decoder tilts the body
    off = MotionModel(tiny_config())
    off.load_state_dict(m.state_dict())
    out_off = off(b)
    assert torch.allclose(out["loss"] - out_off["loss"], out["tilt"], atol=1e-5)


@pytest.mark.parametrize("term, weights", [("tilt", {"tilt_weight": 1.0, "tilt_scope": "rests"}),
                                           ("tilt", {"tilt_weight": 1.0, "tilt_scope": "rest_frames"}),
                                           ("height", {"rest_height_weight": 1.0})])
def test_rest_terms_count_only_windows_with_a_rest(term, weights):
    from pets_usd.core.motion import BEHAVIOURS

    b = stack([synthetic_clip(i) for i in range(3)])
    b["labels"][1, 10:] = BEHAVIOURS.index("sit")
    torch.manual_seed(0)
    m = MotionModel(tiny_config(**weights))
    m.set_statistics(b["dg"], b["a"])
    off = MotionModel(tiny_config())
    off.load_state_dict(m.state_dict())
    per_clip = []
    for k in range(3):
        one = {key: v[k:k + 1] for key, v in b.items()}
        per_clip.append(float(m(one)["loss"] - off(one)["loss"]))
        assert m(one)[term] > 0  # reported for every clip, counted only where there is a rest
    assert per_clip[0] == pytest.approx(0, abs=1e-6) and per_clip[2] == pytest.approx(0, abs=1e-6)
    whole = float(m({key: v[1:2] for key, v in b.items()})[term])
    if weights.get("tilt_scope") == "rest_frames":  # only the sitting frames 10..16 of the 16 steps
        assert 0 < per_clip[1] < whole
    else:
        assert per_clip[1] == pytest.approx(whole, rel=1e-4)
    with pytest.raises(ValueError, match="tilt_scope"):
        tiny_config(tilt_scope="sits").check()


def test_goal_end_scope_jumps_counts_only_windows_that_jump():
    b = _goal_batch(4)
    b["jump"][1, 3] = True
    torch.manual_seed(0)
    every = MotionModel(tiny_config(goal_end_weight=1.0))
    every.set_statistics(b["dg"], b["a"])
    jumps = MotionModel(tiny_config(goal_end_weight=1.0, goal_end_scope="jumps"))
    jumps.load_state_dict(every.state_dict())
    eps = (torch.randn(4, 8), torch.randn(4, 8), torch.randn(4, 8))
    keep = torch.full((4, 2), 0.9)
    with torch.no_grad():
        per_clip = [float(every({k: v[i : i + 1] for k, v in b.items()}, *(e[i : i + 1] for e in eps), aux=keep[:1])["goal_end"])
                    for i in range(4)]
        assert float(jumps(b, *eps, aux=keep)["goal_end"]) == pytest.approx(per_clip[1] / 4, rel=1e-5)
        assert float(every(b, *eps, aux=keep)["goal_end"]) == pytest.approx(sum(per_clip) / 4, rel=1e-5)


def test_prior_temperature_scales_the_latent_draws_around_the_prior_mean():
    c = synthetic_clip(0)
    cond = {"p_bg": c["p_bg"], "p_limb": c["p_limb"], "d_fg": c["d_fg"], "g0": c["g"][0], "a0": c["a"][0]}
    torch.manual_seed(0)
    m = MotionModel(tiny_config(prior_temperature=1.0)).eval()
    seen = []
    decode = m.trajectory.decode
    m.trajectory.decode = lambda z, cd: seen.append(z) or decode(z, cd)  # records the latents the sampler decodes
    mu_p, _ = m.trajectory.prior(m.condition_code({k: cond[k][None] for k in ("p_bg", "p_limb", "d_fg")}, c["g"][:1]))
    with torch.no_grad():
        g1, _ = m.sample(cond, 6, torch.Generator().manual_seed(3))
        m.cfg.prior_temperature = 2.5
        g2, _ = m.sample(cond, 6, torch.Generator().manual_seed(3))
    assert torch.allclose(seen[1] - mu_p, 2.5 * (seen[0] - mu_p), atol=1e-5)
    assert not torch.equal(g1, g2)
    with pytest.raises(ValueError, match="prior_temperature"):
        tiny_config(prior_temperature=0.0).check()


def test_a_config_saved_before_the_prior_temperature_samples_at_one():
    from pets_usd.model.config import ModelConfig

    saved = tiny_config().to_dict()
    saved.pop("prior_temperature")
    assert ModelConfig.from_saved(saved).prior_temperature == 1.0
