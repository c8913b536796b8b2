"""The motion model: Trajectory VAE + Articulation VAE, trained jointly, sampled in sequence."""

from __future__ import annotations

from typing import Mapping

import torch
from torch import Tensor, nn

from pets_usd.core.easing import smoothstep
from pets_usd.core.geometry.se3 import invert_rigid, rigid_from_9d, rigid_to_9d
from pets_usd.model.articulation_vae import ArticulationVAE
from pets_usd.model.config import ModelConfig
from pets_usd.model.losses import (floating_loss, goal_end_error, heading_error, height_error, kl_normal_normal, l1, paw_losses,
                                   tilt_error)
from pets_usd.model.trajectory_vae import TrajectoryVAE

IDENTITY_9D = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0)


def compose_steps(g0: Tensor, dg: Tensor) -> Tensor:
    """Root poses from a start pose and relative steps: G_t = G_{t-1} @ dG_t.

    Args:
        g0: [B, 4, 4]; dg: [B, T, 9] (6D rotation + translation, re-orthonormalised).

    Returns:
        [B, T+1, 4, 4].
    """
    steps = rigid_from_9d(dg)
    out = [g0]
    for t in range(dg.shape[1]):
        out.append(out[-1] @ steps[:, t])
    return torch.stack(out, dim=1)


def ease_from_steps(dg: Tensor, prefix: Tensor) -> Tensor:
    """Blend the first K steps of dg [B, T, 9] from ``prefix`` [K, 9] (or [B, K, 9]) into dg's own.

    Step k (0-based) is ``(1 - w) prefix_k + w dg_k`` with w = smoothstep((k + 1) / (K + 1)), so a
    chained clip starts on the steps the clip before it had planned for the same frames and
    eases into its own (9D steps: the 6D rotation is re-orthonormalised when composed).

    Example:
        >>> dg = torch.zeros(1, 4, 9); out = ease_from_steps(dg, torch.ones(3, 9))
        >>> [round(v, 3) for v in out[0, :, 0].tolist()]
        [0.844, 0.5, 0.156, 0.0]
    """
    k = prefix.shape[-2]
    if k == 0:
        return dg
    x = torch.arange(1, k + 1, dtype=dg.dtype, device=dg.device) / (k + 1)
    w = smoothstep(x)[:, None]
    head = (1 - w) * prefix.to(dg) + w * dg[:, :k]
    return torch.cat([head, dg[:, k:]], dim=1)


def rest_frames(labels: Tensor) -> Tensor:
    """Which frames of behaviour ids ``labels`` [...] are a rest (:data:`~pets_usd.core.motion.REST_BEHAVIOURS`): bool [...].

    Example:
        >>> rest_frames(torch.tensor([[1, 4, 5, 7]])).tolist()
        [[False, True, True, False]]
    """
    from pets_usd.core.motion import BEHAVIOURS, REST_BEHAVIOURS

    return torch.isin(labels, torch.tensor([BEHAVIOURS.index(b) for b in REST_BEHAVIOURS], device=labels.device))


def relative_steps(g: Tensor) -> Tensor:
    """dG_t = inv(G_{t-1}) @ G_t as 9D: g [B, T+1, 4, 4] -> [B, T, 9]."""
    return rigid_to_9d(invert_rigid(g[:, :-1]) @ g[:, 1:])


class MotionModel(nn.Module):
    """Trajectory VAE + Articulation VAE with the data statistics they were trained on.

    Example:
        >>> cfg = ModelConfig(num_steps=8, pointnet_widths=(8,), code_dim=8, channels=8, hidden=16, time_dim=8)
        >>> m = MotionModel(cfg)
        >>> cond = {"p_bg": torch.rand(100, 3), "p_limb": torch.rand(20, 3), "d_fg": torch.tensor([0.2])}
        >>> g, a = m.sample(cond, 3, torch.Generator().manual_seed(0))
        >>> tuple(g.shape), tuple(a.shape)
        ((3, 9, 4, 4), (3, 9, 25, 3))
    """

    def __init__(self, cfg: ModelConfig | None = None):
        super().__init__()
        self.cfg = cfg = cfg or ModelConfig()
        cfg.check()
        self.trajectory = TrajectoryVAE(cfg)
        self.articulation = ArticulationVAE(cfg)
        J3 = cfg.num_joints * 3
        self.register_buffer("dg_mean", torch.tensor(IDENTITY_9D))
        self.register_buffer("dg_std", torch.ones(9))
        self.register_buffer("a_std", torch.ones(J3))
        from pets_usd.core.species.quad import QUAD_PARENTS, quad_skeleton

        # the quad layout's parents and paws for the paw losses (the rest pose comes with each clip)
        self._parents = list(QUAD_PARENTS) if cfg.num_joints == len(QUAD_PARENTS) else None
        self._paw_joints = list(quad_skeleton().paw_joints) if self._parents else []

    # ---- statistics ---------------------------------------------------------------------------
    @torch.no_grad()
    def set_statistics(self, dg: Tensor, a: Tensor) -> None:
        """Set normalisation from training data: dg [N, T, 9], a [N, T+1, J, 3]."""
        flat = dg.reshape(-1, 9).double()
        self.dg_mean.copy_(flat.mean(0).float())
        self.dg_std.copy_(flat.std(0).clamp_min(1e-3).float())
        delta = (a[:, 1:] - a[:, :1]).reshape(-1, self.cfg.num_joints * 3).double()
        self.a_std.copy_(delta.std(0).clamp_min(1e-2).float())

    def _norm_dg(self, dg: Tensor) -> Tensor:
        return (dg - self.dg_mean) / self.dg_std

    def _denorm_dg(self, x: Tensor) -> Tensor:
        return x * self.dg_std + self.dg_mean

    def _traj_features(self, g: Tensor) -> Tensor:
        """[G_t 9D, normalised dG_t 9D] per frame, dG_0 = identity: g [B, T+1, 4, 4] -> [B, T+1, 18]."""
        dg = self._norm_dg(relative_steps(g))
        ident = self._norm_dg(self.dg_mean.new_tensor(IDENTITY_9D)).expand(g.shape[0], 1, 9)
        return torch.cat([rigid_to_9d(g), torch.cat([ident, dg], dim=1)], dim=-1)

    @staticmethod
    def _strided_subset(points: Tensor, k: int) -> Tensor:
        """At most k points of [B, N, 3], evenly strided (deterministic)."""
        return points[:, :: max(1, points.shape[1] // k)][:, :k]

    def _decode_trajectory(self, g0: Tensor, z_g: Tensor, cond: Tensor) -> Tensor:
        """Root poses [B, T+1, 4, 4] decoded from z_G [B, Z_G] under the condition code, from g0 [B, 4, 4]."""
        return compose_steps(g0, self._denorm_dg(self.trajectory.decode(z_g, cond)))

    def condition_code(self, batch: Mapping[str, Tensor], g0: Tensor, goal_keep: Tensor | None = None) -> Tensor:
        """The trajectory VAE's condition code c_G [B, cond_dim] of a batch (training or sampling).

        ``goal_keep`` [B] (0/1) masks goals out of some clips (goal dropout in training).
        """
        hist = batch.get("hist")
        mask = batch.get("goal_mask")
        if mask is not None and goal_keep is not None:
            mask = mask * goal_keep[:, None]
        return self.trajectory.conditions(
            batch["p_bg"], batch["p_limb"], batch["d_fg"], rigid_to_9d(g0),
            None if hist is None else rigid_to_9d(hist), batch.get("goal"), mask, batch.get("goal_label"),
            batch.get("goal_heading"))

    # ---- training -----------------------------------------------------------------------------
    def forward(
        self,
        batch: Mapping[str, Tensor],
        eps_g: Tensor | None = None,
        eps_a: Tensor | None = None,
        z_prior: Tensor | None = None,
        aux: Tensor | None = None,
    ) -> dict[str, Tensor]:
        """Loss terms for a batch (see the batch contract in pets_usd.data).

        Args:
            batch: "p_bg" [B, N_bg, 3], "p_limb" [B, N_limb, 3], "d_fg" [B, 1], "g" [B, T+1, 4, 4],
                "a" [B, T+1, J, 3] (and "dg" [B, T, 9]; recomputed from "g" if absent); optional
                "hist" [B, H, 4, 4], "a_prev" [B, J, 3], "goal" [B, 3], "goal_mask" [B, 1], "goal_heading" [B, 2],
                "goal_label" [B] (absent: no history, no goal), "jump" [B, T+1] (bool; what ``goal_end_scope`` "jumps" counts).
            eps_g, eps_a: reparameterisation noise [B, Z_G], [B, Z_A]; None uses the posterior mean.
            z_prior: standard normal draws [B, Z_G] for the prior floating term
                (``cfg.cdd_prior_weight``), mapped through the prior; None uses the prior mean.
            aux: uniform draws [B, 2] in [0, 1): column 0 drops the goal where < ``cfg.goal_dropout``,
                column 1 conditions the articulation on the decoded trajectory where <
                ``cfg.articulation_decoded_fraction``. None (evaluation): neither.

        Returns:
            dict with "loss" (scalar) and per-term batch means ("recon_dg", "path", "kl_g", "cdd",
            "cdd_prior", "goal_end", "recon_a", "kl_a", "heading", "tilt", "height"; the two floating terms in ``cfg.cdd_unit_m``), plus
            "g_pred" [B, T+1, 4, 4] and "a_pred" [B, T+1, J, 3].
        """
        cfg = self.cfg
        g, a = batch["g"], batch["a"]
        B = g.shape[0]
        dg = batch["dg"] if "dg" in batch else relative_steps(g)
        goal_keep = None if aux is None else (aux[:, 0] >= cfg.goal_dropout).to(g.dtype)
        cond = self.condition_code(batch, g[:, 0], goal_keep)
        dg_n = self._norm_dg(dg)
        mu_g, lv_g = self.trajectory.encode(dg_n, cond)
        mu_p, lv_p = self.trajectory.prior(cond)
        z_g = mu_g if eps_g is None else mu_g + eps_g * (0.5 * lv_g).exp()
        dg_hat_n = self.trajectory.decode(z_g, cond)
        g_pred = compose_steps(g[:, 0], self._denorm_dg(dg_hat_n))
        recon_dg = l1(dg_hat_n, dg_n)
        path = l1(g_pred[:, 1:, :3, 3], g[:, 1:, :3, 3]) / cfg.path_scale_m
        heading = heading_error(g_pred[:, 1:], g[:, 1:]) / cfg.heading_scale_rad
        kl_g = kl_normal_normal(mu_g, lv_g, mu_p, lv_p)
        loss_g = recon_dg + cfg.path_weight * path + cfg.kl_trajectory * kl_g
        if cfg.heading_weight > 0:
            loss_g = loss_g + cfg.heading_weight * heading
        # the frames and windows with a sit, lie or groom, where the rest terms count
        rests = (rest_frames(batch["labels"]) if "labels" in batch else torch.zeros(g.shape[:2], dtype=torch.bool,
                                                                                      device=g.device)).to(g.dtype)
        rest_windows = rests.amax(dim=1)
        tilt = tilt_error(g_pred[:, 1:], g[:, 1:]) / cfg.heading_scale_rad
        if cfg.tilt_weight > 0:
            if cfg.tilt_scope == "rest_frames":
                counted = tilt_error(g_pred[:, 1:], g[:, 1:], rests[:, 1:]) / cfg.heading_scale_rad
            else:
                counted = tilt if cfg.tilt_scope == "all" else tilt * rest_windows
            loss_g = loss_g + cfg.tilt_weight * counted
        height = height_error(g_pred[:, 1:], g[:, 1:]) / cfg.path_scale_m
        if cfg.rest_height_weight > 0:
            loss_g = loss_g + cfg.rest_height_weight * height * rest_windows
        cdd = cdd_prior = goal_end = torch.zeros(B, device=g.device)
        g_prior = None
        if (cfg.use_cdd and cfg.cdd_prior_weight > 0) or cfg.goal_end_weight > 0:
            z0 = mu_p if z_prior is None else mu_p + z_prior * (0.5 * lv_p).exp()
            g_prior = self._decode_trajectory(g[:, 0], z0, cond)
        if cfg.use_cdd:
            p_limb = self._strided_subset(batch["p_limb"], cfg.cdd_limb_points)
            p_bg = self._strided_subset(batch["p_bg"], cfg.cdd_bg_points)
            cdd = floating_loss(g, g_pred, p_limb, p_bg, cfg.cdd_frame_stride) / cfg.cdd_unit_m
            loss_g = loss_g + cfg.cdd_weight * cdd
            if cfg.cdd_prior_weight > 0:
                cdd_prior = floating_loss(g, g_prior, p_limb, p_bg, cfg.cdd_frame_stride) / cfg.cdd_unit_m
                loss_g = loss_g + cfg.cdd_prior_weight * cdd_prior
        if cfg.goal_end_weight > 0 and "goal_mask" in batch:
            kept = batch["goal_mask"][:, 0] * (1.0 if goal_keep is None else goal_keep)
            if cfg.goal_end_scope == "jumps":
                kept = kept * batch["jump"].flatten(1).any(dim=1).to(kept.dtype) if "jump" in batch else kept * 0
            goal_end = kept * goal_end_error(g_prior, g, cfg.path_scale_m, cfg.heading_scale_rad)
            loss_g = loss_g + cfg.goal_end_weight * goal_end
        # articulation VAE, conditioned on the ground-truth trajectory (teacher forcing), or on the
        # decoded one (no gradient) in a share of clips
        J3 = cfg.num_joints * 3
        a_flat = a.reshape(B, a.shape[1], J3)
        g_art = g
        if aux is not None and cfg.articulation_decoded_fraction > 0:
            use_dec = (aux[:, 1] < cfg.articulation_decoded_fraction)[:, None, None, None]
            g_art = torch.where(use_dec, g_pred.detach(), g)
        z_traj = self.articulation.trajectory_codes(self._traj_features(g_art))
        a_prev = batch.get("a_prev")
        z_a0 = self.articulation.start_code(a_flat[:, 0], None if a_prev is None else a_prev.reshape(B, J3))
        delta_n = (a_flat[:, 1:] - a_flat[:, :1]) / self.a_std
        mu_a, lv_a = self.articulation.encode(delta_n, z_traj, z_a0)
        z_a = mu_a if eps_a is None else mu_a + eps_a * (0.5 * lv_a).exp()
        delta_hat = self.articulation.decode(z_a, z_traj, z_a0)
        recon_a = l1(delta_hat, delta_n)
        kl_a = kl_normal_normal(mu_a, lv_a, torch.zeros_like(mu_a), torch.zeros_like(lv_a))
        loss_a = recon_a + cfg.kl_articulation * kl_a
        a_pred = torch.cat([a_flat[:, :1], a_flat[:, :1] + delta_hat * self.a_std], dim=1).reshape(a.shape)
        paw = skate = torch.zeros(B, device=g.device)
        if (cfg.paw_weight > 0 or cfg.skate_weight > 0) and "rest" in batch and self._parents:
            paw, skate = paw_losses(batch["rest"], self._parents, self._paw_joints, a, a_pred, g, g_art,
                                    cfg.stance_speed_m_s / cfg.fps)
            paw, skate = paw / cfg.path_scale_m, skate / 0.01
            loss_a = loss_a + cfg.paw_weight * paw + cfg.skate_weight * skate
        loss = (loss_g + loss_a).mean()
        return {
            "loss": loss,
            "recon_dg": recon_dg.mean(),
            "path": path.mean(),
            "heading": heading.mean(),
            "tilt": tilt.mean(),
            "height": height.mean(),
            "kl_g": kl_g.mean(),
            "cdd": cdd.mean(),
            "cdd_prior": cdd_prior.mean(),
            "goal_end": goal_end.mean(),
            "recon_a": recon_a.mean(),
            "kl_a": kl_a.mean(),
            "paw": paw.mean(),
            "skate": skate.mean(),
            "g_pred": g_pred,
            "a_pred": a_pred,
        }

    # ---- inference ----------------------------------------------------------------------------
    def decode_articulation(self, g: Tensor, a0: Tensor, z_a: Tensor, a_prev: Tensor | None = None) -> Tensor:
        """A_0..A_T from a trajectory g [B, T+1, 4, 4], a0 [B, J, 3], z_A [B, Z_A] and (with a
        history) A_{-1} [B, J, 3] -> [B, T+1, J, 3]."""
        B, J = a0.shape[0], self.cfg.num_joints
        a0f = a0.reshape(B, J * 3)
        z_traj = self.articulation.trajectory_codes(self._traj_features(g))
        z_a0 = self.articulation.start_code(a0f, None if a_prev is None else a_prev.reshape(B, J * 3))
        delta = self.articulation.decode(z_a, z_traj, z_a0) * self.a_std
        return torch.cat([a0f[:, None], a0f[:, None] + delta], dim=1).reshape(B, -1, J, 3)

    @torch.no_grad()
    def reconstruct(self, batch: Mapping[str, Tensor]) -> tuple[Tensor, Tensor]:
        """Posterior-mean reconstruction of a batch -> (g [B, T+1, 4, 4], a [B, T+1, J, 3])."""
        out = self.forward(batch)
        return out["g_pred"], out["a_pred"]

    @torch.no_grad()
    def sample(self, conditions: Mapping[str, Tensor], num_samples: int = 1, generator: torch.Generator | None = None,
               prefix_steps: Tensor | None = None) -> tuple[Tensor, Tensor]:
        """Generate motions for one set of conditions.

        Args:
            conditions: "p_bg" [N_bg, 3], "p_limb" [N_limb, 3], "d_fg" [1] (metres), optional
                "g0" [4, 4] (start pose in the frame of p_bg; default identity) and "a0" [J, 3]
                (default rest), and where the config uses them "hist" [H, 4, 4], "a_prev" [J, 3],
                "goal" [3] + "goal_mask" [1] + "goal_label" [] + "goal_heading" [2] (default: no
                history, no goal; the goal's heading defaults to the start heading). A
                leading batch axis of 1 is accepted on each.
            num_samples: N.
            generator: torch.Generator for the latent draws (fixed seed -> identical output).
            prefix_steps: [K, 9] relative root steps (the model's units) the first K steps ease
                from (:func:`ease_from_steps`): a chained clip's overlap with the clip before it,
                so the seam keeps its speed. The articulation is decoded on the eased trajectory.

        Returns:
            (g [N, T+1, 4, 4] with g[:, 0] = g0, a [N, T+1, J, 3] with a[:, 0] = a0).
        """
        cfg = self.cfg
        dev, dtype = self.dg_mean.device, self.dg_mean.dtype

        def one(name: str, shape: tuple[int, ...], default: Tensor | None = None) -> Tensor:
            x = conditions.get(name)
            if x is None:
                if default is None:
                    raise KeyError(f"sample(): missing condition {name!r}")
                x = default
            x = torch.as_tensor(x, dtype=dtype, device=dev)
            if x.dim() == len(shape):
                x = x[None]
            return x.expand((num_samples,) + tuple(x.shape[1:]))

        p_bg = one("p_bg", (0, 3))
        p_limb = one("p_limb", (0, 3))
        d_fg = one("d_fg", (1,)).reshape(num_samples, 1)
        g0 = one("g0", (4, 4), torch.eye(4))
        a0 = one("a0", (cfg.num_joints, 3), torch.zeros(cfg.num_joints, 3))
        batch = {"p_bg": p_bg, "p_limb": p_limb, "d_fg": d_fg}
        if "hist" in conditions:
            batch["hist"] = one("hist", (cfg.history_frames, 4, 4))
        if "goal" in conditions:
            batch["goal"] = one("goal", (3,))
            batch["goal_mask"] = one("goal_mask", (1,), torch.ones(1)).reshape(num_samples, 1)
            label = torch.as_tensor(conditions.get("goal_label", 0), dtype=torch.long, device=dev).reshape(-1)[:1]
            batch["goal_label"] = label.expand(num_samples)
            if "goal_heading" in conditions:
                batch["goal_heading"] = one("goal_heading", (2,))
        a_prev = one("a_prev", (cfg.num_joints, 3)) if "a_prev" in conditions else None
        # drawn in float32 whatever the model's dtype, so a float64 copy draws the same latents
        eps = torch.randn(num_samples, cfg.latent_trajectory, generator=generator).to(dev, dtype)
        z_a = torch.randn(num_samples, cfg.latent_articulation, generator=generator).to(dev, dtype)
        cond = self.condition_code(batch, g0)
        mu_p, lv_p = self.trajectory.prior(cond)
        sd = (0.5 * lv_p).exp() * cfg.prior_temperature
        dg = self._denorm_dg(self.trajectory.decode(mu_p + eps * sd, cond))
        if prefix_steps is not None:
            dg = ease_from_steps(dg, torch.as_tensor(prefix_steps, dtype=dg.dtype, device=dev))
        g = compose_steps(g0, dg)
        a = self.decode_articulation(g, a0, z_a, a_prev)
        return g, a
