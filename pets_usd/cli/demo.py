"""The newcomer's path: sample room + default cat + shipped checkpoint -> shot layers + rendered preview.

    >>> from pets_usd.cli.demo import DemoConfig, run_demo      # doctest: +SKIP
    >>> summary = run_demo("out/demo", DemoConfig())       # doctest: +SKIP
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class DemoConfig:
    """The demo's embedded defaults.

    Attributes:
        room_seed: seed of the procedural sample room (the first room from this seed on that has a sofa).
        samples: number of generated motions.
        seconds: their length.
        seed: generation seed.
        width, height, spp: preview render size and quality (denoised, so 8 spp is clean).
        render: render the preview (MP4, GIF, contact sheet).
        checkpoint: None = the shipped checkpoint.
        set_off: the cat sets off at once (a 6 s shot would otherwise spend half its length in the
            wanderer's first rest, :attr:`pets_usd.generate.goals.WanderConfig.rest_first`).
    """

    room_seed: int = 7
    samples: int = 3
    seconds: float = 6.0
    seed: int = 0
    width: int = 640
    height: int = 360
    spp: int = 8
    render: bool = True
    checkpoint: str | None = None
    set_off: bool = True


@dataclass
class DemoSummary:
    """What the demo wrote and measured."""

    files: list[Path] = field(default_factory=list)
    samples: dict[str, dict[str, float]] = field(default_factory=dict)
    seconds: float = 0.0


def sample_room(seed: int):
    """The procedural sample room: the first room drawn from ``seed`` upwards that has a sofa."""
    from pets_usd.synth.rooms import generate_room

    for s in range(seed, seed + 200):
        room = generate_room(np.random.default_rng(s))
        if any(f.kind == "sofa" for f in room.furniture):
            return room
    raise RuntimeError("no sample room with a sofa")  # pragma: no cover


def start_near_sofa(room, query, rng: np.random.Generator) -> np.ndarray:
    """A valid floor start [x, y, z, yaw] (canonical) beside the room's sofa, facing the most open floor."""
    sofa = next(f for f in room.furniture if f.kind == "sofa")
    lo, hi = np.array(sofa.footprint.lo), np.array(sofa.footprint.hi)
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    best, best_free = None, -1.0
    for dist in (0.35, 0.5, 0.7):
        for normal in ([0, 0, 1], [0, 0, -1], [1, 0, 0], [-1, 0, 0]):
            normal = np.array(normal, dtype=float)
            p = centre + normal * (np.abs(normal) @ half + dist)
            p[1] = 0.0
            along = np.array([normal[2], 0.0, -normal[0]])
            for yaw in np.arctan2([along[0], -along[0], normal[0]], [along[2], -along[2], normal[2]]):
                if query.check_start(p, float(yaw)).ok:
                    free = query.free_distance(p, float(yaw))
                    if free > best_free:
                        best, best_free = np.array([p[0], 0.0, p[2], float(yaw)]), free
    if best is None:
        cands = query.candidate_starts(16, rng)
        cands = cands[np.abs(cands[:, 1]) < 1e-6]
        best = cands[np.argmin(np.linalg.norm(cands[:, [0, 2]] - centre[[0, 2]], axis=1))]
    return best


def preview_settings(config: DemoConfig = DemoConfig(), force: bool = False, progress: bool = False, **overrides):
    """The demo preview's render settings: denoised, a camera that follows the cat (at least 15% of the
    frame height), MP4 + GIF + contact sheet, the orange tabby coat. ``overrides`` replace fields."""
    from pets_usd.render.camera import FramingConfig
    from pets_usd.render.frames import RenderSettings

    base = dict(width=config.width, height=config.height, spp=config.spp, auto_camera=True, denoise=True,
                framing=FramingConfig(follow=True), formats=("png", "gif", "mp4"), contact_sheet=True, force=force,
                progress=progress, textures={"/Shot/Cat/Looks/Coat": "orange_tabby"}, name="preview")
    base.update(overrides)
    return RenderSettings(**base)


def run_demo(out_dir: str | os.PathLike, config: DemoConfig = DemoConfig(), force: bool = False,
             progress: bool = False) -> DemoSummary:
    """Build the sample room and the cat, generate motions near the sofa, render a preview."""
    from pets_usd.generate.goals import WanderConfig
    from pets_usd.generate.sampling import GenerateConfig, generate
    from pets_usd.generate.scene_metrics import motion_floating_error
    from pets_usd.generate.scene_query import SceneQuery
    from pets_usd.core.species.template import default_cat
    from pets_usd.synth.rooms import write_scene
    from pets_usd.usd.asset import write_cat_asset
    from pets_usd.usd.scene import read_scene_geometry

    t_start = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = DemoSummary()
    room = sample_room(config.room_seed)
    room_path = write_scene(room, out / "room.usda", force=force)
    template = default_cat()
    cat_path = write_cat_asset(template, out / "cat.usda", force=force)
    summary.files += [room_path, cat_path]
    scene = read_scene_geometry(room_path)
    query = SceneQuery(scene, template.skeleton.body_length, float(template.points[:, 1].max()))
    start = start_near_sofa(room, query, np.random.default_rng(config.seed))
    start_text = f"{start[0]:.4f},{start[1]:.4f},{start[2]:.4f},{np.degrees(start[3]):.2f}"
    gen_cfg = GenerateConfig(samples=config.samples, seconds=config.seconds, seed=config.seed,
                             checkpoint=config.checkpoint, wandering=WanderConfig(rest_first=not config.set_off))
    result = generate(room_path, cat_path, out / "shot.usda", gen_cfg, start=start_text, force=force, progress=progress)
    summary.files += [*result.animations.values(), result.shot]
    rng = np.random.default_rng(0)
    for name, motion in result.motions.items():
        path_len = float(np.linalg.norm(np.diff(motion.root_translation, axis=0), axis=1).sum())
        summary.samples[name] = {
            "frames": motion.num_frames,
            "seconds": motion.duration,
            "path_m": path_len,
            "floating_m": motion_floating_error(motion, template, scene, rng),
        }
    if config.render:
        from pets_usd.render.frames import render_stage

        rendered = render_stage(result.shot, out / "render", preview_settings(config, force, progress))
        summary.files += [p for p in (rendered.mp4, rendered.gif, rendered.contact_sheet) if p]
    summary.seconds = time.perf_counter() - t_start
    return summary
