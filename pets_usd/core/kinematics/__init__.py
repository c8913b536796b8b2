"""All kinematics in one place: forward kinematics, LBS/DQS skinning, leg IK.

The importers, the corpus, the dataset, the model's losses, the generator and the
renderer all call these functions; none re-implements them.
"""

from pets_usd.core.kinematics.skinning import (
    forward_kinematics,
    joint_world_positions,
    pose_points,
    skin_points,
    skinning_transforms,
)

__all__ = ["forward_kinematics", "joint_world_positions", "pose_points", "skin_points", "skinning_transforms"]
