"""Generate pet motions on any USD stage and author them as animation layers.

The Python API a studio tool embeds (the ``pets-usd generate`` command is a thin
layer over :func:`generate`):

    >>> from pets_usd.generate.sampling import GenerateConfig, generate
    >>> result = generate("room.usda", "cat.usda", "shot.usda",  # doctest: +SKIP
    ...                   GenerateConfig(samples=3, seconds=6, seed=1), auto_start=True)
    >>> sorted(result.animations)                                # doctest: +SKIP
    ['sample_0', 'sample_1', 'sample_2']
"""

from __future__ import annotations

import functools
import hashlib
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pets_usd.core.config import ApproachSource, JumpSource, LieSource, SitSource, TurnSource, check_choice
from pets_usd.core.errors import ConfigError, InputError, PetsError
from pets_usd.core.io import check_writable, rollback_on_error
from pets_usd.core.motion import BEHAVIOURS, JUMP_BEHAVIOURS, REST_BEHAVIOURS, Motion, resample
from pets_usd.generate.goals import WanderConfig
from pets_usd.usd.stage import StageFrame


@dataclass(frozen=True)
class GenerateConfig:
    """What to generate.

    Attributes:
        samples: number of motions (variants of the shot's ``motion`` variantSet).
        seconds: length of each motion; clips of the model's T steps are chained to reach it.
        seed: random seed; the same seed, inputs and checkpoint give byte-identical layers.
        checkpoint: checkpoint folder or ``.safetensors`` file; None = the shipped default.
        time: time code at which the scene's transforms are read (None = earliest).
        use_cache: reuse the cached scene geometry of an unchanged stage.
        contact_cleanup: after each clip, move the root vertically so planted paws rest on the
            support surface, move a body and paws that went into furniture out of it, and keep the best of
            :data:`SCENE_CANDIDATES` latent draws (see :mod:`pets_usd.generate.contact`); False = the
            raw model output, one draw per clip (on a pet whose legs are not the template's,
            retargeted onto its legs).
        asset_paths: how the shot writes its references: ``"auto"`` (relative under the shot's
            folder, absolute elsewhere), ``"relative"`` or ``"absolute"``
            (:func:`pets_usd.usd.shot.shot_asset_path`).
        clip_stride: model frames each chained clip adds (:func:`chain_stride`; None: 3/4 of T).
        widest_start: an automatic start is the first of :data:`AUTO_START_SPOTS` valid spots from
            which the pet can walk over the most ground (:func:`_widest_start`); False: the first
            valid spot drawn, which in a scanned room can be a sliver of floor behind a wall.
        wandering: how a pet with no direction picks its goals and how long it rests at each.
        seam_easing: each chained clip's first root steps ease from the steps the clip before it
            had planned for the same frames (:func:`~pets_usd.model.motion_model.ease_from_steps`);
            False: each clip's own steps from the seam on (the seams jump). A measurement switch:
            which a checkpoint steps better with is its own (the checkpoint card, session 13).
        jumps: who plays the planner's jumps: ``"ballistic"`` (the synth's jump, take-off to
            landing: :mod:`pets_usd.generate.jumps`; the model does not land jumps) or ``"model"``
            (the model's own clips, as they come).
        rest_expert: the checkpoint's rest expert (:func:`pets_usd.model.checkpoint.load_rest_expert`),
            where it has one, plays the clips the pet spends in a groom it was directed to, and the
            sits and lies that :attr:`sits` and :attr:`lies` leave to the model; False: the model plays
            them too.
        lies: who plays the clips the pet spends lying: ``"loaf"`` (the synth's lie, the body lowered
            onto the surface: :mod:`pets_usd.generate.resting`; the model does not lie down) or
            ``"model"`` (the model's own clips, the rest expert's where it is on).
        sits: who plays the clips the pet spends sitting: ``"synth"`` (the synth's sit, the rear
            lowered and the body pitched up where the paws stand: :mod:`pets_usd.generate.resting`) or
            ``"model"`` (the model's own clips, the rest expert's where it is on).
        turns: who turns a standing pet whose next goal lies behind it: ``"synth"`` (the synth's turn
            in place, then the model walks on: :mod:`pets_usd.generate.turning`; the model turns slowly
            and then stands) or ``"model"`` (the model's own clips).
        approaches: who walks a standing pet the last short way (up to the corpus's shortest walk,
            :func:`~pets_usd.generate.approaching.approach_reach`) to a spot on its surface:
            ``"synth"`` (the synth's short walk: :mod:`pets_usd.generate.approaching`; the model,
            trained on walks of 1 m and more, does not make a shorter one) or ``"model"`` (the
            model's own clips).
    """

    samples: int = 3
    seconds: float = 6.0
    seed: int = 0
    checkpoint: str | None = None
    time: float | None = None
    use_cache: bool = True
    contact_cleanup: bool = True
    asset_paths: str = "auto"
    clip_stride: int | None = None
    widest_start: bool = True
    wandering: WanderConfig = WanderConfig()
    seam_easing: bool = True
    jumps: JumpSource = "ballistic"
    rest_expert: bool = True
    lies: LieSource = "loaf"
    sits: SitSource = "synth"
    turns: TurnSource = "synth"
    approaches: ApproachSource = "synth"

    def __post_init__(self):
        check_choice("jumps", self.jumps, JumpSource)
        check_choice("lies", self.lies, LieSource)
        check_choice("sits", self.sits, SitSource)
        check_choice("turns", self.turns, TurnSource)
        check_choice("approaches", self.approaches, ApproachSource)


@dataclass
class GenerateResult:
    """What :func:`generate` wrote and measured."""

    shot: Path
    animations: dict[str, Path]
    motions: dict[str, Motion]
    start: np.ndarray  # canonical start pose [4, 4]
    timings: dict[str, float] = field(default_factory=dict)
    scene_from_cache: bool = False
    plan: object = None  # pets_usd.generate.goals.ShotPlan: affordances, resolved goals, the planner's log
    seams: dict[str, np.ndarray] = field(default_factory=dict)  # per animation: seconds where its chained segments join


#: Share of a decoded clip kept before the next clip starts. The decoder's last frames step worse
#: than the rest: chaining whole 64-step clips of the session-3 checkpoint gave 45 % planted paws
#: while moving (6 x 10 s, procedural room, no goals), keeping 48 steps 89 % and 32 steps 96 %;
#: with the wandering planner's goals 87 % and 88 %. 48 costs 1.33x the model calls, 32 twice.
CHAIN_KEEP = 0.75


def chain_stride(model_cfg, stride: int | None = None) -> int:
    """Model frames each chained clip adds: ``stride``, else ``CHAIN_KEEP`` of the model's T (1..T).

    Example:
        >>> from pets_usd.model.config import ModelConfig
        >>> chain_stride(ModelConfig(num_steps=64)), chain_stride(ModelConfig(num_steps=64), 64)
        (48, 64)
    """
    steps = int(model_cfg.num_steps)
    keep = int(round(CHAIN_KEEP * steps)) if stride is None else int(stride)
    if not 1 <= keep <= steps:
        raise PetsError(f"clip stride {keep}: expected 1..{steps} model frames")
    return keep


#: Goals nearer than this (metres x body scale, horizontally) keep the current heading; farther
#: ones are faced: twice the distance within which a goal counts as reached (0.15 m).
FACE_GOAL_BEYOND = 0.3


def goal_yaw(pose: np.ndarray, goal: np.ndarray, body_scale: float = 1.0) -> float:
    """The heading wanted at ``goal`` [3] from root ``pose`` [4, 4] (canonical frame): the bearing of
    the goal, or the current heading when the goal is within :data:`FACE_GOAL_BEYOND`.

    A cat that walks to a spot ends facing the way it went, which is what the training windows'
    end headings show.

    Example:
        >>> round(goal_yaw(np.eye(4), np.array([1.0, 0.0, 0.0])), 4), goal_yaw(np.eye(4), np.array([0.1, 0.0, 0.0]))
        (1.5708, 0.0)
    """
    from pets_usd.core.geometry.rotations import yaw_of

    d = np.asarray(goal, dtype=np.float64) - pose[:3, 3]
    if np.hypot(d[0], d[2]) <= FACE_GOAL_BEYOND * body_scale:
        return float(yaw_of(pose[:3, :3]))
    return float(np.arctan2(d[0], d[2]))


def model_id(model, rest_model=None) -> str:
    """A short identifier of a checkpoint: the digest of its weights file (and its rest expert's, as
    ``<model>+rests:<expert>``, when one is given)."""
    info = getattr(model, "checkpoint_info", {}) or {}
    path = getattr(model, "checkpoint_path", None)
    if path and os.path.exists(path):
        own = "sha256:" + hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
    else:
        own = str(info.get("id", "untrained"))
    return own if rest_model is None else f"{own}+rests:{model_id(rest_model)}"


def load_generator_model(checkpoint: str | None):
    """The motion model: ``checkpoint`` or the shipped default."""
    from pets_usd.model.checkpoint import DEFAULT_CHECKPOINT, checkpoint_paths, load_model

    path = Path(checkpoint) if checkpoint else DEFAULT_CHECKPOINT
    if not checkpoint_paths(path)[0].exists():
        raise InputError(path, "checkpoint not found")
    model = load_model(path)
    model.checkpoint_path = str(checkpoint_paths(path)[0])
    return model


def load_generator_rest_expert(checkpoint: str | None, model):
    """The rest expert of ``checkpoint`` (or of the shipped default) that goes with its loaded
    ``model``, or None (a checkpoint given as a file, or a folder without one)."""
    from pets_usd.model.checkpoint import DEFAULT_CHECKPOINT, REST_EXPERT, load_rest_expert

    path = Path(checkpoint) if checkpoint else DEFAULT_CHECKPOINT
    expert = load_rest_expert(path, model) if path.is_dir() else None
    if expert is not None:
        expert.checkpoint_path = str(path / REST_EXPERT / "model.safetensors")
    return expert


def parse_start(text: str) -> tuple[np.ndarray, float]:
    """``"X,Y,Z[,YAW]"`` (stage units, yaw in degrees about the up axis) -> (position [3], yaw radians)."""
    try:
        parts = [float(v) for v in text.split(",")]
    except ValueError:
        raise ConfigError("start", repr(text), "X,Y,Z[,YAW] numbers") from None
    if len(parts) not in (3, 4) or not np.isfinite(parts).all():
        raise ConfigError("start", repr(text), "X,Y,Z[,YAW] numbers")
    return np.array(parts[:3]), np.radians(parts[3]) if len(parts) == 4 else 0.0


def start_pose_from_stage(position: np.ndarray, yaw: float, frame: StageFrame) -> np.ndarray:
    """Canonical start pose [4, 4] from a stage-space position and a heading about the stage's up axis."""
    from pets_usd.core.geometry.rotations import yaw_matrix

    p = (frame.stage_to_canonical() @ np.append(position, 1.0))[:3]
    pose = np.eye(4)
    pose[:3, :3] = yaw_matrix(np.asarray(yaw))
    pose[:3, 3] = p
    return pose


def _format_stage_point(p_canonical: np.ndarray, frame: StageFrame) -> str:
    p = (frame.canonical_to_stage() @ np.append(p_canonical, 1.0))[:3]
    return ",".join(f"{v:.3g}" for v in p)


# Torch threads the sampler runs with. Its model calls are small (one clip of one sample), so
# intra-op threads buy little on an idle machine and cost most on a busy one: OpenMP workers wait
# for cores other processes hold (1M-triangle benchmark, 2 cores at load 6: model 0.27 s with one
# thread, 3.6-12 s with two). One thread is also what scripts/make_samples.py writes samples/ with.
_MODEL_THREADS = 1


def _single_threaded_inference(fn):
    """``fn`` run in ``torch.inference_mode`` with :data:`_MODEL_THREADS` torch threads (the
    caller's count restored after)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        import torch

        before = torch.get_num_threads()
        torch.set_num_threads(_MODEL_THREADS)
        try:
            with torch.inference_mode():
                return fn(*args, **kwargs)
        finally:
            torch.set_num_threads(before)

    return wrapper


def _float64_copy(model):
    """A float64 copy of ``model`` (its float32 weights exactly) for sampling.

    In float32 the model's sums round differently on different CPUs (SIMD widths, BLAS kernels),
    and chaining clips grows a last-bit difference into a different motion (samples/ made on
    two CPU kinds differed by 0.17 rad in a joint); in float64 the difference stays far below
    what a layer's float32 joint rotations keep.
    """
    import copy

    return copy.deepcopy(model).double()


@_single_threaded_inference
def sample_motions(model, scene, template, start: np.ndarray, num_frames: int, samples: int, seed: int,
                   progress: bool = False, timings: dict | None = None, query=None, goals=None,
                   stride: int | None = None, ease_seams: bool = True, candidates: int | None = None,
                   jumps: str = "ballistic", rest_model=None, lies: str = "loaf", sits: str = "synth",
                   turns: str = "synth", approaches: str = "synth", seams: list | None = None) -> list[Motion]:
    """Chain model clips from ``start`` until each of ``samples`` motions has ``num_frames`` frames.

    Each clip after the first is conditioned on the motion so far (the model's root history and
    the articulation's last step, where the checkpoint uses them), so seams do not stop and start.
    Only the first ``stride`` steps of each decoded clip are kept (:func:`chain_stride`).

    Args:
        model: a :class:`pets_usd.model.MotionModel`.
        scene: the scene (:class:`pets_usd.usd.scene.SceneMesh`, canonical frame).
        template: the pet (:class:`pets_usd.core.species.template.CatTemplate`).
        start: canonical start pose [4, 4] on a support surface.
        num_frames, samples, seed: frames per motion, how many motions, the seed.
        progress: a progress bar (callers pass True only on a terminal).
        timings: accumulates seconds spent in ``"sampling"`` (scene conditions) and ``"model"``.
        query: a :class:`pets_usd.generate.scene_query.SceneQuery`; turns on the ground-contact
            clean-up of each clip before the next one starts from its last frame.
        goals: ``goals(sample, clip, pose) -> None | goal | (goal, behaviour id[, heading[, stop]])``:
            the canonical world position [3] the clip starting at root ``pose`` [4, 4] should reach
            (and the behaviour id of :data:`pets_usd.core.motion.BEHAVIOURS` wanted there; the heading
            to arrive with, radians, which an approach walks its last stretch along, None: the way it
            goes; whether the pet stops there, default True, False: a waypoint it walks on past, which
            ``approaches`` does not stop it at); None = no goal. A model clip is asked for the goal's
            bearing (:func:`goal_yaw`).
        stride: model frames each clip adds before the next one starts from its last kept frame
            (:func:`chain_stride`; None: the default share of the model's T).
        ease_seams: each clip's first root steps ease from the steps the clip before it had
            decoded for the same frames (:func:`pets_usd.model.motion_model.ease_from_steps`).
        candidates: latent draws per clip when ``query`` is given; the one whose kept motion (on
            the pet's legs, after the clean-up) has a paw inside furniture in the fewest frames is
            chained (:func:`_fewest_paws_inside`). None: :data:`SCENE_CANDIDATES` with a ``query``, 1
            without (the raw model output).
        jumps: who plays a clip whose goal is labelled ``jump_up`` or ``jump_down``:
            ``"ballistic"``, the synth's jump from the pose so far to the goal
            (:func:`pets_usd.generate.jumps.jump_clip`, as many frames as the jump takes), or
            ``"model"``, a model clip like any other (:attr:`GenerateConfig.jumps`).
        rest_model: a model that plays, instead of ``model``, the clips whose goal is labelled
            ``sit``, ``lie`` or ``groom`` (the planner labels a clip so only once the pet has arrived
            where it rests): a checkpoint's rest expert (:attr:`GenerateConfig.rest_expert`).
        lies: who plays a clip whose goal is labelled ``lie``: ``"loaf"``, the synth's lie from the
            pose so far (:func:`pets_usd.generate.resting.rest_frames`, the pet getting up first when
            the planner moves on), or ``"model"``, a model clip (the rest expert's, if given)
            (:attr:`GenerateConfig.lies`).
        sits: who plays a clip whose goal is labelled ``sit``: ``"synth"``, the synth's sit, as a
            loaf lie is played, or ``"model"`` (:attr:`GenerateConfig.sits`).
        turns: who turns a standing pet whose goal (a walk's or a trot's) lies more than
            :data:`~pets_usd.generate.turning.TURN_IN_PLACE` off its heading: ``"synth"``, the synth's
            turn in place (:func:`~pets_usd.generate.turning.turn_clip`) before the clip, or
            ``"model"``, the clip itself (:attr:`GenerateConfig.turns`).
        approaches: who walks a standing pet whose goal (one it stops at, other than a jump's) lies within
            :func:`~pets_usd.generate.approaching.approach_reach` on its surface: ``"synth"``, the
            synth's short walk there (:func:`~pets_usd.generate.approaching.approach_clip`) instead
            of a model clip, or ``"model"``, a model clip (:attr:`GenerateConfig.approaches`).
        seams: a list that gets, per motion, the frames [S] where its segments join (the first
            frame of each model clip or played jump or rest after the first is the last frame of the one
            before; jumps and rests vary in length, so these are not multiples of ``stride``).

    The model's joint angles are the template cat's (at the pet's body scale); a pet whose legs are
    not the template's has them retargeted onto its own legs before any clean-up
    (:func:`pets_usd.core.kinematics.retarget.retarget_legs`), the model starting from the
    template's stance.
    """
    from pets_usd.core.kinematics.retarget import needs_retarget, source_skeleton

    timings = {} if timings is None else timings
    timings.setdefault("sampling", 0.0)
    timings.setdefault("model", 0.0)
    import torch

    from pets_usd.data.conditions import ConditionConfig, build_conditions, from_body_units
    from pets_usd.generate.approaching import approach_clip, approach_to
    from pets_usd.generate.jumps import jump_clip
    from pets_usd.generate.resting import rest_frames, rest_rig
    from pets_usd.generate.turning import turn_clip, turn_to_set_off
    from pets_usd.model.motion_model import relative_steps

    model = _float64_copy(model)
    rest_model = None if rest_model is None else _float64_copy(rest_model)
    cfg = model.cfg
    keep = chain_stride(cfg, stride)
    check_choice("jumps", jumps, JumpSource)
    check_choice("lies", lies, LieSource)
    check_choice("sits", sits, SitSource)
    check_choice("turns", turns, TurnSource)
    check_choice("approaches", approaches, ApproachSource)
    played_rests = {"lie"} if lies == "loaf" else set()
    played_rests |= {"sit"} if sits == "synth" else set()
    cond_cfg = ConditionConfig(n_bg=cfg.num_bg_points, n_limb=cfg.num_limb_points, body_units=cfg.body_units,
                               history_frames=cfg.history_frames, near_share=cfg.bg_near_share)
    keys = ["p_bg", "p_limb", "d_fg", "g0"] + (["hist"] if cfg.history_frames else []) + (["goal", "goal_mask"] if cfg.use_goal else [])
    keys += ["goal_heading"] if cfg.use_goal and cfg.goal_heading else []
    # a pet whose legs are not the template's gets the generated paw motion on its own legs
    source = source_skeleton(template.skeleton) if needs_retarget(template.skeleton) else None
    draws = max(1, int(candidates if candidates is not None else (SCENE_CANDIDATES if query is not None else 1)))
    model_skeleton = template.skeleton if source is None else source
    rig = rest_rig(model_skeleton, template) if "sit" in played_rests else None  # the rests' sit pitch
    motions = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=samples * (num_frames - 1), desc="generating", unit="frame")
    for s in range(samples):
        rng = np.random.default_rng([seed, s])
        gen = torch.Generator().manual_seed(int(rng.integers(2**62)))
        pose, a0 = standing_start(template.skeleton, start)
        roots, arts = [pose[None]], [a0[None]]
        if source is not None:  # the model starts from the template's stance, the pet from its own
            a0 = standing_start(source, start)[1]
        a_prev = a0
        prefix = None
        frames, c = 1, -1
        rest = None  # the rest being played (a RestEpisode), if any
        joins = []

        def chained(world: np.ndarray, art: np.ndarray) -> None:
            nonlocal pose, frames
            if frames > 1:
                joins.append(frames - 1)
            roots.append(world[1:])
            arts.append(art[1:])
            pose = _orthonormal(world[-1])
            if bar:
                bar.update(max(0, min(len(world) - 1, num_frames - frames)))
            frames += len(world) - 1

        def played(world: np.ndarray, model_art: np.ndarray) -> None:
            """Chain a segment played by the synth (a jump, a rest), solved on the model's legs."""
            nonlocal a0, a_prev, prefix
            art = model_art if source is None else _kept_clip(template.skeleton, source, None, cfg.fps, world, model_art)[1]
            a0, a_prev, prefix = model_art[-1], model_art[-2], None
            chained(world, art)

        while frames < num_frames:
            c += 1
            t0 = time.perf_counter()
            goal = goals(s, c, pose) if goals is not None else None
            goal, label, heading, stop = (goal + (None, True)[len(goal) - 2:]) if isinstance(goal, tuple) else (goal, 0, None, True)
            wanted = BEHAVIOURS[label] if goal is not None else None
            if rest is not None and wanted != rest.behaviour:  # get up, then this clip goes on from there
                played(*rest_frames(model_skeleton, rest, 0, cfg.fps, query, get_up=True, rig=rig))
                rest = None
            rest_clip = None
            if wanted in played_rests and rest is None:
                # None: not at its spot yet, or a paw of the settled body would be in furniture
                rest, rest_clip = _rest_here(model_skeleton, wanted, pose, a0, goal, rng, cfg.fps, query, keep, rig)
            step = None
            if approaches == "synth" and stop and rest is None and wanted not in JUMP_BEHAVIOURS and \
                    approach_to(np.concatenate(roots), goal, cfg.fps, template.skeleton.body_scale):
                step = approach_clip(model_skeleton, pose, a0, goal, cfg.fps, np.random.default_rng(rng.integers(2**62)),
                                     query, heading=heading)
            if jumps == "ballistic" and wanted in JUMP_BEHAVIOURS:
                played(*jump_clip(model_skeleton, pose, a0, np.asarray(goal, float), wanted, cfg.fps,
                                  np.random.default_rng(rng.integers(2**62)), query))
                timings["sampling"] += time.perf_counter() - t0
            elif step is not None:  # the last short way to its spot: the synth walks it
                played(*step)
                timings["sampling"] += time.perf_counter() - t0
            elif rest is not None:
                played(*(rest_clip or rest_frames(model_skeleton, rest, keep, cfg.fps, query, rig=rig)))
                rest = rest.after(keep)
                timings["sampling"] += time.perf_counter() - t0
            else:
                heading = (turn_to_set_off(np.concatenate(roots), goal, cfg.fps, template.skeleton.body_scale)
                           if turns == "synth" and wanted in SET_OFF_BEHAVIOURS else None)
                turn = None if heading is None else turn_clip(model_skeleton, pose, a0, heading, cfg.fps,
                                                              np.random.default_rng(rng.integers(2**62)), query)
                if turn is not None:  # a standing pet turns in place first; the clip walks on from there
                    played(*turn)
                past = np.concatenate(roots)[:-1][-max(cfg.history_frames, 1):]
                # the model is asked for the goal's bearing, as its training windows end (not for an arrival
                # heading: towards a jump's take-off that did no better, bedroom seed 0)
                yaw = None if goal is None else goal_yaw(pose, goal, template.skeleton.body_scale)
                cond = build_conditions(scene, pose, template, cond_cfg, rng, past=past, goal=goal, goal_label=label,
                                        goal_yaw=yaw)
                t1 = time.perf_counter()
                inputs = {k: torch.from_numpy(np.asarray(cond[k], dtype=np.float64)) for k in keys}
                inputs["a0"] = torch.from_numpy(a0)
                if cfg.history_frames:
                    inputs["a_prev"] = torch.from_numpy(a_prev)
                if cfg.use_goal:
                    inputs["goal_label"] = torch.tensor(cond["goal_label"])
                resting = rest_model is not None and wanted in REST_BEHAVIOURS
                g, a = (rest_model if resting else model).sample(inputs, draws, gen,
                                                                 prefix_steps=prefix if ease_seams else None)
                timings["sampling"] += t1 - t0
                timings["model"] += time.perf_counter() - t1
                decoded = cond["start_frame"] @ from_body_units(g.numpy(), cond["body_scale"])  # [K, T+1, 4, 4] world
                worlds = [np.stack([_orthonormal(m) for m in dk[: keep + 1]]) for dk in decoded]
                kept = functools.partial(_kept_clip, template.skeleton, source, query, cfg.fps)
                if draws == 1:
                    pick, (world, art, _) = 0, kept(worlds[0], a[0, : keep + 1].numpy())
                else:
                    # where each draw's whole clip ends, against the goal it was given
                    miss = (None if goal is None
                            else np.linalg.norm(decoded[:, -1, :3, 3] - np.asarray(goal, float), axis=1))
                    pick, (world, art) = _fewest_paws_inside(worlds, a[:, : keep + 1].numpy(), model_skeleton,
                                                             template.skeleton, query, kept, miss,
                                                             may_drop=wanted == "jump_down")
                g, a = g[pick : pick + 1], a[pick : pick + 1]
                prefix = relative_steps(g[:, keep:])[0]  # what this clip planned past the seam
                g, a = g[:, : keep + 1], a[:, : keep + 1]
                arrived = _arrival_frame(world, goal, template.skeleton.body_scale) if wanted in played_rests else None
                if arrived is not None:  # the clip ends where the pet reaches its rest's spot: the rest starts there
                    world, art, a, prefix = world[: arrived + 1], art[: arrived + 1], a[:, : arrived + 1], None
                a0, a_prev = a[0, -1].numpy(), a[0, -2].numpy()
                chained(world, art)
        root = np.concatenate(roots)[:num_frames]
        so3 = np.concatenate(arts)[:num_frames]
        if seams is not None:
            seams.append(np.array([j for j in joins if j < num_frames - 1], dtype=int))
        motions.append(Motion(cfg.fps, np.stack([_orthonormal(m) for m in root]), so3))
    if bar:
        bar.close()
    return motions


#: Goal labels of the clips that walk to their goal: a standing pet turns in place first where it
#: lies behind (:attr:`GenerateConfig.turns`).
SET_OFF_BEHAVIOURS = ("walk", "trot", "gallop", "stalk")
#: How far (metres x body scale) a chained clip's root may end below where it started before the clip
#: counts as walking off its surface: twice the affordances' walkable step.
FALL_DROP = 0.12
#: Latent draws per chained clip when the scene is checked (the clean-up is on): the raw model's
#: paws go inside furniture in about a quarter of frames (eval-scene, session 5), so of 4 draws
#: one usually keeps clear; 4 draws cost 4 rows of one batched model call.
SCENE_CANDIDATES = 4


def _kept_clip(skeleton, source, query, fps: float, world: np.ndarray, art: np.ndarray):
    """What a decoded clip (root poses [F, 4, 4], the model's joint angles [F, J, 3]) becomes on the pet:
    (root poses, joint angles, which paws [F, 4] are inside furniture or None when not tested),
    retargeted onto its legs (``source`` not None) and, with a ``query``, through the contact clean-up
    (:func:`~pets_usd.generate.contact.ground_root_heights`, :func:`~pets_usd.generate.contact.clear_body`,
    :func:`~pets_usd.generate.contact.plant_paws`, :func:`~pets_usd.generate.contact.clear_paws`)."""
    from pets_usd.core.kinematics.retarget import retarget_legs
    from pets_usd.generate.contact import clear_body, clear_paws, ground_root_heights, plant_paws

    if source is not None:
        art = retarget_legs(skeleton, world, art, source)
    inside = None
    if query is not None:
        world = ground_root_heights(world, art, fps, skeleton, query, keep_first=True)
        world = clear_body(world, art, skeleton, query, keep_first=True)
        art = plant_paws(world, art, fps, skeleton, query)
        art, inside = clear_paws(world, art, fps, skeleton, query)
    return world, art, inside


def _fewest_paws_inside(worlds: list[np.ndarray], arts: np.ndarray, model_skeleton, skeleton, query,
                        kept, miss: np.ndarray | None = None, may_drop: bool = True) -> tuple[int, tuple[np.ndarray, np.ndarray]]:
    """The candidate clip (root poses [K][F, 4, 4], the model's joint angles arts [K, F, J, 3]) whose kept
    motion (``kept(world, art)`` -> (root, joint angles, inside paws or None), :func:`_kept_clip`: on the
    pet's legs, after the clean-up) has a paw of ``skeleton`` inside furniture
    (:func:`pets_usd.generate.evaluate_scene.paws_inside`, what the scene evaluation counts) in the
    fewest frames: its index and that motion (root, joint angles).

    The candidates are ranked by their raw paws (``model_skeleton`` posed with the model's angles,
    one batched test), ties by ``miss`` [K] (how far each draw's whole clip ends from its goal; None:
    the order drawn); the kept motion is made in that order until one keeps every paw clear (ties:
    the earlier in the ranking), so a clip in open space costs one clean-up.
    Scoring the raw paws alone left paws in furniture that the clean-up and the pet's own legs put
    there (bedroom, 3 x 6 s: rigged stretch cat 4.6 % of frames, 1.3 % scored on the kept motion).
    Unless ``may_drop`` (a clip planned to jump down), a kept clip whose root ends more than
    :data:`FALL_DROP` lower than it started has walked off its surface, which the clean-up turns
    into a fall: it ranks after every clip that did not.
    """
    from pets_usd.generate.evaluate_scene import paws_inside
    from pets_usd.model.locomotion import paw_positions

    raw = paws_inside(query, np.stack([paw_positions(w, a, model_skeleton) for w, a in zip(worlds, arts)])).any(2).sum(1)
    best = None
    order = np.lexsort((np.zeros(len(raw)) if miss is None else miss, raw))
    for k in order:
        world, art, inside = kept(worlds[k], arts[k])
        if inside is None:
            inside = paws_inside(query, paw_positions(world, art, skeleton))
        count = int(inside.any(1).sum())
        if not may_drop and world[0, 1, 3] - world[-1, 1, 3] > FALL_DROP * skeleton.body_scale:
            count += len(world)  # it walked off its surface: worse than a paw inside in every frame
        if best is None or count < best[0]:
            best = (count, int(k), (world, art))
        if count == 0:
            break
    return best[1], best[2]


def _at_spot(positions: np.ndarray, goal, body_scale: float) -> np.ndarray:
    """bool [N]: positions [N, 3] within the planner's arrival distance
    (:data:`pets_usd.generate.goals.ARRIVE`) of ``goal`` [3], horizontally."""
    from pets_usd.generate.goals import ARRIVE

    d = np.asarray(positions, dtype=np.float64)[:, [0, 2]] - np.asarray(goal, dtype=np.float64)[[0, 2]]
    return np.hypot(d[:, 0], d[:, 1]) <= ARRIVE * body_scale


def _arrival_frame(world: np.ndarray, goal, body_scale: float) -> int | None:
    """The frame at which root poses ``world`` [F, 4, 4] come within the planner's arrival distance
    (:data:`pets_usd.generate.goals.ARRIVE`) of ``goal`` [3], horizontally; None: they do not, only
    at the last frame, or were there from the first (where a rest was not started: a paw would be in
    furniture). A clip that arrives is cut there, so its rest does not wait for the next clip."""
    near = _at_spot(world[:, :3, 3], goal, body_scale)
    if near[0] or not near[1:-1].any():
        return None
    return int(np.argmax(near))


def _rest_here(skeleton, behaviour: str, pose: np.ndarray, articulation: np.ndarray, goal, rng: np.random.Generator,
               fps: float, query, frames: int, rig=None):
    """A :class:`~pets_usd.generate.resting.RestEpisode` of ``behaviour`` from ``pose`` and its first
    ``frames`` (:func:`~pets_usd.generate.resting.rest_frames`; None when not built), or (None, None)
    where the pet should not settle yet: farther than the planner's arrival distance from ``goal`` [3]
    (the clip walks on towards it), or with a paw of the settled body inside furniture ``frames`` on
    (an edge it stands at). ``rig``: :func:`~pets_usd.generate.resting.rest_frames`'."""
    from pets_usd.generate.resting import RestEpisode, rest_frames
    from pets_usd.generate.synth_clips import frames_with_paw_inside

    if not _at_spot(pose[None, :3, 3], goal, skeleton.body_scale)[0]:
        return None, None
    episode = RestEpisode(behaviour, pose, articulation, int(rng.integers(2**62)))
    if query is None:
        return episode, None
    root, so3 = rest_frames(skeleton, episode, frames, fps, query, rig=rig)
    if frames_with_paw_inside(query, skeleton, root[-1:], so3[-1:]):
        return None, None
    return episode, (root, so3)


def standing_start(skeleton, start_pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`pets_usd.core.kinematics.legs.standing_start`: the corpus's standing pose at ``start_pose``,
    root [4, 4] and so3 [J, 3] (imported when called: the kinematics package loads torch)."""
    from pets_usd.core.kinematics.legs import standing_start as stand

    return stand(skeleton, start_pose)


def _orthonormal(m: np.ndarray) -> np.ndarray:
    u, _, vt = np.linalg.svd(m[:3, :3])
    out = np.array(m, dtype=np.float64)
    out[:3, :3] = u @ vt
    out[3] = [0, 0, 0, 1]
    return out


def generate(
    scene: str | os.PathLike,
    pet: str | os.PathLike,
    output: str | os.PathLike,
    config: GenerateConfig = GenerateConfig(),
    start: str | tuple | None = None,
    auto_start: bool = False,
    force: bool = False,
    progress: bool = False,
    model=None,
    direction=None,
    wander: bool = True,
    rest_model=None,
) -> GenerateResult:
    """Generate ``config.samples`` motions of ``pet`` on ``scene`` and write a shot with their layers.

    Args:
        scene: any USD stage (.usda/.usdc/.usdz) whose geometry the pet moves in.
        pet: the pet asset (a SkelRoot with the quad skeleton, e.g. from ``pets-usd template``).
        output: the shot layer; the animation layers are written beside it as
            ``anim_<shot>_sample_<i>.usda``.
        start: ``"X,Y,Z[,YAW]"`` in stage units / degrees, or a tuple of those numbers.
        auto_start: pick a supported start spot (seeded) instead of ``start``.
        force: overwrite existing outputs.
        model: an already loaded model (default: load ``config.checkpoint`` and its rest expert).
        rest_model: the rest expert that goes with a given ``model`` (None: none).
        direction: a :class:`pets_usd.generate.direction.Direction` (goals, goal prims, behaviours,
            waits); its beats are authored under ``/Shot/Goals``. None: wander (when ``wander``).
        wander: without a direction, the pet picks seeded reachable goals and explores.

    Raises:
        InputError / PetsError: bad scene, pet, start, goal or checkpoint; nothing is written then.
    """
    from pets_usd.generate.scene_query import SceneQuery
    from pets_usd.usd.animation import write_animation
    from pets_usd.usd.asset import open_stage, read_cat_asset
    from pets_usd.usd.scene_cache import cached_scene_geometry
    from pets_usd.usd.schema import Provenance
    from pets_usd.usd.shot import write_shot
    from pets_usd.usd.stage import relative_asset_path

    if config.samples < 1 or not config.seconds > 0:
        raise PetsError("need at least one sample and a positive length")
    from pets_usd.generate.limits import check_request, checkpoint_fps

    fps_model = model.cfg.fps if model is not None else checkpoint_fps(config.checkpoint)
    if fps_model:  # refused at once, before anything is read (LimitError: the limit and an estimate)
        check_request(config.samples, config.seconds, fps_model)
    if start is None and not auto_start:
        raise PetsError("give a start (X,Y,Z[,YAW]) or ask for an automatic start")
    output = Path(output)
    stem = output.stem
    anim_paths = {f"sample_{i}": output.with_name(f"anim_{stem}_sample_{i}.usda") for i in range(config.samples)}
    for p in [output, *anim_paths.values()]:
        check_writable(p, force)

    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    template = read_cat_asset(pet)
    from pets_usd.generate.pet_check import check_pet

    check_pet(template, pet)  # a pet that cannot stand or step is refused before any work (one line)
    stage = open_stage(scene)
    frame = StageFrame.from_stage(stage)
    scene_mesh, from_cache = cached_scene_geometry(stage, config.time, use_cache=config.use_cache)
    timings["stage_read"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    query = SceneQuery(scene_mesh, template.skeleton.body_length, float(template.points[:, 1].max()))
    rng = np.random.default_rng([config.seed, 7919])
    if auto_start:
        cands = query.candidate_starts(AUTO_START_SPOTS if config.widest_start else 1, rng)
        if len(cands) == 0:
            raise InputError(scene, "no supported start spot found for the pet (no flat surface with room)")
        best = _widest_start(cands, query, template.skeleton.body_scale,
                             _scene_key(stage, config) if config.use_cache else None) if config.widest_start else 0
        start_pose = np.eye(4)
        start_pose[:3, :3] = _yaw(cands[best, 3])
        start_pose[:3, 3] = cands[best, :3]
    else:
        pos, yaw = parse_start(start) if isinstance(start, str) else (np.asarray(start[:3], float), np.radians(start[3]) if len(start) > 3 else 0.0)
        start_pose = start_pose_from_stage(pos, yaw, frame)
        check = query.check_start(start_pose[:3, 3], float(np.arctan2(start_pose[0, 2], start_pose[2, 2])))
        if not check.ok:
            near = query.nearest_valid(start_pose[:3, 3], 0.0, rng)
            hint = f"; nearest valid spot: {_format_stage_point(near[:3], frame)}" if near is not None else ""
            raise InputError(scene, f"start {','.join(f'{v:g}' for v in pos)} is {check.problem}{hint}")
        start_pose[1, 3] = check.support_height
    timings["start_check"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    if model is None:
        model = load_generator_model(config.checkpoint)
        rest_model = load_generator_rest_expert(config.checkpoint, model) if config.rest_expert else None
    rest_model = rest_model if config.rest_expert else None
    timings["model_load"] = time.perf_counter() - t0
    fps_scene = stage.GetTimeCodesPerSecond() if stage.HasAuthoredMetadata("timeCodesPerSecond") else model.cfg.fps
    check_request(config.samples, config.seconds, max(fps_scene, model.cfg.fps))  # the layers hold scene-rate frames
    num_frames = int(round(config.seconds * model.cfg.fps)) + 1
    t0 = time.perf_counter()
    from pets_usd.generate.goals import plan_shot

    plan = plan_shot(stage, str(scene), query, template.skeleton, start_pose, direction, frame,
                     model.cfg.num_steps / model.cfg.fps, config.seed, wander,
                     _scene_key(stage, config) if config.use_cache else None, config.time,
                     advance_seconds=chain_stride(model.cfg, config.clip_stride) / model.cfg.fps,
                     wandering=config.wandering)
    timings["affordances"] = time.perf_counter() - t0
    seams: list[np.ndarray] = []
    motions = sample_motions(model, scene_mesh, template, start_pose, num_frames, config.samples, config.seed,
                             progress, timings, query if config.contact_cleanup else None, goals=plan.planner,
                             stride=config.clip_stride, ease_seams=config.seam_easing, jumps=config.jumps,
                             rest_model=rest_model, lies=config.lies, sits=config.sits, turns=config.turns,
                             approaches=config.approaches, seams=seams)
    motions = [resample(m, fps_scene) for m in motions]

    t0 = time.perf_counter()
    mid = model_id(model, rest_model)
    with rollback_on_error() as written:
        for (name, path), motion in zip(anim_paths.items(), motions):
            prov = Provenance(model_id=mid, seed=config.seed, source=relative_asset_path(scene, path), start_pose=start_pose)
            written.append(write_animation(motion, path, template.skeleton, frame=frame, provenance=prov, force=force))
        end = float(motions[0].num_frames - 1)
        written.append(write_shot(output, scene, pet, anim_paths, frame, fps_scene, 0.0, end, force=force,
                                  goals=plan.shot_goals, asset_paths=config.asset_paths))
    timings["authoring"] = time.perf_counter() - t0
    return GenerateResult(output, anim_paths, dict(zip(anim_paths, motions)), start_pose, timings, from_cache, plan,
                          {name: j / model.cfg.fps for name, j in zip(anim_paths, seams)})


def _scene_key(stage, config: GenerateConfig) -> str:
    from pets_usd.usd.scene_cache import stage_key

    return stage_key(stage, config.time, ())


#: Valid start spots an automatic start chooses among (:func:`_widest_start`).
AUTO_START_SPOTS = 8


def _widest_start(spots: np.ndarray, query, body_scale: float, scene_key: str | None) -> int:
    """Index of the start spot [N, 4] from which the pet can walk over the most ground: the first of those
    whose nearest affordance node (:mod:`pets_usd.generate.affordances`, the graph the wandering planner
    routes on, cached under ``scene_key`` as the planner's) reaches the most nodes without a jump.

    A scanned room's floor runs on past its walls in slivers (the Van Gogh bedroom's, 27 cm wide behind
    its left wall, with holes): a small cat fits there, and a start drawn on one kept it outside the
    room, over a floor full of holes, for the whole shot.
    """
    from pets_usd.generate.affordances import cached_affordances

    if len(spots) < 2:
        return 0
    aff, _ = cached_affordances(query, scene_key, body_scale)
    if aff.num_nodes == 0:
        return 0
    # the node the planner wanders from (its nearest)
    sizes = [int(aff.reachable_from(aff.nearest_node(spot[:3]), walk_only=True).sum()) for spot in spots]
    return int(np.argmax(sizes))


def _yaw(angle: float) -> np.ndarray:
    from pets_usd.core.geometry.rotations import yaw_matrix

    return yaw_matrix(np.asarray(angle))
