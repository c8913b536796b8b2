"""Lab4D's 25-joint quadruped skeleton ("quad"), in the canonical frame.

The rest joints are Lab4D's (GL axes: +y up, head towards +z, left = +x,
normalised object units, row 0 a root offset added to every joint). They are
converted to the canonical frame, which shares GL's axes, by a uniform scale to
a real cat (about 0.45 m from nose to tail base) and a shift that puts the
lowest paw joint at paw height above y = 0 and the origin between the
shoulders and the hips.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

QUAD_NAMES: tuple[str, ...] = (
    "spine1", "spine2", "spine3", "spine4",
    "L_shoulder", "L_elbow", "L_wrist", "L_hand",
    "R_shoulder", "R_elbow", "R_wrist", "R_hand",
    "tail1", "tail2", "tail3", "tail4", "tail5",
    "L_hip", "L_knee", "L_ankle", "L_foot",
    "R_hip", "R_knee", "R_ankle", "R_foot",
)
# 0-based parents; -1 = hangs off the identity root (Lab4D parent 0).
QUAD_PARENTS: tuple[int, ...] = (
    -1, 0, 1, 2,
    2, 4, 5, 6,
    2, 8, 9, 10,
    -1, 12, 13, 14, 15,
    -1, 17, 18, 19,
    -1, 21, 22, 23,
)
QUAD_SYMMETRY: tuple[tuple[int, int], ...] = ((4, 8), (5, 9), (6, 10), (7, 11), (17, 21), (18, 22), (19, 23), (20, 24))
# Lower legs and paws: the bones whose skinned vertices form P_limb.
QUAD_LIMB_JOINTS: tuple[int, ...] = (5, 6, 7, 9, 10, 11, 18, 19, 20, 22, 23, 24)
QUAD_PAW_JOINTS: tuple[int, ...] = (7, 11, 20, 24)

LAB4D_REST_ROOT = np.array([0.0, 1.0e-02, 3.0e-02])
LAB4D_REST_JOINTS = np.array([
    [-9.3610e-05, 1.0187e-03, -2.1873e-02], [-5.4921e-05, 1.7428e-03, -9.3399e-03],
    [-8.7874e-05, 2.8378e-03, 4.7383e-03], [-6.6505e-05, 1.9184e-02, 1.9050e-02],
    [6.6107e-03, 8.1839e-03, 1.1086e-02], [9.1702e-03, -7.7618e-03, 1.0090e-02],
    [1.0476e-02, -2.7165e-02, 6.9399e-03], [1.1353e-02, -3.5803e-02, 1.1250e-02],
    [-6.9130e-03, 8.2406e-03, 1.1061e-02], [-9.5720e-03, -7.6817e-03, 1.0104e-02],
    [-1.0856e-02, -2.7090e-02, 7.0649e-03], [-1.1773e-02, -3.5696e-02, 1.1439e-02],
    [3.2358e-05, 6.6986e-03, -4.5738e-02], [9.5675e-05, 3.9485e-03, -5.4802e-02],
    [1.6878e-04, 3.1219e-03, -6.3845e-02], [2.2074e-04, 4.3004e-03, -7.3049e-02],
    [2.0674e-04, 6.3312e-03, -8.2086e-02], [7.4309e-03, -2.5624e-03, -3.3335e-02],
    [7.9435e-03, -1.7319e-02, -3.6508e-02], [8.1728e-03, -2.8493e-02, -3.9845e-02],
    [8.5748e-03, -3.3565e-02, -3.7078e-02], [-7.5478e-03, -2.5571e-03, -3.3397e-02],
    [-8.2738e-03, -1.7257e-02, -3.6706e-02], [-8.6677e-03, -2.8381e-02, -4.0128e-02],
    [-9.1048e-03, -3.3482e-02, -3.7373e-02],
])

CAT_BODY_LENGTH = 0.45  # metres, nose to tail base
#: Nose-to-tail-base lengths (metres) a cat asset may be built or rigged at: a kitten's tenth to a tiger.
BODY_LENGTH_RANGE = (0.05, 5.0)
PAW_HEIGHT = 0.012  # metres: paw joint above the ground in the rest pose
_SNOUT_FRACTION = 0.6  # nose = head joint + this fraction of the neck length, forward


@dataclass(frozen=True)
class Skeleton:
    """A joint hierarchy with rest positions (rest rotations are identity, as in Lab4D).

    Attributes:
        names: unique leaf names, one per joint.
        parents: int [J], parent index or -1 for joints hanging off the root.
        rest_positions: float64 [J, 3], joint positions in the skeleton's frame.
        symmetry: left/right joint pairs.
        limb_joints: joints whose bones are lower legs and paws.
        paw_joints: the four paw (end-effector) joints.
    """

    names: tuple[str, ...]
    parents: np.ndarray
    rest_positions: np.ndarray
    symmetry: tuple[tuple[int, int], ...] = ()
    limb_joints: tuple[int, ...] = ()
    paw_joints: tuple[int, ...] = ()
    extra: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        parents = np.asarray(self.parents, dtype=np.int64)
        rest = np.asarray(self.rest_positions, dtype=np.float64)
        object.__setattr__(self, "parents", parents)
        object.__setattr__(self, "rest_positions", rest)
        if rest.shape != (len(self.names), 3) or parents.shape != (len(self.names),):
            raise ValueError("skeleton: names, parents and rest_positions disagree in length")
        if any(p >= i for i, p in enumerate(parents)):
            raise ValueError("skeleton: every parent must come before its child")
        if len(set(self.names)) != len(self.names):
            raise ValueError("skeleton: joint leaf names must be unique")

    @property
    def num_joints(self) -> int:
        return len(self.names)

    @cached_property
    def joint_paths(self) -> list[str]:
        """USD joint tokens: path-like names, parents before children."""
        paths: list[str] = []
        for name, parent in zip(self.names, self.parents):
            paths.append(name if parent < 0 else f"{paths[parent]}/{name}")
        return paths

    def children(self, joint: int) -> list[int]:
        return [i for i, p in enumerate(self.parents) if p == joint]

    def local_rest_translations(self) -> np.ndarray:
        """Offsets [J, 3] of each joint from its parent (from the root for roots)."""
        parent_pos = np.where(self.parents[:, None] >= 0, self.rest_positions[np.maximum(self.parents, 0)], 0.0)
        return self.rest_positions - parent_pos

    def bone_lengths(self) -> np.ndarray:
        """Length [J] of each joint's link to its parent (0 for roots)."""
        lengths = np.linalg.norm(self.local_rest_translations(), axis=1)
        return np.where(self.parents >= 0, lengths, 0.0)

    def scaled(self, factor: float) -> "Skeleton":
        return replace(self, rest_positions=self.rest_positions * factor)

    def nose_position(self) -> np.ndarray:
        """Estimated nose tip [3]: the head joint pushed forward by part of the neck length."""
        head = self.rest_positions[self.names.index("spine4")]
        neck = head - self.rest_positions[self.names.index("spine3")]
        return head + np.array([0.0, 0.0, _SNOUT_FRACTION * np.linalg.norm(neck)])

    @property
    def body_length(self) -> float:
        """Nose to tail base (tail1) along +Z, in the skeleton's units."""
        return float(self.nose_position()[2] - self.rest_positions[self.names.index("tail1"), 2])

    @property
    def body_scale(self) -> float:
        """``body_length`` relative to the template cat's (:data:`CAT_BODY_LENGTH`): the factor by
        which every length tuned on the template (crouch, clearances, reach) scales for this body."""
        return self.body_length / CAT_BODY_LENGTH

    @property
    def is_quad(self) -> bool:
        return self.names == QUAD_NAMES and tuple(self.parents.tolist()) == QUAD_PARENTS


def lab4d_rest_joints() -> np.ndarray:
    """Lab4D's quad rest joints [25, 3] in its own GL object units (root offset applied)."""
    return LAB4D_REST_JOINTS + LAB4D_REST_ROOT


def quad_from_rest(rest_positions: np.ndarray) -> Skeleton:
    """A quad skeleton with the given rest joints [25, 3] (any units, canonical axes)."""
    return Skeleton(QUAD_NAMES, np.array(QUAD_PARENTS), rest_positions, QUAD_SYMMETRY, QUAD_LIMB_JOINTS, QUAD_PAW_JOINTS)


def canonicalise(rest_positions: np.ndarray, body_length: float = CAT_BODY_LENGTH, paw_height: float = PAW_HEIGHT) -> np.ndarray:
    """Scale quad rest joints [25, 3] (GL axes) to ``body_length`` metres and stand them on y = 0."""
    raw = quad_from_rest(rest_positions)
    joints = raw.rest_positions * (body_length / raw.body_length)
    paws = joints[list(QUAD_PAW_JOINTS)]
    shoulders_hips = joints[[4, 8, 17, 21]]
    offset = np.array([0.0, paw_height - paws[:, 1].min(), -shoulders_hips[:, 2].mean()])
    offset[0] = -joints[:, 0].mean()
    return joints + offset


def quad_skeleton(body_length: float = CAT_BODY_LENGTH) -> Skeleton:
    """The default cat skeleton: Lab4D's quad rest pose, canonical frame, metres.

    Example:
        >>> s = quad_skeleton()
        >>> s.num_joints, round(s.body_length, 3), s.joint_paths[3]
        (25, 0.45, 'spine1/spine2/spine3/spine4')
    """
    return quad_from_rest(canonicalise(lab4d_rest_joints(), body_length))
