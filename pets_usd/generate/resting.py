"""Sits and lies in generated motion: the synth's, played from the pet's pose where it was directed to rest.

The motion model does not lie down: the shipped rest expert lowers the body 2-3.4 cm of the
synth's 8.5 cm (lying reads from half of it), raw or cleaned, and even its posterior reconstructs
1.3-2.2 cm of the 4.1 cm its held-out lie windows drop (session 15). Its sits pitch the body up in
45 of 63 goals reached with a sit (session 16, three goal seeds). A rest is a posture the surface
fixes, so a clip the goal planner labels ``lie`` or ``sit`` is played by
:meth:`pets_usd.synth.behaviours.ClipBuilder.lie` or :meth:`~pets_usd.synth.behaviours.ClipBuilder.sit`,
the rests the training corpus was made with: for a lie the body lowered
:data:`~pets_usd.core.kinematics.legs.LIE_LOWERING` onto the surface under the pet over
:data:`~pets_usd.synth.behaviours.LIE_DOWN_S`, the legs folded by the same leg solve; for a sit the
rear lowered and the body pitched up by the rig's sit pitch over
:data:`~pets_usd.synth.behaviours.SIT_DOWN_S`, the paws where they stood; when the planner moves on,
the pet gets up (:data:`~pets_usd.synth.behaviours.LIE_UP_S`,
:data:`~pets_usd.synth.behaviours.SIT_UP_S`) before the model takes over again.

A rest spans chained clips: a :class:`RestEpisode` remembers the pose it started from and how many
frames have been played, and each clip's frames are cut from the same rest built again one clip
longer, so consecutive clips join exactly.

Conventions: canonical frame (Y up, metres); poses [4, 4] canonical -> world; joint angles
[J, 3] axis-angle in the skeleton's joint order.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from pets_usd.generate.synth_clips import builder_at, check_pose, eased_and_solved, ground_points, surface_under

__all__ = ["PLAYED_RESTS", "RestEpisode", "rest_frames", "rest_rig"]

#: The rests the synth plays.
PLAYED_RESTS = ("lie", "sit")


@dataclass(frozen=True)
class RestEpisode:
    """A rest being played.

    Attributes:
        behaviour: ``"lie"`` or ``"sit"`` (:data:`PLAYED_RESTS`).
        pose: root pose [4, 4] it started from (the model's last frame).
        articulation: joint angles [J, 3] it started from.
        seed: seeds the builder (the tail's sway phase), the same for every clip of the rest.
        played: frames played so far after the first (0: the pet is about to settle).
    """

    behaviour: str
    pose: np.ndarray
    articulation: np.ndarray
    seed: int
    played: int = 0

    def __post_init__(self):
        if self.behaviour not in PLAYED_RESTS:
            raise ValueError(f"RestEpisode: behaviour {self.behaviour!r} is not one of {PLAYED_RESTS}")

    def after(self, frames: int) -> "RestEpisode":
        return replace(self, played=self.played + int(frames))


def rest_frames(skeleton, episode: RestEpisode, count: int, fps: float, query=None,
                get_up: bool = False, rig=None) -> tuple[np.ndarray, np.ndarray]:
    """The next frames of a rest: (root poses [F + 1, 4, 4], joint angles [F + 1, J, 3]), frame 0 the
    last frame played (the episode's start pose when none has been).

    Args:
        skeleton: the skeleton whose angles are solved (the model's).
        episode: the rest so far.
        count: frames to add while resting (F = ``count``); ignored with ``get_up``.
        fps: frame rate.
        query: a :class:`~pets_usd.generate.scene_query.SceneQuery`: the pet rests on the scene's
            surface under it (None: at its paws' height).
        get_up: the frames that stand the pet up from where the rest has got to (F: the get-up's).
        rig: the :class:`~pets_usd.synth.behaviours.CatRig` of ``skeleton`` whose sit pitch the pet sits
            with (:func:`rest_rig`; None: a rig without a mesh, which pitches a sit 0.42 rad).

    Example:
        >>> from pets_usd.core.species.template import default_cat
        >>> from pets_usd.generate.sampling import standing_start
        >>> sk = default_cat().skeleton
        >>> pose, a0 = standing_start(sk, np.eye(4))
        >>> lie = RestEpisode("lie", pose, a0, seed=0)
        >>> root, so3 = rest_frames(sk, lie, 48, 30.0)
        >>> np.allclose(root[0], pose), len(root), round(float(pose[1, 3] - root[-1, 1, 3]), 3)
        (True, 49, 0.085)
        >>> up, _ = rest_frames(sk, lie.after(48), 0, 30.0, get_up=True)
        >>> np.allclose(up[0], root[-1]), np.allclose(up[-1, :3, 3], pose[:3, 3], atol=1e-6)
        (True, True)
    """
    from pets_usd.synth.behaviours import LIE_DOWN_S, SIT_DOWN_S

    pose, articulation = check_pose("rest_frames", skeleton, episode.pose, episode.articulation)
    feet = ground_points(skeleton, pose, articulation)
    height = surface_under(query, skeleton, pose, feet)
    rig, builder = builder_at(skeleton, pose, feet, height, fps, np.random.default_rng(episode.seed), rig)
    down = max(2, int(round((LIE_DOWN_S if episode.behaviour == "lie" else SIT_DOWN_S) * fps)))
    start = episode.played
    # the hold ends past this clip while resting; at the frame reached when getting up
    hold = max(2, start + 1 - down) if get_up else max(2, start + int(count))
    (builder.lie if episode.behaviour == "lie" else builder.sit)(hold / fps)
    root, so3 = eased_and_solved(skeleton, rig, builder.keys(), pose, articulation, feet)
    stop = len(root) if get_up else start + int(count) + 1
    return root[start:stop], so3[start:stop]


def rest_rig(skeleton, template):
    """The :class:`~pets_usd.synth.behaviours.CatRig` that solves rests on ``skeleton`` (the model's legs)
    for the pet ``template``: it sits with the pitch that rests the pet's own mesh on the surface, as
    the corpus's sits rest the template's (:meth:`~pets_usd.synth.behaviours.CatRig.sit_pitch`).

    Example:
        >>> from pets_usd.core.species.template import default_cat
        >>> cat = default_cat()
        >>> round(rest_rig(cat.skeleton, cat).sit_pitch(), 3)
        0.287
    """
    from pets_usd.synth.behaviours import CatRig

    if skeleton is template.skeleton:  # the pitch is found when a sit first needs it
        return CatRig(skeleton, template)
    return CatRig(skeleton, known_sit_pitch=CatRig(template.skeleton, template).sit_pitch())
