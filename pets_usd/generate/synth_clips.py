"""Playing the synth's behaviours in generated motion, from the pose the motion model left.

:mod:`pets_usd.generate.jumps` and :mod:`pets_usd.generate.resting` build a segment with
:class:`pets_usd.synth.behaviours.ClipBuilder`, the builder the training corpus was made with, from
the pet's current pose; :func:`eased_and_solved` turns its keys into root poses and joint angles
whose first :data:`EASE_FRAMES` frames ease from that pose (root, spine, head, tail, the paws'
ground points and the leg angles), so the seam does not pop.

Conventions: canonical frame (Y up, metres); poses [4, 4] canonical -> world; joint angles
[J, 3] axis-angle in the skeleton's joint order.
"""

from __future__ import annotations

import numpy as np

from pets_usd.core.easing import smoothstep
from pets_usd.core.geometry.rotations import axis_angle_to_matrix, matrix_to_axis_angle, yaw_matrix, yaw_of
from pets_usd.core.kinematics.legs import end_sole_offsets, leg_chains, solve_legs
from pets_usd.core.kinematics.skinning import joint_world_positions

#: Frames over which a played segment eases from the pose the model left (0.27 s at 30 fps: within
#: a jump's 0.35 s crouch and a rest's 0.6-0.8 s settling, while the paws stay planted).
EASE_FRAMES = 8


def ground_points(skeleton, pose: np.ndarray, articulation: np.ndarray) -> np.ndarray:
    """World ground points [4, 3] of the legs (:func:`~pets_usd.core.kinematics.legs.leg_chains` order)
    of the pet posed by root ``pose`` [4, 4] and ``articulation`` [J, 3]: each end joint less its sole
    offset, the paw flat under the body's heading."""
    legs = leg_chains(skeleton)
    joints = np.asarray(joint_world_positions(skeleton, articulation[None].astype(np.float64), pose[None]))[0]
    heading = np.asarray(yaw_matrix(np.array(float(yaw_of(pose[:3, :3])))))
    ends = joints[[leg.end for leg in legs]]
    return ends - end_sole_offsets(skeleton, legs) @ heading.T


def surface_under(query, skeleton, pose: np.ndarray, feet: np.ndarray) -> float:
    """Height of the surface the pet posed at ``pose`` [4, 4] stands on, its paws' ground points at
    ``feet`` [4, 3]: the scene's surface under the root, searched from a tenth of a body above the
    paws (a root's origin lies below its surface by the crouch, so searched from the root it finds
    the floor under a seat); the paws' height without ``query`` or where none is found."""
    height = float(np.median(feet[:, 1]))
    if query is None:
        return height
    found = query.support_height(pose[None, [0, 2], 3], np.array([height + 0.1 * skeleton.body_scale]))[0]
    return float(found) if np.isfinite(found) else height


def frames_with_paw_inside(query, skeleton, root: np.ndarray, so3: np.ndarray) -> int:
    """Frames of a segment (root poses [F, 4, 4], joint angles [F, J, 3] of ``skeleton``) with a paw
    joint inside furniture (:func:`pets_usd.generate.evaluate_scene.paws_inside`, what the scene
    evaluation counts)."""
    from pets_usd.generate.evaluate_scene import paws_inside
    from pets_usd.model.locomotion import paw_positions

    return int(paws_inside(query, paw_positions(root, so3, skeleton)).any(1).sum())


def fewest_paws_inside(query, skeleton, segments) -> tuple[int, np.ndarray, np.ndarray] | None:
    """Of ``segments`` (an iterable of (root poses [F, 4, 4], joint angles [F, J, 3]) of ``skeleton``, the
    ways a played segment may go, in order of preference), the first that keeps every paw joint out
    of furniture, else the one with a paw inside in the fewest frames (:func:`frames_with_paw_inside`;
    ties: the earlier): (those frames, root, joint angles). A segment is built only while none before
    it was clear. None where there are none, or where the iterable gives None (a way that rules out
    all of them).
    """
    best = None
    for segment in segments:
        if segment is None:
            return None
        inside = frames_with_paw_inside(query, skeleton, *segment)
        if best is None or inside < best[0]:
            best = (inside, *segment)
        if inside == 0:
            break
    return best


def check_pose(name: str, skeleton, pose: np.ndarray, articulation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``pose`` [4, 4] and ``articulation`` [J, 3] as float64, or ValueError naming ``name``."""
    pose = np.asarray(pose, dtype=np.float64)
    articulation = np.asarray(articulation, dtype=np.float64)
    if pose.shape != (4, 4) or articulation.shape != (skeleton.num_joints, 3):
        raise ValueError(f"{name}: expected pose [4, 4] and articulation [{skeleton.num_joints}, 3]; "
                         f"got {pose.shape} and {articulation.shape}")
    return pose, articulation


def scene_surface(name: str, height: float):
    """An unbounded :class:`~pets_usd.synth.furniture.Surface` at ``height``: the builder's surface
    for a spot the scene query has found (its extent is the scene's business, not the builder's)."""
    from pets_usd.synth.furniture import Surface

    return Surface(name, height, (-1e6, -1e6), (1e6, 1e6), "scene")


def builder_at(skeleton, pose: np.ndarray, feet: np.ndarray, height: float, fps: float, rng: np.random.Generator,
               rig=None):
    """A :class:`~pets_usd.synth.behaviours.ClipBuilder` standing where ``pose`` stands, on a surface at
    ``height``, with its paws' ground points at ``feet`` [4, 3] (lifted onto the surface), and its rig
    (``rig``, a :class:`~pets_usd.synth.behaviours.CatRig` of ``skeleton``; None: one without a mesh)."""
    from pets_usd.synth.behaviours import CatRig, ClipBuilder

    rig = CatRig(skeleton) if rig is None else rig
    builder = ClipBuilder(rig, rng, scene_surface("under the pet", height), pose[[0, 2], 3], float(yaw_of(pose[:3, :3])), fps)
    builder.state.feet = np.c_[feet[:, 0], np.full(4, height), feet[:, 2]]
    return rig, builder


def eased_and_solved(skeleton, rig, keys, pose: np.ndarray, articulation: np.ndarray, feet: np.ndarray,
                     ease: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Root poses [F, 4, 4] and joint angles [F, J, 3] of a builder's ``keys``, frame 0 exactly ``pose``
    and ``articulation`` and the frames up to :data:`EASE_FRAMES` eased from them (``feet`` [4, 3]:
    the ground points of that pose, :func:`ground_points`). ``ease=False``: the keys as built (a
    segment that goes on from frames built the same way)."""
    from pets_usd.synth.behaviours import body_roots

    root = body_roots(keys)
    spine, ground = keys.spine.copy(), keys.feet.copy()
    n = min(EASE_FRAMES + 1, len(root)) if ease else 0
    w = smoothstep(np.arange(n) / EASE_FRAMES)[:, None]  # 0 at frame 0, 1 from EASE_FRAMES on
    if n:
        turn = np.asarray(matrix_to_axis_angle(pose[:3, :3] @ root[0, :3, :3].T))
        root[:n, :3, :3] = np.asarray(axis_angle_to_matrix((1 - w) * turn[None])) @ root[:n, :3, :3]
        root[:n, :3, 3] += (1 - w) * (pose[:3, 3] - root[0, :3, 3])
        spine[:n] += (1 - w[:, :, None]) * (articulation[None] - spine[:1])
        ground[:n] += (1 - w[:, :, None]) * (feet[None] - ground[:1])
    so3 = solve_legs(skeleton, rig.legs, root, spine, ground, keys.paw_rot)
    if n:
        # the solved legs bend in their own planes: their angles ease from the given ones too (both put
        # the end joints on the same ground points at frame 0)
        legs = [j for leg in rig.legs for j in (leg.upper, leg.middle, leg.end, leg.paw)]
        so3[:n, legs] = (1 - w[:, :, None]) * articulation[None, legs] + w[:, :, None] * so3[:n, legs]
    root[0], so3[0] = pose, articulation
    return root, so3
