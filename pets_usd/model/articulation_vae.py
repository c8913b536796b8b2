"""Articulation VAE (paper Sec. 3.2.1): generates A_1..A_T given the trajectory G_0..G_T and A_0.

(z_G0..z_GT) = MLP_G(G_0..G_T); mu, sigma = E_A((z_Gt), z_A, z_A0, tau); A_hat = D_A(z_A, z_A0, z_G, tau)

Choices where the paper is silent: each frame's trajectory input is [G_t, dG_t] as 6D rotation +
translation (Fourier embedded); the decoder predicts A_t - A_0 in units of the per-joint standard
deviation, so a generated clip starts continuously from the given A_0. With a history
(``ModelConfig.history_frames`` > 0) MLP_A also sees A_0 - A_{-1}, the articulation's velocity
into the clip, so a chained clip continues the previous one's step.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from pets_usd.model.config import ModelConfig
from pets_usd.model.embeddings import FourierEmbedding, TemporalConv, mlp, time_embedding


class ArticulationVAE(nn.Module):
    """Conditional VAE over the articulation A_1..A_T (normalised, [B, T, J*3]).

    Example:
        >>> cfg = ModelConfig(num_steps=8, num_joints=2, code_dim=8, channels=8, hidden=8, time_dim=8)
        >>> vae = ArticulationVAE(cfg)
        >>> zg = vae.trajectory_codes(torch.zeros(2, 9, 18))
        >>> za0 = vae.start_code(torch.zeros(2, 6))
        >>> mu, logvar = vae.encode(torch.zeros(2, 8, 6), zg, za0)
        >>> vae.decode(mu, zg, za0).shape
        torch.Size([2, 8, 6])
    """

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.cfg = cfg
        c, k, J3 = cfg.channels, cfg.code_dim, cfg.num_joints * 3
        self.fourier_traj = FourierEmbedding(18, cfg.fourier_octaves)
        self.mlp_g = mlp(self.fourier_traj.out_dim, cfg.hidden, c)  # MLP_G, per frame
        self.mlp_a0 = mlp(J3 * (2 if cfg.history_frames else 1), cfg.hidden, k)  # MLP_A
        self.register_buffer("tau", time_embedding(cfg.num_steps + 1, cfg.time_dim), persistent=False)
        self.mlp_at = mlp(J3, cfg.hidden, c)  # per-frame articulation features inside E_A
        self.enc_in = mlp(2 * c + cfg.time_dim, cfg.hidden, c)
        self.enc_conv = TemporalConv(c, blocks=2, downsample=3)
        self.enc_head = mlp(c + k, cfg.hidden, 2 * cfg.latent_articulation)
        self.dec_in = mlp(cfg.latent_articulation + k + c + cfg.time_dim, cfg.hidden, c)
        self.dec_conv = TemporalConv(c, blocks=3)
        self.dec_out = nn.Linear(c, J3)

    def start_code(self, a0: Tensor, a_prev: Tensor | None = None) -> Tensor:
        """z_A0 [B, K] from A_0 [B, J*3] and, with a history, A_{-1} [B, J*3] (default: A_0, at rest)."""
        if not self.cfg.history_frames:
            return self.mlp_a0(a0)
        return self.mlp_a0(torch.cat([a0, a0 - (a0 if a_prev is None else a_prev)], dim=-1))

    def trajectory_codes(self, traj: Tensor) -> Tensor:
        """traj [B, T+1, 18] (normalised [G_t 9D, dG_t 9D]) -> z_Gt [B, T+1, C]."""
        return self.mlp_g(self.fourier_traj(traj))

    def encode(self, a_norm: Tensor, z_g: Tensor, z_a0: Tensor) -> tuple[Tensor, Tensor]:
        """a_norm [B, T, J*3] (A_1..A_T), z_g [B, T+1, C], z_a0 [B, K] -> (mu, logvar) [B, Z]."""
        B, T = a_norm.shape[:2]
        tau = self.tau[1 : T + 1].expand(B, T, -1)
        h = self.enc_in(torch.cat([self.mlp_at(a_norm), z_g[:, 1:], tau], dim=-1))
        h = self.enc_conv(h).mean(dim=1)
        mu, logvar = self.enc_head(torch.cat([h, z_a0], dim=-1)).chunk(2, dim=-1)
        return mu, logvar.clamp(-12.0, 6.0)

    def decode(self, z: Tensor, z_g: Tensor, z_a0: Tensor) -> Tensor:
        """z [B, Z], z_g [B, T+1, C], z_a0 [B, K] -> normalised A_t - A_0 for t = 1..T [B, T, J*3]."""
        B = z.shape[0]
        T = z_g.shape[1] - 1
        tau = self.tau[1 : T + 1].expand(B, T, -1)
        zc = torch.cat([z, z_a0], dim=-1)[:, None].expand(B, T, -1)
        h = self.dec_in(torch.cat([zc, z_g[:, 1:], tau], dim=-1))
        return self.dec_out(self.dec_conv(h))
