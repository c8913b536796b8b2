"""Build a corpus folder: N rooms x M clips, in parallel worker processes, deterministically.

Scene ``i`` draws everything from ``numpy.random.default_rng([seed, i])`` and clip ``j`` of
it from ``default_rng([seed, i, j])``, so the files are byte-identical whatever the number
of workers. See :mod:`pets_usd.synth` for the folder layout.
"""

from __future__ import annotations

import json
import multiprocessing
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from pets_usd.core.errors import OutputExistsError
from pets_usd.synth.clip import ClipConfig, make_clip
from pets_usd.synth.rooms import RoomConfig, generate_room, write_scene

MANIFEST = "corpus.json"
ASSET = "cat.usda"


@dataclass(frozen=True)
class CorpusConfig:
    """What to build.

    Args:
        scenes: number of rooms (at least 1).
        clips_per_scene: clips per room (at least 1).
        seed: master seed.
        room: room drawing options.
        clip: clip options.
        body_length: range of the cat's body length (metres), drawn once per room; every room
            has its own asset ``cats/cat_XXXX.usda`` that its shots reference.
    """

    scenes: int = 40
    clips_per_scene: int = 8
    seed: int = 0
    room: RoomConfig = field(default_factory=RoomConfig)
    clip: ClipConfig = field(default_factory=ClipConfig)
    body_length: tuple[float, float] = (0.35, 0.55)

    def __post_init__(self) -> None:
        from pets_usd.core.config import check_at_least

        check_at_least("scenes", self.scenes, 1)
        check_at_least("clips_per_scene", self.clips_per_scene, 1)


def scene_name(i: int) -> str:
    return f"room_{i:04d}"


def clip_name(i: int, j: int) -> str:
    return f"room_{i:04d}_clip_{j:02d}"


def cat_name(i: int) -> str:
    return f"cat_{i:04d}"


def scaled_cat(template, body_length: float):
    """The template cat scaled uniformly to ``body_length`` metres (skeleton, mesh; the same skinning weights).

    Gaussian-bone weights scale with the skeleton (:func:`pets_usd.core.species.bones.gaussian_bones`
    uses ``body_scale``), so uniform scaling keeps them; this avoids rebuilding the SDF mesh per size.
    """
    from pets_usd.core.species.template import CatTemplate

    f = float(body_length) / template.skeleton.body_length
    return CatTemplate(template.skeleton.scaled(f), template.points * f, template.faces, template.normals,
                       template.uvs, template.joint_indices, template.joint_weights)


def _build_scene(job) -> dict:
    """Worker: write one room and its clips; returns a small summary for the manifest."""
    from pets_usd.core.species.template import default_cat
    from pets_usd.synth.behaviours import CatRig
    from pets_usd.synth.planner import RoomPlanner
    from pets_usd.usd.animation import write_animation
    from pets_usd.usd.schema import Provenance
    from pets_usd.usd.shot import write_shot
    from pets_usd.usd.stage import CANONICAL

    out, i, config, force = job
    from pets_usd.usd.asset import write_cat_asset

    out = Path(out)
    rng = np.random.default_rng([config.seed, i])
    room = generate_room(rng, config.room)
    body_length = float(rng.uniform(*config.body_length))
    template = scaled_cat(default_cat(), body_length)
    scene = out / "scenes" / f"{scene_name(i)}.usda"
    write_scene(room, scene, force=force, comment=f"pets-usd procedural room {i} (seed {config.seed})")
    asset = out / "cats" / f"{cat_name(i)}.usda"
    write_cat_asset(template, asset, force=force)
    planner = RoomPlanner(room, scale=template.skeleton.body_scale)
    rig = CatRig(template.skeleton, template)
    clips = []
    for j in range(config.clips_per_scene):
        crng = np.random.default_rng([config.seed, i, j])
        clip = make_clip(room, template, crng, config.clip, planner=planner, rig=rig)
        name = clip_name(i, j)
        anim = out / "anims" / f"{name}.usda"
        prov = Provenance(model_id="procedural", seed=int(config.seed), source=f"./scenes/{scene.name}",
                          start_pose=clip.motion.root[0])
        write_animation(clip.motion, anim, template.skeleton, CANONICAL, provenance=prov, force=force)
        shot = out / "shots" / f"{name}.usda"
        # relative paths (../scenes, ../cats, ../anims): the corpus folder moves as a whole and is
        # byte-identical wherever it is built
        write_shot(shot, scene, asset, {name: anim}, CANONICAL, clip.motion.fps, 0,
                   clip.motion.num_frames - 1, force=force, asset_paths="relative")
        labels, counts = np.unique(clip.motion.labels, return_counts=True)
        clips.append({"shot": f"shots/{shot.name}", "frames": clip.motion.num_frames,
                      "labels": {str(k): int(v) for k, v in zip(labels, counts)}})
    return {"scene": f"scenes/{scene.name}", "asset": f"cats/{asset.name}", "body_length": round(body_length, 6),
            "l_shaped": room.notch is not None,
            "furniture": [f.source or f.kind for f in room.furniture], "clips": clips}


def build_corpus(out_dir: str | os.PathLike, config: CorpusConfig = CorpusConfig(), workers: int = 1,
                 force: bool = False, progress: bool = False) -> dict:
    """Write the corpus to ``out_dir`` and return its manifest (also written as ``corpus.json``).

    Refuses a folder that already holds a corpus unless ``force``.

    Example:
        >>> import tempfile
        >>> m = build_corpus(tempfile.mkdtemp(), CorpusConfig(scenes=1, clips_per_scene=1))  # doctest: +SKIP
    """
    from pets_usd.core.io import atomic_write_text
    from pets_usd.core.species.template import default_cat
    from pets_usd.usd.asset import write_cat_asset

    out = Path(out_dir)
    previous = (out / MANIFEST).exists()
    if previous and not force:
        raise OutputExistsError(out / MANIFEST)
    out.mkdir(parents=True, exist_ok=True)
    template = default_cat()
    write_cat_asset(template, out / ASSET, force=force)
    jobs = [(str(out), i, config, force) for i in range(config.scenes)]
    results: list[dict] = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), desc="synth", unit="room")
    if workers > 1 and len(jobs) > 1:
        # spawn, not fork: a process that has already run torch (a test session, an embedding
        # tool) deadlocks forked workers inside torch's thread pool (seen in the leg IK's FK)
        with multiprocessing.get_context("spawn").Pool(workers) as pool:
            for r in pool.imap(_build_scene, jobs):
                results.append(r)
                if bar:
                    bar.update(1)
    else:
        for job in jobs:
            results.append(_build_scene(job))
            if bar:
                bar.update(1)
    if bar:
        bar.close()
    manifest = {
        "format": "pets-usd corpus 1",
        "asset": ASSET,
        "config": _jsonable(asdict(config)),
        "scenes": results,
    }
    atomic_write_text(out / MANIFEST, json.dumps(manifest, indent=1, sort_keys=True) + "\n", force=True)
    if previous:
        _remove_stale(out, config)
    return manifest


def _remove_stale(out: Path, config: CorpusConfig) -> None:
    """After a forced rebuild over an older corpus, delete its rooms and clips the new one does not have."""
    import re

    keep = {f"scenes/{scene_name(i)}.usda" for i in range(config.scenes)}
    keep |= {f"cats/{cat_name(i)}.usda" for i in range(config.scenes)}
    for i in range(config.scenes):
        for j in range(config.clips_per_scene):
            keep |= {f"anims/{clip_name(i, j)}.usda", f"shots/{clip_name(i, j)}.usda"}
    pattern = re.compile(r"^(scenes/room_\d{4}|cats/cat_\d{4}|(anims|shots)/room_\d{4}_clip_\d{2})\.usda$")
    for sub in ("scenes", "cats", "anims", "shots"):
        for p in (out / sub).glob("*_*.usda"):
            rel = f"{sub}/{p.name}"
            if pattern.match(rel) and rel not in keep:
                p.unlink()


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    return x
