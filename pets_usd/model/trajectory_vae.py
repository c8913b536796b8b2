"""Trajectory VAE (paper Sec. 3.2.1): generates the root steps dG_1..dG_T from the start pose
and the scene.

mu, sigma = E_G(z_dG, z_G0, z_limb, z_bg, D_fg, tau);  dG_hat = D_G(z_G, z_G0, z_limb, z_bg, z_fg, tau)

Choices where the paper is silent: D_fg (through a small MLP, code z_fg) enters the decoder as
well as the encoder, otherwise a sampled trajectory could not depend on it. Optional condition
codes (``ModelConfig``): the root history before the clip (z_hist), the goal, the heading and
the behaviour wanted there (z_goal, zero when masked); and a learned conditional prior p(z_G | c) (the paper
writes p(z_G | c_G)) in place of N(0, I).
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from pets_usd.model.config import ModelConfig
from pets_usd.model.embeddings import FourierEmbedding, TemporalConv, mlp, time_embedding
from pets_usd.model.pointnet import PointNet


class TrajectoryVAE(nn.Module):
    """Conditional VAE over the (normalised) root steps dG [B, T, 9].

    Example:
        >>> cfg = ModelConfig(num_steps=8, pointnet_widths=(8,), code_dim=8, channels=8, hidden=8, time_dim=8)
        >>> vae = TrajectoryVAE(cfg)
        >>> c = vae.conditions(torch.zeros(2, 50, 3), torch.zeros(2, 20, 3), torch.zeros(2, 1), torch.zeros(2, 9))
        >>> mu, logvar = vae.encode(torch.zeros(2, 8, 9), c)
        >>> vae.decode(mu, c).shape
        torch.Size([2, 8, 9])
    """

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.cfg = cfg
        k, L = cfg.code_dim, cfg.fourier_octaves
        self.pointnet_bg = PointNet(cfg.pointnet_widths, k)
        self.pointnet_limb = PointNet(cfg.pointnet_widths, k)
        self.fourier_pose = FourierEmbedding(9, L)
        self.mlp_g0 = mlp(self.fourier_pose.out_dim, cfg.hidden, k)
        self.fourier_dfg = FourierEmbedding(1, L)
        self.mlp_fg = mlp(self.fourier_dfg.out_dim, cfg.hidden, k) if cfg.use_dfg else None
        self.register_buffer("tau", time_embedding(cfg.num_steps + 1, cfg.time_dim), persistent=False)
        n_codes = 4 if cfg.use_dfg else 3
        self.mlp_hist = None
        if cfg.history_frames:
            self.mlp_hist = mlp(cfg.history_frames * self.fourier_pose.out_dim, cfg.hidden, k)
            n_codes += 1
        self.mlp_goal = self.behaviour_embedding = None
        if cfg.use_goal:
            self.fourier_goal = FourierEmbedding(3, L)
            self.behaviour_embedding = nn.Embedding(cfg.num_behaviours, 16)
            heading = 2 if cfg.goal_heading else 0
            self.mlp_goal = mlp(self.fourier_goal.out_dim + heading + 16 + 1, cfg.hidden, k)
            n_codes += 1
        self.cond_dim = k * n_codes
        self.prior_head = mlp(self.cond_dim, cfg.hidden, 2 * cfg.latent_trajectory) if cfg.conditional_prior else None
        c = cfg.channels
        # encoder E_G: per-step MLP_dG on Fourier(dG_t) + tau_t, ConvNet over time, MLP head
        self.mlp_dg = mlp(self.fourier_pose.out_dim + cfg.time_dim, cfg.hidden, c)
        self.enc_conv = TemporalConv(c, blocks=2, downsample=3)
        self.enc_head = mlp(c + self.cond_dim, cfg.hidden, 2 * cfg.latent_trajectory)
        # decoder D_G: per-step input [z_G, conditions, tau_t], ConvNet over time, linear out
        self.dec_in = mlp(cfg.latent_trajectory + self.cond_dim + cfg.time_dim, cfg.hidden, c)
        self.dec_conv = TemporalConv(c, blocks=3)
        self.dec_out = nn.Linear(c, 9)

    def conditions(self, p_bg: Tensor, p_limb: Tensor, d_fg: Tensor, g0_9d: Tensor, hist_9d: Tensor | None = None,
                   goal: Tensor | None = None, goal_mask: Tensor | None = None, goal_label: Tensor | None = None,
                   goal_heading: Tensor | None = None) -> Tensor:
        """Condition code c_G [B, cond_dim] from p_bg [B, N_bg, 3], p_limb [B, N_limb, 3],
        d_fg [B, 1], G_0 as 6D + translation [B, 9] and, where the config uses them, the history
        hist_9d [B, H, 9] (default: G_0 repeated) and the goal [B, 3] with goal_mask [B, 1],
        goal_label [B] and goal_heading [B, 2] (sin, cos of the yaw wanted there in the start
        frame; default: the start heading). No goal given: masked out."""
        B = g0_9d.shape[0]
        codes = [self.pointnet_bg(p_bg), self.pointnet_limb(p_limb), self.mlp_g0(self.fourier_pose(g0_9d))]
        if self.mlp_fg is not None:
            codes.append(self.mlp_fg(self.fourier_dfg(d_fg)))
        if self.mlp_hist is not None:
            if hist_9d is None:
                hist_9d = g0_9d[:, None].expand(B, self.cfg.history_frames, 9)
            codes.append(self.mlp_hist(self.fourier_pose(hist_9d).flatten(1)))
        if self.mlp_goal is not None:
            if goal is None or goal_mask is None:
                goal, goal_mask = g0_9d.new_zeros(B, 3), g0_9d.new_zeros(B, 1)
            if goal_label is None:
                goal_label = torch.zeros(B, dtype=torch.long, device=g0_9d.device)
            parts = [self.fourier_goal(goal), self.behaviour_embedding(goal_label)]
            if self.cfg.goal_heading:
                if goal_heading is None:
                    goal_heading = torch.cat([g0_9d.new_zeros(B, 1), g0_9d.new_ones(B, 1)], dim=-1)
                parts.append(goal_heading)
            feats = torch.cat(parts, dim=-1) * goal_mask
            codes.append(self.mlp_goal(torch.cat([feats, goal_mask], dim=-1)))
        return torch.cat(codes, dim=-1)

    def prior(self, cond: Tensor) -> tuple[Tensor, Tensor]:
        """Prior (mu, logvar) [B, Z] of z_G under the condition code: learned, or N(0, I)."""
        if self.prior_head is None:
            zeros = cond.new_zeros(cond.shape[0], self.cfg.latent_trajectory)
            return zeros, zeros
        mu, logvar = self.prior_head(cond).chunk(2, dim=-1)
        return mu, logvar.clamp(-8.0, 4.0)

    def encode(self, dg_norm: Tensor, cond: Tensor) -> tuple[Tensor, Tensor]:
        """dg_norm [B, T, 9] (normalised steps), cond [B, cond_dim] -> (mu, logvar) each [B, Z]."""
        T = dg_norm.shape[1]
        tau = self.tau[1 : T + 1].expand(dg_norm.shape[0], T, -1)
        h = self.mlp_dg(torch.cat([self.fourier_pose(dg_norm), tau], dim=-1))  # [B, T, C]
        h = self.enc_conv(h).mean(dim=1)  # [B, C]
        mu, logvar = self.enc_head(torch.cat([h, cond], dim=-1)).chunk(2, dim=-1)
        return mu, logvar.clamp(-12.0, 6.0)

    def decode(self, z: Tensor, cond: Tensor) -> Tensor:
        """z [B, Z], cond [B, cond_dim] -> normalised steps dG_hat [B, T, 9]."""
        T = self.cfg.num_steps
        B = z.shape[0]
        tau = self.tau[1 : T + 1].expand(B, T, -1)
        zc = torch.cat([z, cond], dim=-1)[:, None].expand(B, T, -1)
        h = self.dec_in(torch.cat([zc, tau], dim=-1))
        return self.dec_out(self.dec_conv(h))
