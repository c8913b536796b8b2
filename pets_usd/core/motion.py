"""Motion: root poses G_t and joint articulations A_t at a frame rate (M_t = (G_t, A_t))."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

BEHAVIOURS: tuple[str, ...] = ("idle", "walk", "trot", "turn", "sit", "lie", "groom", "jump_up", "jump_down",
                               "gallop", "stalk")  # new labels are appended, so earlier ids keep their meaning
JUMP_BEHAVIOURS: tuple[str, ...] = ("jump_up", "jump_down")
REST_BEHAVIOURS: tuple[str, ...] = ("sit", "lie", "groom")  # the body settles onto its surface


@dataclass
class Motion:
    """A motion of an articulated template in the canonical frame.

    Attributes:
        fps: frames per second.
        root: float64 [T, 4, 4] rigid poses from the template's canonical frame to the world (Y-up, metres).
        so3: float64 [T, J, 3] per-joint axis-angle rotations relative to rest, local to the parent.
        labels: optional per-frame behaviour labels (strings from :data:`BEHAVIOURS` or any token).
    """

    fps: float
    root: np.ndarray
    so3: np.ndarray
    labels: list[str] | None = None

    def __post_init__(self) -> None:
        self.root = np.asarray(self.root, dtype=np.float64)
        self.so3 = np.asarray(self.so3, dtype=np.float64)
        if self.root.ndim != 3 or self.root.shape[1:] != (4, 4):
            raise ValueError(f"motion: root must be [T, 4, 4], got {self.root.shape}")
        if self.so3.ndim != 3 or self.so3.shape[2] != 3 or len(self.so3) != len(self.root):
            raise ValueError(f"motion: so3 must be [T, J, 3] with T = {len(self.root)}, got {self.so3.shape}")
        if self.labels is not None:
            self.labels = list(self.labels)
            if len(self.labels) != len(self.root):
                raise ValueError("motion: one label per frame is needed")
        if not (np.isfinite(self.root).all() and np.isfinite(self.so3).all()):
            raise ValueError("motion: non-finite values")
        if not self.fps > 0:
            raise ValueError("motion: fps must be positive")

    @property
    def num_frames(self) -> int:
        return len(self.root)

    @property
    def num_joints(self) -> int:
        return self.so3.shape[1]

    @property
    def duration(self) -> float:
        return self.num_frames / self.fps

    @property
    def root_translation(self) -> np.ndarray:
        """World root positions [T, 3]."""
        return self.root[:, :3, 3]

    def joint_positions(self, skeleton) -> np.ndarray:
        """World joint positions [T, J, 3]."""
        from pets_usd.core.kinematics.skinning import joint_world_positions

        return joint_world_positions(skeleton, self.so3, self.root)

    def jump_mask(self) -> np.ndarray:
        """bool [T]: frames labelled as jumps."""
        if self.labels is None:
            return np.zeros(self.num_frames, dtype=bool)
        return np.isin(np.array(self.labels), JUMP_BEHAVIOURS)

    def slice(self, start: int, stop: int) -> "Motion":
        labels = None if self.labels is None else self.labels[start:stop]
        return Motion(self.fps, self.root[start:stop], self.so3[start:stop], labels)

    def concat(self, other: "Motion", drop_first: bool = True) -> "Motion":
        """Append ``other`` (whose first frame repeats this motion's last when ``drop_first``)."""
        if other.num_joints != self.num_joints or other.fps != self.fps:
            raise ValueError("motion: cannot concatenate motions of different joints or fps")
        o = other.slice(1, other.num_frames) if drop_first else other
        labels = None
        if self.labels is not None or o.labels is not None:
            labels = (self.labels or ["idle"] * self.num_frames) + (o.labels or ["idle"] * o.num_frames)
        return Motion(self.fps, np.concatenate([self.root, o.root]), np.concatenate([self.so3, o.so3]), labels)

    @classmethod
    def rest(cls, num_frames: int, num_joints: int, fps: float = 30.0, root: np.ndarray | None = None) -> "Motion":
        """A motion holding the rest pose at ``root`` (identity by default)."""
        r = np.eye(4) if root is None else np.asarray(root, dtype=np.float64)
        return cls(fps, np.repeat(r[None], num_frames, 0), np.zeros((num_frames, num_joints, 3)))


def resample(motion: Motion, fps: float) -> Motion:
    """The motion at another frame rate: root translation lerped, rotations slerped, labels held."""
    from pets_usd.core.geometry.rotations import (
        matrix_to_quaternion,
        quaternion_to_axis_angle,
        quaternion_to_matrix,
        axis_angle_to_quaternion,
    )

    if fps == motion.fps:
        return motion
    n = max(int(round((motion.num_frames - 1) * fps / motion.fps)) + 1, 1)
    src = np.arange(n) * motion.fps / fps
    i0 = np.clip(np.floor(src).astype(int), 0, motion.num_frames - 1)
    i1 = np.minimum(i0 + 1, motion.num_frames - 1)
    w = (src - i0)[:, None]

    def slerp(q0: np.ndarray, q1: np.ndarray, t: np.ndarray) -> np.ndarray:
        dot = (q0 * q1).sum(-1, keepdims=True)
        q1 = np.where(dot < 0, -q1, q1)
        dot = np.abs(dot).clip(-1, 1)
        theta = np.arccos(dot)
        s = np.sin(theta)
        small = s < 1e-6
        a = np.where(small, 1 - t, np.sin((1 - t) * theta) / np.where(small, 1, s))
        b = np.where(small, t, np.sin(t * theta) / np.where(small, 1, s))
        return a * q0 + b * q1

    rq = matrix_to_quaternion(motion.root[:, :3, :3])
    root = np.repeat(np.eye(4)[None], n, 0)
    root[:, :3, :3] = quaternion_to_matrix(slerp(rq[i0], rq[i1], w))
    root[:, :3, 3] = (1 - w) * motion.root[i0, :3, 3] + w * motion.root[i1, :3, 3]
    jq = axis_angle_to_quaternion(motion.so3)
    so3 = quaternion_to_axis_angle(slerp(jq[i0], jq[i1], w[:, None]))
    labels = None if motion.labels is None else [motion.labels[i] for i in np.rint(src).astype(int).clip(0, motion.num_frames - 1)]
    return Motion(fps, root, so3, labels)
