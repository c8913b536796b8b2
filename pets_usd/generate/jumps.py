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

from pets_usd.core.geometry.rotations import turn_ways, yaw_of
from pets_usd.core.motion import JUMP_BEHAVIOURS
from pets_usd.generate.synth_clips import (EASE_FRAMES, builder_at, check_pose, eased_and_solved, fewest_paws_inside,
                                           ground_points, scene_surface, surface_under)

__all__ = ["EASE_FRAMES", "LANDING_SHIFT", "LANDING_TOLERANCE", "jump_clip", "landing_spot"]


#: How far from the planner's landing spot along the jump (metres x body scale, in steps of a tenth of
#: it, either way) a jump may land so that all four paws stand on the landing surface: the affordances'
#: landing spots lie on a surface's rim, and a cat landing there faces on, its hind paws (0.17 m behind
#: its origin) over the edge; a landing the planner moved along the route can leave the forepaws over
#: a small seat's far edge.
LANDING_SHIFT = 0.3
#: How far a paw's toes reach ahead of its ground point (metres x body scale): the template's paw
#: joints lie 1.6-2.5 cm ahead of their home ground points. A landing also keeps this much surface
#: behind each ground point: the model's first clip after a landing shifts the paws 1-2 cm, and a hind
#: paw landed on a seat's rim stepped off it (room 4, goal seed 1).
PAW_LENGTH = 0.03
#: A paw stands on the landing surface when the scene's surface under it is within this of its height
#: (metres x body scale).
LANDING_TOLERANCE = 0.03


def landing_spot(query, rig, take_off: np.ndarray, landing: np.ndarray, height: float) -> np.ndarray:
    """The ground origin (x, z) a jump from ``take_off`` (x, z) towards ``landing`` (x, z) lands on: of the
    spots along the jump's line within :data:`LANDING_SHIFT` of ``landing``, the nearest to it where the
    cat (``rig``: a :class:`~pets_usd.synth.behaviours.CatRig`) facing that way has all four home paws,
    with :data:`PAW_LENGTH` of surface ahead of and behind each, on the surface at ``height``, farther
    ones first on a tie (none: the one with the most paws on it, the nearest of those)."""
    from pets_usd.synth.gait import ground_to_world

    d = landing - take_off
    dist = float(np.linalg.norm(d))
    if dist < 1e-6:
        return landing.copy()
    fwd = d / dist
    yaw = np.array([np.arctan2(fwd[0], fwd[1])])
    s = rig.skeleton.body_scale
    steps = np.linspace(0.0, LANDING_SHIFT, 11) * s
    # each paw's home ground point, its toes a paw's length ahead, and as much surface behind it
    toe = np.array([0.0, PAW_LENGTH * s])
    feet = np.concatenate([rig.home, rig.home + toe, rig.home - toe])
    best, best_count = landing.copy(), -1
    for shift in [0.0] + [v for step in steps[1:] for v in (step, -step)]:
        spot = landing + shift * fwd
        paws = ground_to_world(spot[None], yaw, feet)[0]  # [12, 2]
        found = query.support_height(paws, np.full(len(paws), height + LANDING_TOLERANCE * s))
        count = int(np.sum((np.abs(found - height) <= LANDING_TOLERANCE * s).reshape(3, 4).all(0)))
        if count == 4:
            return spot
        if count > best_count:
            best, best_count = spot, count
    return best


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
            heights are the scene's surfaces under the paws and under ``landing``, and a turn to face
            the landing that puts a paw joint inside furniture goes the other way round where that
            puts fewer (the bedroom's bench beside its bed, session 18).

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
    if label not in JUMP_BEHAVIOURS:
        raise ValueError(f"jump_clip: label {label!r} is not one of {JUMP_BEHAVIOURS}")
    pose, articulation = check_pose("jump_clip", skeleton, pose, articulation)
    landing = np.asarray(landing, dtype=np.float64)
    if landing.shape != (3,):
        raise ValueError(f"jump_clip: expected landing [3], got {landing.shape}")
    feet = ground_points(skeleton, pose, articulation)
    h0, h1 = surface_under(query, skeleton, pose, feet), float(landing[1])
    if query is not None:
        found = query.support_height(landing[None, [0, 2]], np.array([landing[1] + 0.3 * skeleton.body_scale]))[0]
        h1 = float(found) if np.isfinite(found) else h1
    phase = rng.integers(2**62)
    rig, builder = builder_at(skeleton, pose, feet, h0, fps, np.random.default_rng(phase))
    land_xz = landing[[0, 2]] if query is None else landing_spot(query, rig, pose[[0, 2], 3], landing[[0, 2]], h1)
    face = land_xz - pose[[0, 2], 3]
    longer = turn_ways(np.arctan2(face[0], face[1]) - float(yaw_of(pose[:3, :3])))[1]

    def jumped(way):
        nonlocal rig, builder
        if way:  # the first builder plays the shorter way
            rig, builder = builder_at(skeleton, pose, feet, h0, fps, np.random.default_rng(phase), rig)
        builder.jump(land_xz, scene_surface("landing", h1), label, turn_dir=way)
        return eased_and_solved(skeleton, rig, builder.keys(), pose, articulation, feet)

    if query is None:
        return jumped(0)
    # a turn before the take-off that puts a paw inside furniture goes the other way round
    return fewest_paws_inside(query, skeleton, (jumped(way) for way in (0, int(np.sign(longer)))))[1:]
