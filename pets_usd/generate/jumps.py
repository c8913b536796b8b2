"""Jumps in generated motion: the synth's ballistic jump, played from the pet's pose to a landing spot.

The motion model walks, trots and rests, but it does not jump: over 14 sessions no checkpoint
landed more than 9 of 38 directed jumps on their top surface (3 cm), and the one that landed 9
glided in a third of its raw runs; the shipped one rises at most 0.3 m towards a 0.5-0.8 m top and
lands none. A flight is fixed by its take-off, its landing and gravity, so a clip the goal planner
labels ``jump_up`` or ``jump_down`` is played by :meth:`pets_usd.synth.behaviours.ClipBuilder.jump`,
the jump the training corpus was made with: turn to face the landing if needed, crouch, push, a
ballistic arc (g = 9.81), absorb, the legs solved so the stance paws stand on the take-off and
landing surfaces. Its first :data:`EASE_FRAMES` frames ease from the pose the model left (root,
spine, head, tail and the paws' ground points), so the seam does not pop.

Conventions: canonical frame (Y up, metres); poses [4, 4] canonical -> world; joint angles
[J, 3] axis-angle in the skeleton's joint order.
"""

from __future__ import annotations

import numpy as np

from pets_usd.core.easing import smoothstep
from pets_usd.core.geometry.rotations import axis_angle_to_matrix, matrix_to_axis_angle, yaw_matrix, yaw_of
from pets_usd.core.kinematics.legs import end_sole_offsets, leg_chains, solve_legs
from pets_usd.core.kinematics.skinning import joint_world_positions
from pets_usd.core.motion import JUMP_BEHAVIOURS

#: Frames over which a jump eases from the pose the model left (0.27 s at 30 fps, within the
#: jump's 0.35 s crouch, when the paws stay planted).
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


#: How far past the planner's landing spot (metres x body scale, in steps of a tenth of it) a jump may
#: land so that all four paws stand on the landing surface: the affordances' landing spots lie on a
#: surface's rim, and a cat landing there faces on, its hind paws (0.17 m behind its origin) over the edge.
LANDING_SHIFT = 0.3
#: A paw stands on the landing surface when the scene's surface under it is within this of its height
#: (metres x body scale).
LANDING_TOLERANCE = 0.03


def landing_spot(query, rig, take_off: np.ndarray, landing: np.ndarray, height: float) -> np.ndarray:
    """The ground origin (x, z) a jump from ``take_off`` (x, z) towards ``landing`` (x, z) lands on: the
    first spot from ``landing`` on along the jump's direction, up to :data:`LANDING_SHIFT`, where the
    cat (``rig``: a :class:`~pets_usd.synth.behaviours.CatRig`) facing that way has all four home paws
    on the surface at ``height`` (none: ``landing``)."""
    from pets_usd.synth.gait import ground_to_world

    d = landing - take_off
    dist = float(np.linalg.norm(d))
    if dist < 1e-6:
        return landing.copy()
    fwd = d / dist
    yaw = np.array([np.arctan2(fwd[0], fwd[1])])
    s = rig.skeleton.body_scale
    for shift in np.linspace(0.0, LANDING_SHIFT, 11) * s:
        spot = landing + shift * fwd
        paws = ground_to_world(spot[None], yaw, rig.home)[0]  # [4, 2]
        found = query.support_height(paws, np.full(4, height + LANDING_TOLERANCE * s))
        if np.all(np.abs(found - height) <= LANDING_TOLERANCE * s):
            return spot
    return landing.copy()


def jump_clip(skeleton, pose: np.ndarray, articulation: np.ndarray, landing: np.ndarray, label: str, fps: float,
              rng: np.random.Generator, query=None) -> tuple[np.ndarray, np.ndarray]:
    """A ballistic jump from ``pose`` to ``landing``: (root poses [F, 4, 4], joint angles [F, J, 3]).

    Frame 0 is the given pose (``pose`` [4, 4], ``articulation`` [J, 3]); the last frame stands
    on the landing surface, its ground origin at ``landing``'s (x, z).

    Args:
        skeleton: the skeleton whose angles the jump is solved for (the model's).
        pose: the root pose the jump starts from.
        articulation: the joint angles it starts from.
        landing: canonical [3] spot on the landing surface (its y is the surface height when no
            ``query`` finds one there).
        label: ``"jump_up"`` or ``"jump_down"``.
        fps: frame rate.
        rng: draws the tail's sway phase and the look-around of a turn.
        query: a :class:`~pets_usd.generate.scene_query.SceneQuery`: the take-off and landing
            heights are the scene's surfaces under the paws and under ``landing``.

    Raises:
        ValueError: a label that is not a jump, or shapes that do not match the skeleton.

    Example:
        >>> from pets_usd.core.species.template import default_cat
        >>> from pets_usd.generate.sampling import standing_start
        >>> sk = default_cat().skeleton
        >>> pose, a0 = standing_start(sk, np.eye(4))
        >>> root, so3 = jump_clip(sk, pose, a0, np.array([0.0, 0.5, 0.6]), "jump_up", 30.0, np.random.default_rng(0))
        >>> np.allclose(root[0], pose), bool(root[:, 1, 3].max() > 0.5), root[-1, [0, 2], 3].round(2).tolist()
        (True, True, [0.0, 0.6])
    """
    from pets_usd.synth.behaviours import CatRig, ClipBuilder, body_roots
    from pets_usd.synth.furniture import Surface

    if label not in JUMP_BEHAVIOURS:
        raise ValueError(f"jump_clip: label {label!r} is not one of {JUMP_BEHAVIOURS}")
    pose = np.asarray(pose, dtype=np.float64)
    articulation = np.asarray(articulation, dtype=np.float64)
    landing = np.asarray(landing, dtype=np.float64)
    if pose.shape != (4, 4) or articulation.shape != (skeleton.num_joints, 3) or landing.shape != (3,):
        raise ValueError(f"jump_clip: expected pose [4, 4], articulation [{skeleton.num_joints}, 3], landing [3]; "
                         f"got {pose.shape}, {articulation.shape}, {landing.shape}")
    feet = ground_points(skeleton, pose, articulation)
    h0, h1 = float(np.median(feet[:, 1])), float(landing[1])
    if query is not None:
        found = query.support_height(np.array([pose[[0, 2], 3], landing[[0, 2]]]),
                                     np.array([pose[1, 3], landing[1] + 0.3 * skeleton.body_scale]))
        h0 = float(found[0]) if np.isfinite(found[0]) else h0
        h1 = float(found[1]) if np.isfinite(found[1]) else h1

    def surface(name: str, height: float) -> Surface:
        return Surface(name, height, (-1e6, -1e6), (1e6, 1e6), "scene")

    yaw = float(yaw_of(pose[:3, :3]))
    rig = CatRig(skeleton)
    land_xz = landing[[0, 2]] if query is None else landing_spot(query, rig, pose[[0, 2], 3], landing[[0, 2]], h1)
    builder = ClipBuilder(rig, rng, surface("take-off", h0), pose[[0, 2], 3], yaw, fps)
    builder.state.feet = np.c_[feet[:, 0], np.full(4, h0), feet[:, 2]]
    builder.jump(land_xz, surface("landing", h1), label)
    keys = builder.keys()
    root = body_roots(keys)
    spine, ground = keys.spine.copy(), keys.feet.copy()
    # ease frames 0..EASE_FRAMES from the given pose: w = 0 at frame 0, 1 from EASE_FRAMES on
    n = min(EASE_FRAMES + 1, len(root))
    w = smoothstep(np.arange(n) / EASE_FRAMES)[:, None]
    turn = np.asarray(matrix_to_axis_angle(pose[:3, :3] @ root[0, :3, :3].T))
    root[:n, :3, :3] = np.asarray(axis_angle_to_matrix((1 - w) * turn[None])) @ root[:n, :3, :3]
    root[:n, :3, 3] += (1 - w) * (pose[:3, 3] - root[0, :3, 3])
    spine[:n] += (1 - w[:, :, None]) * (articulation[None] - spine[:1])
    ground[:n] += (1 - w[:, :, None]) * (feet[None] - ground[:1])
    so3 = solve_legs(skeleton, rig.legs, root, spine, ground, keys.paw_rot)
    # the solved legs bend in their own planes: their angles ease from the given ones too (both put
    # the end joints on the same ground points at frame 0)
    legs = [j for leg in rig.legs for j in (leg.upper, leg.middle, leg.end, leg.paw)]
    so3[:n, legs] = (1 - w[:, :, None]) * articulation[None, legs] + w[:, :, None] * so3[:n, legs]
    root[0], so3[0] = pose, articulation
    return root, so3
