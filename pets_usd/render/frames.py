"""Rendering a stage's frames to files: the Python API behind ``pets-usd render``.

Example:
    >>> from pets_usd.render import RenderSettings, render_stage
    >>> # result = render_stage("shot.usda", "out", RenderSettings(width=320, height=240, formats=("png", "mp4")))
    >>> # result.mp4, result.png[0], result.contact_sheet
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pxr import Usd

from pets_usd.core.errors import InputError
from pets_usd.core.io import check_writable
from pets_usd.render.camera import FramingConfig
from pets_usd.render.colour import oiio_colour_space, to_display8
from pets_usd.usd.stage import open_stage
from pets_usd.render.outputs import (
    GifWriter,
    Mp4Writer,
    contact_sheet,
    contact_sheet_indices,
    parse_formats,
    write_exr,
    write_png,
)

log = logging.getLogger(__name__)


@dataclass
class RenderSettings:
    """Everything :func:`render_stage` needs besides the stage and the output folder.

    The defaults are a preview: a 90-frame 320x240 shot at 16 spp takes about a
    minute on two cores with ``llvm_ad_rgb``.

    Attributes:
        width, height: image size in pixels.
        spp: samples per pixel.
        max_depth: path length of the path tracer.
        variant: ``auto`` | ``llvm_ad_rgb`` | ``scalar_rgb``.
        frames: ``(first, last)`` time codes, inclusive; None = the stage's
            start..end (or its single default time when it has no range).
        step: time-code increment between frames.
        times: explicit time codes to render (overrides ``frames`` and ``step``), e.g. only a
            contact sheet's frames of a long shot.
        camera: a UsdGeom.Camera path (None: the stage's first camera, else auto).
        auto_camera: frame every SkelRoot's whole path from a three-quarter view.
        formats: any of ``exr``, ``png``, ``gif``, ``mp4``.
        contact_sheet: also write a PNG grid of evenly spaced frames.
        contact_sheet_frames: how many frames the sheet shows.
        variant_selections: ``{variantSetName: variant}`` applied (in the session
            layer) to every prim that has that variant set.
        textures: ``{material or mesh path: preset}`` applied in the session layer
            (the user's layers are not edited); the maps go to ``out_dir/textures``.
        working_space: ``srgb`` or ``acescg`` (how the render's RGB is read for display).
        exposure: display exposure in stops (PNG/GIF/MP4 only; EXR stays linear), added to
            the automatic exposure when that applies.
        auto_exposure: for stages without lights (the renderer placed the rig), set the
            display exposure from the first lit frame (its log-average luminance to
            middle grey), the same for every frame.
        denoise: denoise the displayed frames with Open Image Denoise, guided by albedo and
            normal AOVs (EXR keeps the raw beauty and the AOVs as further parts).
        fps: movie frame rate; None = the stage's timeCodesPerSecond / step.
        seed: base sampler seed (frame i uses seed + i): byte-identical reruns.
        name: output file stem; None = the stage file's stem.
        force: overwrite existing output files.
        progress: show a tqdm progress bar over frames.
    """

    width: int = 320
    height: int = 240
    spp: int = 16
    max_depth: int = 4
    variant: str = "auto"
    frames: tuple[float, float] | None = None
    step: float = 1.0
    times: tuple[float, ...] | None = None
    camera: str | None = None
    auto_camera: bool = False
    formats: tuple[str, ...] = ("png", "mp4")
    contact_sheet: bool = False
    contact_sheet_frames: int = 12
    variant_selections: dict[str, str] = field(default_factory=dict)
    textures: dict[str, str] = field(default_factory=dict)
    working_space: str = "srgb"
    exposure: float = 0.0
    fps: float | None = None
    seed: int = 0
    name: str | None = None
    force: bool = False
    progress: bool = False
    framing: FramingConfig = field(default_factory=FramingConfig)
    light_strength: float = 1.0
    auto_exposure: bool = True
    denoise: bool = True

    def __post_init__(self) -> None:
        self.formats = parse_formats(self.formats)
        if self.width < 1 or self.height < 1:
            raise ValueError(f"resolution must be positive, not {self.width}x{self.height}")
        if self.spp < 1:
            raise ValueError(f"spp must be >= 1, not {self.spp}")
        if self.step <= 0:
            raise ValueError(f"frame step must be positive, not {self.step}")
        from pets_usd.render.colour import WORKING_SPACES
        from pets_usd.render.variant import VARIANTS

        if self.working_space not in WORKING_SPACES:
            raise ValueError(f"unknown working space {self.working_space!r} (choose from {', '.join(WORKING_SPACES)})")
        if self.variant not in VARIANTS:
            raise ValueError(f"unknown Mitsuba variant {self.variant!r} (choose from {', '.join(VARIANTS)})")
        if self.max_depth < 1:
            raise ValueError(f"max_depth must be >= 1, not {self.max_depth}")


@dataclass
class RenderResult:
    """Paths :func:`render_stage` wrote, and what it rendered.

    Attributes:
        times: the time codes rendered, in order.
        png, exr: per-frame files (empty when that format was not asked for).
        gif, mp4, contact_sheet: movie / sheet paths, or None.
        camera: the USD camera path used, or ``"auto"``.
        variant: the Mitsuba variant that rendered.
        seconds_per_frame: mean wall time of a frame (render + update, no file writing).
        frame_seconds: that time for every frame (the first includes Mitsuba's JIT compilation).
        wall_seconds: the whole loop over the frames (posing, rendering, denoising and writing,
            overlapped), without building the scene.
        loop_seconds: per frame, the loop's time from this frame's start to the next one's
            (the last one's up to its file being written): the overlapped cost of a frame.
        loop_cpu_seconds: the same spans in process CPU time (every thread: Mitsuba's, posing,
            denoising, writing); steadier than wall time on a machine that other jobs share.
        exposure: the display exposure used (stops).
        denoised: whether the displayed frames were denoised.
        lighting: ``stage`` (its UsdLux lights), ``interior`` or ``outdoor`` (the automatic rig).
    """

    times: list[float]
    png: list[Path] = field(default_factory=list)
    exr: list[Path] = field(default_factory=list)
    gif: Path | None = None
    mp4: Path | None = None
    contact_sheet: Path | None = None
    camera: str = "auto"
    variant: str = ""
    seconds_per_frame: float = 0.0
    frame_seconds: list[float] = field(default_factory=list)
    wall_seconds: float = 0.0
    loop_seconds: list[float] = field(default_factory=list)
    loop_cpu_seconds: list[float] = field(default_factory=list)
    exposure: float = 0.0
    denoised: bool = False
    lighting: str = "stage"

    @property
    def frames(self) -> list[Path]:
        """The per-frame images: PNGs when written, else EXRs."""
        return self.png or self.exr


def parse_frame_range(text: str) -> tuple[float, float, float]:
    """``"A:B"``, ``"A:B:STEP"`` or ``"A"`` -> (first, last, step), inclusive.

    Example:
        >>> parse_frame_range("1:90")
        (1.0, 90.0, 1.0)
        >>> parse_frame_range("10")
        (10.0, 10.0, 1.0)
    """
    parts = text.split(":")
    try:
        nums = [float(p) for p in parts]
    except ValueError:
        raise ValueError(f"frame range {text!r} is not A:B, A:B:STEP or A") from None
    if len(nums) == 1:
        nums = [nums[0], nums[0], 1.0]
    elif len(nums) == 2:
        nums.append(1.0)
    elif len(nums) != 3:
        raise ValueError(f"frame range {text!r} is not A:B, A:B:STEP or A")
    a, b, s = nums
    if b < a or s <= 0:
        raise ValueError(f"frame range {text!r}: needs first <= last and a positive step")
    return a, b, s


def frame_times(stage: Usd.Stage, frames: tuple[float, float] | None, step: float = 1.0) -> list[float]:
    """The time codes to render."""
    if frames is None:
        if not stage.HasAuthoredTimeCodeRange():
            return [float(stage.GetStartTimeCode())]
        frames = (stage.GetStartTimeCode(), stage.GetEndTimeCode())
    a, b = float(frames[0]), float(frames[1])
    n = int(math.floor((b - a) / step + 1e-9)) + 1
    return [a + i * step for i in range(max(n, 1))]


def apply_variant_selections(stage: Usd.Stage, selections: dict[str, str]) -> list[str]:
    """Select ``{set: variant}`` on every prim that has the set, in the session layer.

    Returns the prim paths changed. Raises InputError naming the stage when a
    set is found nowhere or lacks the variant.
    """
    changed: list[str] = []
    ident = stage.GetRootLayer().realPath or stage.GetRootLayer().identifier
    with Usd.EditContext(stage, stage.GetSessionLayer()):
        for name, value in selections.items():
            found = False
            for _ in range(4):  # nested variant sets appear once an outer one is selected
                progress = False
                for prim in stage.Traverse():
                    vsets = prim.GetVariantSets()
                    if not vsets.HasVariantSet(name):
                        continue
                    found = True
                    vset = vsets.GetVariantSet(name)
                    names = vset.GetVariantNames()
                    if value not in names:
                        raise InputError(ident, f"variant set {name!r} on {prim.GetPath()} has no variant {value!r} (has: {', '.join(names)})")
                    if vset.GetVariantSelection() != value:
                        vset.SetVariantSelection(value)
                        changed.append(str(prim.GetPath()))
                        progress = True
                        break
                if not progress:
                    break
            if not found:
                raise InputError(ident, f"no prim has a variant set named {name!r}")
    return changed


def _world_to_camera(to_world: np.ndarray) -> tuple:
    """EXR's worldToCamera (row-vector convention, camera looking down its -Z like USD's), 16 floats."""
    return tuple(float(x) for x in np.linalg.inv(to_world).T.reshape(-1))


def _frame_label(t: float) -> str:
    return str(int(round(t))) if abs(t - round(t)) < 1e-6 else f"{t:.2f}"


def planned_outputs(out_dir: Path, stem: str, times: list[float], settings: RenderSettings) -> dict[str, object]:
    """Every path :func:`render_stage` will write, by kind."""
    integral = all(abs(t - round(t)) < 1e-6 for t in times)
    names = [f"{stem}.{int(round(t)):04d}" if integral else f"{stem}.{i:04d}" for i, t in enumerate(times)]
    plan: dict[str, object] = {}
    if "exr" in settings.formats:
        plan["exr"] = [out_dir / "exr" / f"{n}.exr" for n in names]
    if "png" in settings.formats:
        plan["png"] = [out_dir / "png" / f"{n}.png" for n in names]
    if "gif" in settings.formats:
        plan["gif"] = out_dir / f"{stem}.gif"
    if "mp4" in settings.formats:
        plan["mp4"] = out_dir / f"{stem}.mp4"
    if settings.contact_sheet:
        plan["contact_sheet"] = out_dir / f"{stem}_contact.png"
    return plan


def render_stage(stage_path: str | os.PathLike | Usd.Stage, out_dir: str | os.PathLike, settings: RenderSettings | None = None) -> RenderResult:
    """Render a USD stage's frames with Mitsuba 3 and write the requested outputs.

    Args:
        stage_path: a layer path (or an open stage).
        out_dir: folder for ``png/``, ``exr/``, the GIF, MP4 and contact sheet.
        settings: see :class:`RenderSettings`.

    Returns:
        :class:`RenderResult` with every path written.

    Example:
        >>> # render_stage("cat.usda", "out", RenderSettings(width=64, height=48, spp=4, frames=(0, 2)))
    """
    settings = settings or RenderSettings()
    from pets_usd.render.scene import SceneConfig, StageScene
    from pets_usd.render.variant import activate_variant

    if isinstance(stage_path, Usd.Stage):
        stage = stage_path
        layer = stage.GetRootLayer()
        source = layer.realPath or ("render" if layer.anonymous else layer.identifier)
    else:
        stage = open_stage(stage_path)
        source = str(Path(stage_path).resolve())
    if settings.variant_selections:
        apply_variant_selections(stage, settings.variant_selections)
    times = sorted(float(t) for t in settings.times) if settings.times else frame_times(stage, settings.frames, settings.step)
    stem = settings.name or Path(source).stem.split(".")[0] or "render"
    out_dir = Path(out_dir)
    plan = planned_outputs(out_dir, stem, times, settings)
    for value in plan.values():  # fail before rendering, not after an hour
        for p in value if isinstance(value, list) else [value]:
            check_writable(p, settings.force)
    if settings.textures:
        from pets_usd.render.textures import apply_texture_preset

        with Usd.EditContext(stage, stage.GetSessionLayer()):
            for target, preset in settings.textures.items():
                if not stage.GetPrimAtPath(target):
                    raise InputError(source, f"no prim at {target} to texture")
                apply_texture_preset(stage, target, preset, out_dir / "textures", force=settings.force)

    mi = activate_variant(settings.variant)
    variant = mi.variant()
    from pets_usd.render.denoise import available as denoiser_available

    denoising = settings.denoise and denoiser_available()
    config = SceneConfig(settings.width, settings.height, settings.spp, settings.max_depth, settings.camera,
                         settings.auto_camera, settings.framing, settings.light_strength, aovs=denoising)
    scene = StageScene(stage, config, times, mi)
    camera_name = scene.camera_path or "auto"
    fps = settings.fps or max(float(stage.GetTimeCodesPerSecond()) / settings.step, 1.0)
    result = RenderResult(times=times, camera=camera_name, variant=variant, denoised=denoising,
                          exposure=settings.exposure,
                          lighting="stage" if not scene.rig else ("interior" if scene.indoor else "outdoor"))
    sheet_idx = set(contact_sheet_indices(len(times), settings.contact_sheet_frames)) if settings.contact_sheet else set()
    sheet_frames: list[tuple[np.ndarray, str]] = []
    auto_exposure = settings.auto_exposure and bool(scene.rig)

    with contextlib.ExitStack() as stack:
        gif = stack.enter_context(GifWriter(plan["gif"], fps, settings.force)) if "gif" in plan else None
        mp4 = stack.enter_context(Mp4Writer(plan["mp4"], fps, settings.force)) if "mp4" in plan else None

        def finish(i: int, t: float, layers: dict[str, np.ndarray], cam) -> None:
            """Denoise, expose and write frame ``i`` (on the output thread, in frame order)."""
            linear = layers["beauty"]
            if "exr" in plan:
                meta = {
                    "pets_usd:stage": source,
                    "pets_usd:timeCode": float(t),
                    "pets_usd:camera": camera_name,
                    "pets_usd:variant": variant,
                    "pets_usd:spp": int(settings.spp),
                    "pets_usd:fovX": float(cam.fov_x),
                    "pets_usd:denoised": 0,
                    "worldToCamera": _world_to_camera(cam.to_world),
                    "oiio:ColorSpace": oiio_colour_space(settings.working_space),
                    "Software": "pets-usd (Mitsuba 3)",
                }
                if denoising:
                    from pets_usd.render.exr_layers import write_exr_layers

                    aovs = {"albedo": layers["albedo"], "normal": layers["normal"]}
                    result.exr.append(write_exr_layers(plan["exr"][i], linear, aovs, meta, settings.force))
                else:
                    result.exr.append(write_exr(plan["exr"][i], linear, meta, settings.force))
            needs_display = "png" in plan or gif or mp4 or i in sheet_idx or (auto_exposure and i == 0)
            if not needs_display:
                return
            if denoising:
                from pets_usd.render.denoise import denoise

                linear = denoise(linear, layers["albedo"], layers["normal"])
            if auto_exposure and i == 0:
                from pets_usd.render.exposure import key_exposure

                result.exposure = settings.exposure + key_exposure(linear)
            disp = to_display8(linear[..., :3], settings.working_space, result.exposure)
            if "png" in plan:
                result.png.append(write_png(plan["png"][i], disp, settings.force))
            if gif is not None:
                gif.append(disp)
            if mp4 is not None:
                mp4.append(disp)
            if i in sheet_idx:
                sheet_frames.append((disp, _frame_label(t)))

        # Frame i renders on this thread (Mitsuba spreads it over every core) while frame i + 1 is
        # posed and frame i - 1 denoised and written on two helper threads.
        from concurrent.futures import ThreadPoolExecutor

        poser = stack.enter_context(ThreadPoolExecutor(1, thread_name_prefix="pets-usd-pose"))
        writer = stack.enter_context(ThreadPoolExecutor(1, thread_name_prefix="pets-usd-write"))
        iterator = enumerate(times)
        if settings.progress:
            from tqdm import tqdm

            iterator = tqdm(iterator, total=len(times), desc="render", unit="frame")
        spent = 0.0
        loop_start = _time.perf_counter()
        next_pose = poser.submit(scene.pose, times[0])
        pending: list = []
        for i, t in iterator:
            start, cpu_start = _time.perf_counter(), _time.process_time()
            posed = next_pose.result()
            if i + 1 < len(times):
                next_pose = poser.submit(scene.pose, times[i + 1])
            scene.set_time(t, posed)
            layers = scene.render_layers(seed=settings.seed + i)
            result.frame_seconds.append(_time.perf_counter() - start)
            spent += result.frame_seconds[-1]
            pending.append(writer.submit(finish, i, t, layers, scene.camera))
            while len(pending) > 1:  # at most one frame waiting behind the one being written
                pending.pop(0).result()
            result.loop_seconds.append(_time.perf_counter() - start)
            result.loop_cpu_seconds.append(_time.process_time() - cpu_start)
        drain, cpu_drain = _time.perf_counter(), _time.process_time()
        for fut in pending:
            fut.result()
        if result.loop_seconds:
            result.loop_seconds[-1] += _time.perf_counter() - drain
            result.loop_cpu_seconds[-1] += _time.process_time() - cpu_drain
        result.wall_seconds = _time.perf_counter() - loop_start
    result.gif = plan.get("gif")
    result.mp4 = plan.get("mp4")
    if settings.contact_sheet and sheet_frames:
        sheet = contact_sheet([f for f, _ in sheet_frames], [lab for _, lab in sheet_frames])
        result.contact_sheet = write_png(plan["contact_sheet"], sheet, settings.force)
    result.seconds_per_frame = spent / max(len(times), 1)
    return result
