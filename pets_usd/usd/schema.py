"""The project's codeless applied API schemas (see schemas/schema.usda)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pxr import Gf, Sdf, Usd

PROVENANCE_API = "PetsProvenanceAPI"
LIMB_API = "PetsLimbAPI"
BEHAVIOR_API = "PetsBehaviorAPI"

ATTR_TOOL_VERSION = "pets:provenance:toolVersion"
ATTR_MODEL_ID = "pets:provenance:modelId"
ATTR_SEED = "pets:provenance:seed"
ATTR_SOURCE = "pets:provenance:source"
ATTR_START_POSE = "pets:provenance:startPose"
ATTR_LIMB_JOINTS = "pets:limb:joints"
ATTR_PAW_JOINTS = "pets:limb:pawJoints"
ATTR_BEHAVIOR = "pets:behavior"


@dataclass(frozen=True)
class Provenance:
    """Where an authored prim came from.

    Attributes:
        model_id: checkpoint identifier, or ``"procedural"`` / ``"import"``.
        seed: random seed of the generation.
        source: the input (scene stage, export folder, file) as a string.
        start_pose: canonical start pose G_0 [4, 4] (column-vector convention).
    """

    model_id: str = ""
    seed: int = 0
    source: str = ""
    start_pose: np.ndarray = field(default_factory=lambda: np.eye(4))


def gf_matrix(m: np.ndarray) -> Gf.Matrix4d:
    """Column-vector numpy [4, 4] -> Gf.Matrix4d (USD's row-vector convention)."""
    return Gf.Matrix4d(np.asarray(m, dtype=np.float64).T.tolist())


def np_matrix(m: Gf.Matrix4d) -> np.ndarray:
    """Gf.Matrix4d -> column-vector numpy [4, 4]."""
    return np.array(m, dtype=np.float64).T


def apply_provenance(prim: Usd.Prim, provenance: Provenance) -> None:
    """Apply PetsProvenanceAPI to ``prim`` and author its attributes."""
    from pets_usd import __version__

    prim.ApplyAPI(PROVENANCE_API)
    prim.GetAttribute(ATTR_TOOL_VERSION).Set(f"pets-usd {__version__}")
    prim.GetAttribute(ATTR_MODEL_ID).Set(provenance.model_id)
    prim.GetAttribute(ATTR_SEED).Set(int(provenance.seed))
    prim.GetAttribute(ATTR_SOURCE).Set(provenance.source)
    prim.GetAttribute(ATTR_START_POSE).Set(gf_matrix(provenance.start_pose))


def read_provenance(prim: Usd.Prim) -> Provenance | None:
    """The provenance authored on ``prim``, or None when PetsProvenanceAPI is not applied."""
    if PROVENANCE_API not in prim.GetAppliedSchemas():
        return None
    return Provenance(
        model_id=prim.GetAttribute(ATTR_MODEL_ID).Get() or "",
        seed=int(prim.GetAttribute(ATTR_SEED).Get() or 0),
        source=prim.GetAttribute(ATTR_SOURCE).Get() or "",
        start_pose=np_matrix(prim.GetAttribute(ATTR_START_POSE).Get()),
    )


def apply_limb_joints(skel_prim: Usd.Prim, limb_joints: list[str], paw_joints: list[str]) -> None:
    """Apply PetsLimbAPI to a Skeleton prim, naming its limb and paw joints."""
    skel_prim.ApplyAPI(LIMB_API)
    skel_prim.GetAttribute(ATTR_LIMB_JOINTS).Set(limb_joints)
    skel_prim.GetAttribute(ATTR_PAW_JOINTS).Set(paw_joints)


def behavior_attr_path(prim_path: Sdf.Path) -> Sdf.Path:
    return prim_path.AppendProperty(ATTR_BEHAVIOR)


GOAL_API = "PetsGoalAPI"
ATTR_GOAL_ORDER = "pets:goal:order"
ATTR_GOAL_BEHAVIOR = "pets:goal:behavior"
ATTR_GOAL_WAIT = "pets:goal:wait"
ATTR_GOAL_SOURCE_PRIM = "pets:goal:sourcePrim"
ATTR_GOAL_IN_PLACE = "pets:goal:inPlace"
