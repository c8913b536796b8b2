"""Metrics of world-space motions against the scene they were generated in.

Used by ``pets-usd demo``'s summary and the generator's quality tests; the model-level metrics
(Recon, Diversity, Floating on dataset clips, ...) live in :mod:`pets_usd.model.metrics`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pets_usd.generate.contact import STANCE_SPEED_MPS, horizontal_speeds
from pets_usd.core.motion import Motion
from pets_usd.generate.scene_query import SceneQuery
from pets_usd.core.species.template import CatTemplate
from pets_usd.usd.scene import SceneMesh



@dataclass(frozen=True)
class ContactReport:
    """Paw soles against the support surfaces beneath them, over stance frames.

    Attributes:
        stance_fraction: share of (frame, paw) pairs that are stance.
        mean_cm, p90_cm, max_cm: |sole height - support height| over stance pairs, centimetres.
        within_2cm: share of stance pairs within 2 cm.
    """

    stance_fraction: float
    mean_cm: float
    p90_cm: float
    max_cm: float
    within_2cm: float


def paw_contact(motion: Motion, template: CatTemplate, query: SceneQuery) -> ContactReport:
    """Distance of stance paws' soles to the support surface below them (jump frames never stance:
    a paw in flight moves faster than :data:`STANCE_SPEED_MPS`; labelled jump frames are excluded too)."""
    joints = motion.joint_positions(template.skeleton)  # [T, J, 3]
    paws = joints[:, list(template.skeleton.paw_joints)]  # [T, 4, 3]
    stance = horizontal_speeds(paws, motion.fps) < STANCE_SPEED_MPS
    stance &= ~motion.jump_mask()[:, None]
    if not stance.any():
        return ContactReport(0.0, float("nan"), float("nan"), float("nan"), float("nan"))
    pts = paws[stance]
    # a paw joint stands at its rest height above its sole (the rest mesh's paws touch y = 0)
    rest_height = template.skeleton.rest_positions[list(template.skeleton.paw_joints), 1]
    sole = pts[:, 1] - np.broadcast_to(rest_height, stance.shape)[stance]
    support = query.support_height(pts[:, [0, 2]], pts[:, 1] + 0.1)
    err = np.abs(np.where(np.isfinite(support), sole - support, np.inf)) * 100
    finite = np.where(np.isfinite(err), err, 1e3)
    return ContactReport(float(stance.mean()), float(finite.mean()), float(np.percentile(finite, 90)),
                         float(finite.max()), float((finite < 2.0).mean()))


def motion_floating_error(motion: Motion, template: CatTemplate, scene: SceneMesh, rng: np.random.Generator,
                          jump_excluded: bool = True, num_points: int = 20000) -> float:
    """The paper's floating error of a world-space motion: mean_t Chamfer(G_t P_limb, P_bg), metres."""
    import torch

    from pets_usd.data.conditions import limb_points, sample_surface
    from pets_usd.model.metrics import floating_error

    p_bg = sample_surface(scene.points, scene.faces, num_points, rng)
    g = torch.from_numpy(motion.root[None]).float()
    mask = torch.from_numpy(~motion.jump_mask()) if jump_excluded else None
    return floating_error(g, torch.from_numpy(limb_points(template, 256)).float(), torch.from_numpy(p_bg).float(), mask)
