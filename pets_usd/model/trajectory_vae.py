"""Trajectory VAE (paper Sec. 3.2.1): generates the root steps dG_1..dG_T from the start pose
and the scene.

mu, sigma = E_G(z_dG, z_G0, z_limb, z_bg, D_fg, tau);  dG_hat = D_G(z_G, z_G0, z_limb, z_bg, z_fg, tau)

Choice where the paper is silent: D_fg (through a small MLP, code z_fg) enters the decoder as
well as the encoder, otherwise a sampled trajectory could not depend on it.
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
        self.cond_dim = k * (4 if cfg.use_dfg else 3)
        c = cfg.channels
        # encoder E_G: per-step MLP_dG on Fourier(dG_t) + tau_t, ConvNet over time, MLP head
        self.mlp_dg = mlp(self.fourier_pose.out_dim + cfg.time_dim, cfg.hidden, c)
        self.enc_conv = TemporalConv(c, blocks=2, downsample=3)
        self.enc_head = mlp(c + self.cond_dim, cfg.hidden, 2 * cfg.latent_trajectory)
        # decoder D_G: per-step input [z_G, conditions, tau_t], ConvNet over time, linear out
        self.dec_in = mlp(cfg.latent_trajectory + self.cond_dim + cfg.time_dim, cfg.hidden, c)
        self.dec_conv = TemporalConv(c, blocks=3)
        self.dec_out = nn.Linear(c, 9)

    def conditions(self, p_bg: Tensor, p_limb: Tensor, d_fg: Tensor, g0_9d: Tensor) -> Tensor:
        """Condition code c_G [B, cond_dim] from p_bg [B, N_bg, 3], p_limb [B, N_limb, 3],
        d_fg [B, 1] (metres) and G_0 as 6D + translation [B, 9]."""
        codes = [self.pointnet_bg(p_bg), self.pointnet_limb(p_limb), self.mlp_g0(self.fourier_pose(g0_9d))]
        if self.mlp_fg is not None:
            codes.append(self.mlp_fg(self.fourier_dfg(d_fg)))
        return torch.cat(codes, dim=-1)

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
