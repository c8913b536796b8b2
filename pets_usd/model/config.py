"""Configuration of the motion model (Trajectory VAE + Articulation VAE).

Everything the paper (Sec. 3.2) leaves open is chosen here and recorded in the
checkpoint's JSON, so a checkpoint always says how it was built.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from typing import Any


# value of each key for configs saved before the key existed (see ModelConfig.from_saved)
LEGACY_VALUES: dict[str, Any] = {
    "cdd_unit_m": 1.0,
    "cdd_prior_weight": 0.0,
    "body_units": False,
    "history_frames": 0,
    "use_goal": False,
    "goal_dropout": 0.0,
    "goal_heading": False,
    "conditional_prior": False,
    "articulation_decoded_fraction": 0.0,
    "bg_near_share": 0.0,
    "paw_weight": 0.0,
    "skate_weight": 0.0,
    "start_height_noise_m": 0.0,
    "heading_weight": 0.0,
    "goal_end_weight": 0.0,
    "tilt_weight": 0.0,
    "prior_temperature": 1.0,
}


@dataclass
class ModelConfig:
    """Sizes, representations and loss weights of :class:`pets_usd.model.MotionModel`.

    Paper values: ``kl_trajectory`` 1e-2, ``kl_articulation`` 1e-4, ``cdd_weight`` 0.1,
    ``time_dim`` 128. Everything else is this project's choice.

    Example:
        >>> cfg = ModelConfig(num_steps=16, use_cdd=False)
        >>> ModelConfig.from_dict(cfg.to_dict()) == cfg
        True
    """

    # clip shape
    num_steps: int = 64  # T: clips have T+1 frames G_0..G_T
    num_joints: int = 25  # J (quad skeleton)
    fps: float = 30.0
    num_bg_points: int = 2048  # N_bg (the network works with any N; this is what the data gives)
    num_limb_points: int = 256  # N_limb
    # representations (choices where the paper is silent)
    root_rotation: str = "rot6d"  # dG_t = 6D rotation (first two columns) + translation (9 numbers)
    joint_rotation: str = "axis_angle_delta"  # A_t = A_0 + std * decoder output (axis-angle, radians)
    # widths
    time_dim: int = 128  # tau_t, sinusoidal (the paper's T x 128 time embeddings)
    fourier_octaves: int = 4  # Fourier features x, sin(2^k pi x), cos(2^k pi x), k < octaves
    pointnet_widths: tuple[int, ...] = (32, 64, 128)
    code_dim: int = 128  # width of every condition code (z_bg, z_limb, z_G0, z_fg, z_A0)
    channels: int = 96  # ConvNet channels over time
    hidden: int = 192  # MLP hidden width
    latent_trajectory: int = 32  # dim of z_G
    latent_articulation: int = 32  # dim of z_A
    # losses (paper weights)
    kl_trajectory: float = 1e-2
    kl_articulation: float = 1e-4
    cdd_weight: float = 0.1
    # L_CDD is measured in this unit before its weight. The paper does not state its units; in
    # metres the term is ~100x weaker than the path L1 and changed nothing measurable.
    cdd_unit_m: float = 0.01
    # Weight of L_CDD applied to one trajectory decoded from a prior draw z ~ N(0, I) per clip (same
    # formula, same ground-truth Chamfer per frame); 0 turns it off. Evaluation and generation
    # sample the prior; the posterior reconstruction alone leaves the prior's paths free to float.
    cdd_prior_weight: float = 0.1
    path_weight: float = 1.0  # L1 on accumulated root translations (metres / path_scale_m)
    path_scale_m: float = 0.1
    # L1 on the accumulated root heading (radians / heading_scale_rad): a heading error of d on a
    # clip that travels ~1 m costs ~0.5 m x d in the path term; 0.2 rad gives a turn on the spot
    # (no travel, no path cost) the same weight
    heading_weight: float = 1.0
    heading_scale_rad: float = 0.2
    # the same for the body's tilt (pitch and roll of the root, pets_usd.model.losses.tilt_error, in
    # heading_scale_rad): the step-wise L1 alone leaves a sit's 0.3 rad nose-up pitch unreconstructed
    # (shipped checkpoint, session 7: posterior end pitch 0.00 on 10 of 12 training windows that sit).
    # Off: with 1.0 (session 7, 4000 steps) a sit pitches 0.20 rad, but chained shots stopped turning
    # to their waypoints (goals reached 29 % / 36 %, shipped 60 % / 46 %); with 0.2 no sit pitch (0.01 rad)
    # and 40 % (a retraining without the term: 48 %). Session 11, 1.0 at seeds 0 and 1: a sit asked
    # from standing pitches 0.20 rad (shipped 0.03), still under goal_metrics' 0.25; goals with the
    # behaviour 13 / 21 % (procedural), 12 / 8 % (bedroom), the shipped recipe 29 / 21 % and 14 / 6 %
    tilt_weight: float = 0.0
    # which windows the tilt term counts: "all", "rests" (windows with a sit, lie or groom frame) or
    # "rest_frames" (only those frames). Session 14, 1.0 on "rests" fine-tuning the shipped
    # checkpoint 2000 steps: held-out sits from standing end pitched 0.15-0.18 rad (shipped 0.00) and
    # directed sits end sitting 4-6 of 8 / 6-7 of 12 (shipped 0), but the bedroom's raw glide rises to
    # 0.10-0.17 of runs (issue 13's bar 0.05; samples/checkpoint_card.md)
    tilt_scope: str = "all"
    # L1 on the root's height (/ path_scale_m) in windows with a sit, lie or groom frame: the path
    # term's height is one coordinate of three, averaged over every frame, and it left a lie's
    # lowering unreconstructed (posterior 0.012 of the data's 0.041 m, session 14). At 2 (session 14)
    # the held-out lies' prior lowering went from 0.012 to 0.022 m: still no directed lie
    rest_height_weight: float = 0.0
    # sampling only (generation and evaluation; training's prior draws stay at 1): the learnt
    # prior's standard deviation is multiplied by this. At 1 the samples are far narrower than the
    # data: on held-out windows the ground truth lies 13.7 cm from the samples on average (mean
    # ADE), the samples 4.3 cm from each other (APD; a calibrated generator has the two equal),
    # although the prior itself matches the posteriors (E[((mu_q - mu_p)^2 + s_q^2) / s_p^2] = 1.00).
    # 1.75 is the smallest of the grid {1, 1.5, 1.75, 2} with APD >= 6.8 cm (issue 13):
    # APD 7.9, floating 6.97 cm (6.91 at 1), whole shots and goals as at 1; at 2 the bedroom's raw
    # planted share fell 0.78 -> 0.71 (samples/checkpoint_card.md)
    prior_temperature: float = 1.75
    # L1 between where a prior draw (the sampling path, z ~ p(z | c)) ends and the goal it was
    # given, position / path_scale_m + heading / heading_scale_rad, in clips whose goal is kept
    # (the posterior reconstruction alone never trains the draws generation uses to arrive). Off
    # in the shipped checkpoint. Measured in session 6 (same corpus, 4000 steps, with jump_repeat
    # 4): weight 1.0 raised goals reached from 56 % / 42 % to 69 % / 44 % (procedural / bedroom) and
    # jump_up landings from 0 + 1 to 6 + 6 of 19 + 19, but the raw whole shots stopped stepping
    # (planted while moving 0.76 -> 0.31 / 0.74 -> 0.41, stride within the law 91 % -> 36 %);
    # weight 0.1 kept neither the goals (44 % / 48 %, 1 + 1 landings) nor the gait (planted 0.55 / 0.44)
    goal_end_weight: float = 0.0
    # which windows the goal_end term counts: "all", or "jumps" (only windows with a jump frame:
    # the prior draws of walking windows already end near their goals, and pulling them there cost
    # the gait in session 6). Session 7, with tilt_weight 1.0, cut at 2250 steps: 4 of 19 jump_ups
    # landed within 3 cm (shipped: 0)
    goal_end_scope: str = "all"
    cdd_limb_points: int = 32  # limb points used by L_CDD (strided subset, for CPU speed)
    cdd_bg_points: int = 512  # background points used by L_CDD (strided subset, for CPU speed)
    cdd_frame_stride: int = 4  # frames used by L_CDD: t = 0, s, 2s, ..., T
    # motion that goes somewhere (issue 13/14 choices; the paper is silent on all of them)
    # lengths in units of the pet's body scale (body length / 0.45 m): any cat size, one model
    body_units: bool = True
    # root poses before the clip given as a condition, so chained clips continue their motion
    history_frames: int = 8
    # the goal (where the clip ends, start frame, and the behaviour there) is a condition;
    # training uses the clip's own end (hindsight goal), masked out in a goal_dropout share of clips
    use_goal: bool = True
    goal_dropout: float = 0.25
    # the heading wanted at the goal (the window end's yaw in the start frame, as sin/cos) joins
    # the goal: a window that turns in place ends where it started, so position alone cannot say
    # which way to turn (issue 14)
    goal_heading: bool = True
    num_behaviours: int = 16  # size of the behaviour-label embedding (>= len(pets_usd.core.motion.BEHAVIOURS))
    # a learned conditional prior p(z_G | c) instead of N(0, I): samples follow the condition
    # (a fixed prior mapped onto a low-motion mode, issue 13)
    conditional_prior: bool = True
    # share of training clips whose articulation is conditioned on the decoded trajectory
    # (posterior reconstruction, no gradient) instead of the ground truth: the articulation
    # learns to step on the trajectories it will be given at sampling time
    articulation_decoded_fraction: float = 0.5
    # share of P_bg drawn within 0.6 m (x body scale) of the start, where the paws touch (0 = the
    # paper's uniform sampling of the 3 m crop); see pets_usd.data.conditions.sample_background
    bg_near_share: float = 0.5
    # paws of the articulation through the skeleton's FK (needs "rest" in the batch): L1 on paw
    # positions relative to the root (in path_scale_m), and the sliding of paws that stand in the
    # ground truth (world displacement per frame, in cm). Joint-angle L1 alone lets stance paws
    # slide: measured duty factor 0.11 on ground-truth trajectories against the data's 0.54.
    paw_weight: float = 1.0
    skate_weight: float = 1.0
    stance_speed_m_s: float = 0.1  # a ground-truth paw slower than this (body units) stands
    # chained clips start where the last one ended, so a sampled clip may start off its surface;
    # in training each window can start (with its history) this far off (s.d., metres x body
    # scale) and ease back onto the ground truth over start_height_ramp_frames
    # (pets_usd.data.augment.start_height_offset). Off by default: a checkpoint trained with 0.02
    # (and 44 more jump-up clips) did worse on whole shots than the shipped one (held-out rooms,
    # cleaned: stance within 3 cm 0.89 vs 0.94, paw inside furniture 9.6 % vs 6.4 %; see README)
    start_height_noise_m: float = 0.0
    start_height_ramp_frames: int = 16
    # ablation switches (paper Table 1)
    use_cdd: bool = True  # False: "w/o floating loss"
    use_dfg: bool = True  # False: "w/o D_fg" (D_fg enters neither encoder nor decoder)

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["pointnet_widths"] = list(self.pointnet_widths)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "ModelConfig":
        """Build from a dict; raises ``ValueError`` naming unknown keys."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"unknown model config keys: {', '.join(unknown)}")
        d = dict(d)
        if "pointnet_widths" in d:
            d["pointnet_widths"] = tuple(int(x) for x in d["pointnet_widths"])
        cfg = cls(**d)
        cfg.check()
        return cfg

    @classmethod
    def from_saved(cls, d: dict[str, Any]) -> "ModelConfig":
        """Build from the complete config a checkpoint or run state recorded.

        Keys added after a config was saved take the value that reproduces how it was trained,
        not today's default: a run saved before ``cdd_unit_m`` existed measured L_CDD in metres
        and had no prior term.
        """
        d = dict(d)
        for key, value in LEGACY_VALUES.items():
            d.setdefault(key, value)
        return cls.from_dict(d)

    def check(self) -> None:
        """Raise ``ValueError`` on an inconsistent configuration."""
        if self.root_rotation != "rot6d":
            raise ValueError(f"root_rotation must be 'rot6d', got {self.root_rotation!r}")
        if self.joint_rotation != "axis_angle_delta":
            raise ValueError(f"joint_rotation must be 'axis_angle_delta', got {self.joint_rotation!r}")
        if self.num_steps < 4:
            raise ValueError("num_steps must be >= 4")
        for name in ("time_dim", "code_dim", "channels", "hidden", "latent_trajectory", "latent_articulation"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be positive")
        if self.cdd_unit_m <= 0:
            raise ValueError("cdd_unit_m must be positive")
        if self.heading_scale_rad <= 0 or self.heading_weight < 0 or self.tilt_weight < 0:
            raise ValueError("heading_scale_rad must be positive, heading_weight and tilt_weight >= 0")
        if not 0.0 < self.prior_temperature <= 4.0:
            raise ValueError(f"prior_temperature must be in (0, 4], got {self.prior_temperature}")
        if self.rest_height_weight < 0:
            raise ValueError("rest_height_weight must be >= 0")
        if self.tilt_scope not in ("all", "rests", "rest_frames"):
            raise ValueError(f"tilt_scope must be 'all', 'rests' or 'rest_frames', got {self.tilt_scope!r}")
        if self.goal_end_scope not in ("all", "jumps"):
            raise ValueError(f"goal_end_scope must be 'all' or 'jumps', got {self.goal_end_scope!r}")
        if self.cdd_prior_weight < 0 or self.goal_end_weight < 0:
            raise ValueError("cdd_prior_weight and goal_end_weight must be >= 0")
        if self.time_dim % 2:
            raise ValueError("time_dim must be even")
        if self.history_frames < 0:
            raise ValueError("history_frames must be >= 0")
        if self.start_height_noise_m < 0 or self.start_height_ramp_frames < 1:
            raise ValueError("start_height_noise_m must be >= 0 and start_height_ramp_frames >= 1")
        for name in ("goal_dropout", "articulation_decoded_fraction", "bg_near_share"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1]")
        from pets_usd.core.motion import BEHAVIOURS

        if self.num_behaviours < len(BEHAVIOURS):
            raise ValueError(f"num_behaviours must be >= {len(BEHAVIOURS)} (the behaviour labels)")

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, sort_keys=True)
