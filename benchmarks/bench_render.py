"""Benchmark: seconds per frame of pets-usd, a bare Mitsuba render of the same static scene, and Blender Cycles.

The shot is a cat walking in a procedural room with a ceiling (pets_usd.synth plus a
ceiling quad; no lights authored, so pets-usd places its interior rig), its motion from
the default checkpoint when one is installed, else a scripted walk, composed with
``write_shot`` exactly like ``pets-usd generate`` output. In one run, interleaved round
by round (pets-usd, bare Mitsuba, Cycles, then again), every renderer draws the same
frames at the same resolution and spp:

- **pets-usd**: ``render_stage`` (per frame: skinned points and normals written through
  ``mi.traverse`` + ``params.update()``, render, EXR written on a helper thread),
  denoising off so that the work matches; a second line gives the denoised preview.
- **bare Mitsuba**: ``mi.render`` of the same Mitsuba scene, static (no update at all):
  the floor pets-usd's per-frame overhead is measured against.
- **Cycles** (CPU, bpy 5.0.1) in its own venv (``.venv-blender``, made by
  ``make bench-cycles-venv``; bpy pins numpy < 2), driven by a worker subprocess: the
  shot imported with Blender's USD importer, the same camera and the same lights
  (pets-usd's rig rebuilt as Blender lights; an area light's power is pi * radiance *
  area, checked against a large panel over a Lambertian floor), Lambertian Diffuse BSDFs
  for the displayColor prims like pets-usd's, no denoising, no adaptive sampling, no
  clamping or glossy blur, persistent data, and 2 bounces, which is Mitsuba's
  ``max_depth`` 4 (Mitsuba counts path segments, 2 = direct light; Cycles counts bounces,
  0 = direct light). A Cycles frame is ``frame_set`` (the armature deform) + render + EXR.

The outputs are compared as well as the times (mean RGB and PSNR of the displayed
frames, as rendered and with Cycles scaled to Mitsuba's mean). ``--denoise-figure`` adds
PSNR against a 256 spp ground truth for raw 8 spp, denoised 8 spp and raw 32 spp.

    python benchmarks/bench_render.py [--res 384x256] [--spp 32] [--frames 6] [--rounds 2] [--out DIR]
                                      [--shot SHOT] [--no-cycles] [--no-denoised] [--denoise-figure]

Every renderer reports wall seconds and process CPU seconds (all of its threads) per
frame; on a machine shared with other jobs the CPU figures are the steadier ones.
Timings are medians over every round's frames but each block's first (which holds
Mitsuba's JIT compilation or Blender's scene sync).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
BLENDER_PY = REPO / ".venv-blender" / "bin" / "python"


# --------------------------------------------------------------------------- Cycles worker (bpy venv)


def cycles_worker(spec_path: str) -> int:
    """Runs inside the bpy venv: set up the shot once, then render the frames asked on stdin.

    Protocol: one line ``F PATH`` per frame (time code, output EXR); the answer is one JSON
    line ``{"frame": F, "seconds": s}``; an empty line ends it. Nothing from pets_usd is
    imported here (a different venv).
    """
    import bpy
    import mathutils

    spec = json.loads(Path(spec_path).read_text())
    bpy.ops.wm.read_factory_settings(use_empty=True)
    import addon_utils

    addon_utils.enable("cycles", default_set=True, persistent=True)
    bpy.ops.wm.usd_import(filepath=spec["shot"])
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.render.use_persistent_data = True  # keep the synced scene between frames, as pets-usd keeps its own
    cyc = scene.cycles
    cyc.device = "CPU"
    cyc.samples = int(spec["spp"])
    cyc.use_adaptive_sampling = False
    cyc.use_denoising = False
    # Mitsuba's path max_depth counts path segments (2 = direct light only); Cycles counts bounces
    # after the first hit (0 = direct light only): max_depth 4 is 2 bounces.
    bounces = max(int(spec["max_depth"]) - 2, 0)
    cyc.max_bounces = bounces
    cyc.diffuse_bounces = cyc.glossy_bounces = cyc.transmission_bounces = bounces
    cyc.transparent_max_bounces = 8
    cyc.volume_bounces = 0
    # Mitsuba neither clamps nor blurs: Cycles' defaults (indirect clamp 10, filter glossy 1) off.
    cyc.sample_clamp_direct = 0.0
    cyc.sample_clamp_indirect = 0.0
    cyc.blur_glossy = 0.0
    cyc.seed = 0
    scene.render.resolution_x, scene.render.resolution_y = spec["res"]
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.exposure = 0.0
    scene.cycles.film_exposure = 1.0
    # displayColor -> a Lambertian Diffuse BSDF, like pets-usd's prims without a material (Blender reads
    # displayColor as a colour attribute but binds no material).
    for obj in list(scene.objects):
        if obj.type != "MESH" or obj.active_material is not None:
            continue
        attrs = obj.data.color_attributes
        name = "displayColor" if "displayColor" in attrs else (attrs[0].name if len(attrs) else None)
        mat = bpy.data.materials.new(f"{obj.name}_display")
        mat.use_nodes = True
        nodes, links = mat.node_tree.nodes, mat.node_tree.links
        for node in list(nodes):
            if node.type != "OUTPUT_MATERIAL":
                nodes.remove(node)
        bsdf = nodes.new("ShaderNodeBsdfDiffuse")
        bsdf.inputs["Roughness"].default_value = 0.0  # Lambert
        if name is not None:
            node = nodes.new("ShaderNodeVertexColor")
            node.layer_name = name
            links.new(node.outputs["Color"], bsdf.inputs["Color"])
        else:
            bsdf.inputs["Color"].default_value = (0.18, 0.18, 0.18, 1.0)
        links.new(bsdf.outputs["BSDF"], nodes["Material Output"].inputs["Surface"])
        obj.data.materials.append(mat)
    materials = {obj.name: (obj.active_material.name if obj.active_material else None)
                 for obj in scene.objects if obj.type == "MESH"}
    # USD Y-up -> Blender Z-up: the importer turns the stage +90 degrees about X.
    y_to_z = mathutils.Matrix.Rotation(math.pi / 2, 4, "X") if spec["up"] == "Y" else mathutils.Matrix.Identity(4)
    cam = bpy.data.objects.new("AutoCam", bpy.data.cameras.new("AutoCam"))
    cam.data.sensor_fit = "HORIZONTAL"
    cam.data.angle = math.radians(spec["fov_x"])
    cam.data.clip_start, cam.data.clip_end = spec["near"], spec["far"]
    cam.matrix_world = y_to_z @ mathutils.Matrix(spec["camera"])
    scene.collection.objects.link(cam)
    scene.camera = cam
    world = bpy.data.worlds.new("Sky")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs[0].default_value = (0.0, 0.0, 0.0, 1.0)
    scene.world = world
    for light in spec["lights"]:
        value = light["value"]
        mean = max(sum(value) / 3.0, 1e-12)
        colour = [v / mean for v in value]
        if light["kind"] == "constant":
            world.node_tree.nodes["Background"].inputs[0].default_value = list(value) + [1.0]
            continue
        if light["kind"] == "directional":
            data = bpy.data.lights.new(light["name"], type="SUN")
            data.energy = mean  # a sun's strength is its irradiance (W/m^2)
            obj = bpy.data.objects.new(light["name"], data)
            d = y_to_z.to_3x3() @ mathutils.Vector(light["direction"])
            obj.rotation_euler = d.to_track_quat("-Z", "Y").to_euler()
        else:  # rect: Mitsuba radiance L over area A -> a Blender area light of power pi * L * A
            data = bpy.data.lights.new(light["name"], type="AREA")
            data.shape = "RECTANGLE"
            data.size, data.size_y = light["size"]
            data.energy = math.pi * mean * light["size"][0] * light["size"][1]
            obj = bpy.data.objects.new(light["name"], data)
            u, v, n, c = (mathutils.Vector(x) for x in light["basis"])
            m = mathutils.Matrix.Identity(4)
            for i in range(3):  # Blender area lights emit along their local -Z: columns u, -v, -n
                m[i][0], m[i][1], m[i][2], m[i][3] = u[i], -v[i], -n[i], c[i]
            obj.matrix_world = y_to_z @ m
        data.color = colour
        scene.collection.objects.link(obj)
    print(json.dumps({"ready": True, "materials": materials}), flush=True)
    for line in sys.stdin:
        line = line.strip()
        if not line:
            break
        frame, path = line.split(" ", 1)
        t, c = time.perf_counter(), time.process_time()
        scene.frame_set(int(round(float(frame))))  # posing (armature deform) counts, as pets-usd's does
        scene.render.filepath = path
        bpy.ops.render.render(write_still=True)
        print(json.dumps({"frame": float(frame), "seconds": time.perf_counter() - t, "cpu": time.process_time() - c}), flush=True)
    return 0


class CyclesWorker:
    """The bpy-venv worker process, set up once and asked for frames between the other renderers' blocks."""

    def __init__(self, spec: dict, folder: Path):
        folder.mkdir(parents=True, exist_ok=True)
        spec_path = folder / "cycles_spec.json"
        spec_path.write_text(json.dumps(spec))
        self.log = open(folder / "cycles_worker.log", "w")
        self.proc = subprocess.Popen([str(BLENDER_PY), __file__, "--cycles-worker", str(spec_path)],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.log, text=True)
        self.materials = self._read("ready").get("materials", {})

    def _read(self, key: str) -> dict:
        for line in self.proc.stdout:
            line = line.strip()
            if line.startswith("{"):
                msg = json.loads(line)
                if key in msg:
                    return msg
        raise RuntimeError(f"the Cycles worker stopped (see {self.log.name})")

    def render(self, frame: float, path: Path) -> tuple[float, float]:
        """(wall seconds, process CPU seconds) of posing, rendering and writing one frame."""
        self.proc.stdin.write(f"{frame} {path}\n")
        self.proc.stdin.flush()
        msg = self._read("seconds")
        return float(msg["seconds"]), float(msg["cpu"])

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.stdin.write("\n")
            self.proc.stdin.flush()
            self.proc.wait(timeout=60)
        self.log.close()


# --------------------------------------------------------------------------- the shot


def build_shot(folder: Path, num_frames: int, seed: int = 7) -> tuple[Path, str]:
    """A cat walking across a procedural room with a ceiling; returns (shot path, how the motion was made)."""
    import numpy as np

    from pets_usd.core.motion import Motion
    from pets_usd.core.species.template import default_cat
    from pets_usd.synth.rooms import RoomConfig, generate_room, write_scene
    from pets_usd.usd.animation import write_animation
    from pets_usd.usd.asset import write_cat_asset
    from pets_usd.usd.shot import write_shot
    from pets_usd.usd.stage import CANONICAL

    sys.path.insert(0, str(REPO))
    from tests.render.rooms import add_ceiling

    folder.mkdir(parents=True, exist_ok=True)
    room = generate_room(np.random.default_rng(seed), RoomConfig(size_range=(4.0, 4.5), furniture_range=(3, 4)))
    scene = write_scene(room, folder / "room.usda", force=True)
    add_ceiling(scene, room.size, room.wall_height)
    cat = default_cat()
    asset = write_cat_asset(cat, folder / "cat.usda", force=True)
    try:  # a real generated motion when the default checkpoint is installed
        from pets_usd.generate.sampling import GenerateConfig, generate

        res = generate(scene, asset, folder / "shot.usda", GenerateConfig(samples=1, seconds=num_frames / 30.0),
                       auto_start=True, force=True)
        return Path(res.shot if hasattr(res, "shot") else folder / "shot.usda"), "generated (default checkpoint)"
    except Exception as exc:  # noqa: BLE001 - any failure falls back to the scripted walk, and says so
        how = f"scripted walk (generate unavailable: {str(exc).splitlines()[0][:80]})"
    n = num_frames
    root = np.repeat(np.eye(4)[None], n, 0)
    root[:, 0, 3] = np.linspace(-0.6, 0.6, n)
    yaw = np.pi / 2
    root[:, :3, :3] = [[np.cos(yaw), 0, np.sin(yaw)], [0, 1, 0], [-np.sin(yaw), 0, np.cos(yaw)]]
    so3 = np.zeros((n, cat.skeleton.num_joints, 3))
    names = list(cat.skeleton.names)
    phase = np.linspace(0, 2 * np.pi, n)
    for leg, sign in (("L_shoulder", 1), ("R_hip", 1), ("R_shoulder", -1), ("L_hip", -1)):
        so3[:, names.index(leg), 0] = 0.4 * sign * np.sin(phase)
    motion = Motion(30.0, root, so3, ["walk"] * n)
    anim = write_animation(motion, folder / "anim_walk.usda", cat.skeleton, force=True)
    shot = write_shot(folder / "shot.usda", scene, asset, {"walk": anim}, CANONICAL, 30.0, 0, n - 1, force=True)
    return shot, how


def cycles_spec(shot: Path, scene, res, spp: int) -> dict:
    """What the Cycles worker needs: the shot, pets-usd's camera and rig (world space, stage units)."""
    from pxr import UsdGeom

    lights = []
    for light in scene.rig:
        item = {"name": light.name, "kind": light.kind, "value": [float(x) for x in light.value]}
        if light.kind == "directional":
            item["direction"] = [float(x) for x in light.direction]
        if light.kind == "rect":
            f = light.frame()
            item["size"] = [float(x) for x in light.size]
            item["basis"] = [f[:3, i].tolist() for i in range(4)]
        lights.append(item)
    cam = scene.camera
    return {"shot": str(shot), "res": list(res), "spp": int(spp), "max_depth": int(scene.config.max_depth), "camera": cam.to_world.tolist(), "fov_x": float(cam.fov_x),
            "near": float(cam.near), "far": float(cam.far), "lights": lights,
            "up": "Z" if UsdGeom.GetStageUpAxis(scene.stage) == UsdGeom.Tokens.z else "Y"}


# --------------------------------------------------------------------------- comparison


def psnr(a, b) -> float:
    """PSNR (dB) of two display images in [0, 1]."""
    import numpy as np

    mse = float(np.mean((np.asarray(a, np.float64) - np.asarray(b, np.float64)) ** 2))
    return float("inf") if mse == 0 else 10.0 * math.log10(1.0 / mse)


def _median(xs) -> float:
    import statistics

    return float(statistics.median(xs)) if xs else float("nan")


def denoise_figure(shot: Path, res, frame: float, out: Path) -> dict:
    """PSNR against 256 spp of raw 8 spp, denoised 8 spp and raw 32 spp (one frame, display sRGB at the ground
    truth's automatic exposure), and the same in linear RGB."""
    import numpy as np
    from pxr import Usd

    from pets_usd.render.colour import to_display
    from pets_usd.render.denoise import denoise
    from pets_usd.render.exposure import key_exposure
    from pets_usd.render.outputs import write_png
    from pets_usd.render.scene import SceneConfig, StageScene
    from pets_usd.render.variant import activate_variant

    mi = activate_variant("auto")
    stage = Usd.Stage.Open(str(shot))
    images = {}
    for spp in (8, 32, 256):
        scene = StageScene(stage, SceneConfig(res[0], res[1], spp, auto_camera=True, aovs=True), [frame], mi)
        scene.set_time(frame)
        layers = scene.render_layers(seed=1 + spp)
        images[f"raw {spp} spp"] = layers["beauty"][..., :3]
        if spp == 8:
            images["denoised 8 spp"] = denoise(layers["beauty"], layers["albedo"], layers["normal"])[..., :3]
    truth = images.pop("raw 256 spp")
    stops = key_exposure(truth)
    shown = {k: to_display(v, exposure=stops) for k, v in images.items()}
    truth_shown = to_display(truth, exposure=stops)
    out.mkdir(parents=True, exist_ok=True)
    row = np.concatenate([truth_shown] + [shown[k] for k in ("raw 8 spp", "denoised 8 spp", "raw 32 spp")], axis=1)
    write_png(out / "denoise_compare.png", np.round(row * 255).astype(np.uint8), force=True)
    scale = float(truth.max())
    return {k: {"psnr_display_db": psnr(shown[k], truth_shown),
                "psnr_linear_db": psnr(images[k] / scale, truth / scale)} for k in ("raw 8 spp", "denoised 8 spp", "raw 32 spp")}


# --------------------------------------------------------------------------- main


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--res", default="384x256", help="WxH (default 384x256)")
    ap.add_argument("--spp", type=int, default=32, help="samples per pixel (default 32)")
    ap.add_argument("--frames", type=int, default=6, help="frames per block (default 6)")
    ap.add_argument("--rounds", type=int, default=2, help="interleaved rounds of the three renderers (default 2)")
    ap.add_argument("--out", help="keep the shot and frames here (default: a temporary folder)")
    ap.add_argument("--no-cycles", action="store_true", help="skip Blender Cycles")
    ap.add_argument("--shot", help="render this shot instead of building one (a cat walking in a room with a ceiling)")
    ap.add_argument("--no-denoised", action="store_true", help="skip the denoised preview line")
    ap.add_argument("--denoise-figure", action="store_true", help="also measure denoising against a 256 spp ground truth")
    ap.add_argument("--cycles-worker", metavar="SPEC", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.cycles_worker:
        return cycles_worker(args.cycles_worker)

    import numpy as np
    from pxr import Usd

    from pets_usd.render import RenderSettings, render_stage
    from pets_usd.render.colour import to_display
    from pets_usd.render.outputs import read_image
    from pets_usd.render.scene import SceneConfig, StageScene
    from pets_usd.render.variant import activate_variant

    res = tuple(int(x) for x in args.res.split("x"))
    folder = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bench_render_"))
    shot, how = (Path(args.shot), "given") if args.shot else build_shot(folder / "shot", args.frames)
    stage = Usd.Stage.Open(str(shot))
    s0 = float(stage.GetStartTimeCode())
    times = [s0 + i for i in range(args.frames)]
    mi = activate_variant("auto")
    print(f"shot: {shot} ({how}); {res[0]}x{res[1]}, {args.spp} spp, {args.frames} frames x {args.rounds} rounds; "
          f"{os.cpu_count()} CPUs; mitsuba {mi.variant()}")
    bare = StageScene(stage, SceneConfig(res[0], res[1], args.spp, auto_camera=True), times, mi)
    print(f"lighting: {'interior' if bare.indoor else 'outdoor'} rig, {len(bare.rig)} lights "
          f"({', '.join(f'{x.name}:{x.kind}' for x in bare.rig)})")
    cycles = None
    if args.no_cycles:
        print("blender cycles: skipped (--no-cycles)")
    elif not BLENDER_PY.exists():
        print(f"blender cycles: skipped: {BLENDER_PY} missing (make bench-cycles-venv)")
    else:
        cycles = CyclesWorker(cycles_spec(shot, bare, res, args.spp), folder / "cycles")

    # Wall seconds and process CPU seconds (every thread of the renderer's process) per frame; CPU time
    # is the steadier figure where other jobs share the cores.
    keys = ("pets-usd", "pets-usd loop", "pets-usd denoised loop", "bare mitsuba", "cycles")
    wall = {k: [] for k in keys}
    cpu = {k: [] for k in keys}
    last = {}
    for r in range(args.rounds):
        settings = RenderSettings(width=res[0], height=res[1], spp=args.spp, frames=(times[0], times[-1]),
                                  auto_camera=True, formats=("exr",), denoise=False, force=True, name="pets")
        got = render_stage(shot, folder / "pets", settings)
        wall["pets-usd"] += got.frame_seconds[1:]
        wall["pets-usd loop"] += got.loop_seconds[1:]
        cpu["pets-usd loop"] += got.loop_cpu_seconds[1:]
        last["pets-usd"] = got.exr
        if not args.no_denoised:
            den = render_stage(shot, folder / "pets_denoised", RenderSettings(
                width=res[0], height=res[1], spp=args.spp, frames=(times[0], times[-1]), auto_camera=True,
                formats=("png",), denoise=True, force=True, name="pets"))
            wall["pets-usd denoised loop"] += den.loop_seconds[1:]
            cpu["pets-usd denoised loop"] += den.loop_cpu_seconds[1:]
        for i, _ in enumerate(times):
            t, c = time.perf_counter(), time.process_time()
            img = np.array(mi.render(bare.scene, seed=i, spp=args.spp), dtype=np.float32)
            if i:
                wall["bare mitsuba"].append(time.perf_counter() - t)
                cpu["bare mitsuba"].append(time.process_time() - c)
        last["bare"] = img
        line = (f"round {r + 1}: pets-usd {_median(got.loop_seconds[1:]):.3f} s ({_median(got.loop_cpu_seconds[1:]):.3f} CPU-s), "
                f"bare {_median(wall['bare mitsuba'][-len(times) + 1:]):.3f} s ({_median(cpu['bare mitsuba'][-len(times) + 1:]):.3f} CPU-s)")
        if cycles is not None:
            block = [cycles.render(t, folder / "cycles" / f"cycles.{int(t):04d}.exr") for t in times]
            wall["cycles"] += [x[0] for x in block[1:]]
            cpu["cycles"] += [x[1] for x in block[1:]]
            line += f", cycles {_median([x[0] for x in block[1:]]):.3f} s ({_median([x[1] for x in block[1:]]):.3f} CPU-s)"
        print(line + " per frame", flush=True)
    if cycles is not None:
        cycles.close()

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    W = {k: _median(v) for k, v in wall.items()}
    C = {k: _median(v) for k, v in cpu.items()}
    n = len(wall["pets-usd loop"])
    print(f"per frame, median of {n} frames (wall s | process CPU s); load average at the end {load:.1f} on {os.cpu_count()} CPUs")
    print(f"pets-usd, update+render {W['pets-usd']:.3f} |   -    (skinned points and normals written, params.update(), mi.render)")
    print(f"pets-usd, whole loop    {W['pets-usd loop']:.3f} | {C['pets-usd loop']:.3f}  (plus posing and EXR writing, overlapped)")
    if not args.no_denoised:
        print(f"pets-usd, denoised      {W['pets-usd denoised loop']:.3f} | {C['pets-usd denoised loop']:.3f}  (plus the AOV pass, OIDN and PNG writing)")
    print(f"bare mitsuba (static)   {W['bare mitsuba']:.3f} | {C['bare mitsuba']:.3f}  (mi.render of the same scene, no update)")
    b, bc = W["bare mitsuba"], C["bare mitsuba"]
    print(f"ratio pets-usd / bare mitsuba: whole loop {W['pets-usd loop'] / b:.2f}x wall, {C['pets-usd loop'] / bc:.2f}x CPU "
          f"(update+render {W['pets-usd'] / b:.2f}x wall"
          + (f"; denoised preview {W['pets-usd denoised loop'] / b:.2f}x wall, {C['pets-usd denoised loop'] / bc:.2f}x CPU)" if not args.no_denoised else ")"))
    if cycles is not None:
        c, cc = W["cycles"], C["cycles"]
        print(f"blender cycles          {c:.3f} | {cc:.3f}  (CPU device; frame_set + render + EXR writing)")
        print(f"ratio cycles / pets-usd whole loop: {c / W['pets-usd loop']:.2f}x wall, {cc / C['pets-usd loop']:.2f}x CPU"
              + (f"; vs the denoised preview {c / W['pets-usd denoised loop']:.2f}x wall, {cc / C['pets-usd denoised loop']:.2f}x CPU"
                 if not args.no_denoised else ""))
        print(f"cycles materials: {cycles.materials}")
        # Outputs: the last frame of each, displayed (sRGB) at one exposure; Cycles scaled to Mitsuba's mean.
        mit = read_image(last["pets-usd"][-1])[..., :3]
        cyc_path = folder / "cycles" / f"cycles.{int(times[-1]):04d}.exr"
        cyc = read_image(cyc_path)[..., :3]
        ratio = float(mit.mean() / max(cyc.mean(), 1e-12))
        from pets_usd.render.exposure import key_exposure

        stops = key_exposure(mit)
        a, bb = to_display(mit, exposure=stops), to_display(cyc * ratio, exposure=stops)
        print(f"outputs (frame {int(times[-1])}): mean RGB mitsuba {np.round(mit.mean((0, 1)), 4).tolist()}, cycles "
              f"{np.round(cyc.mean((0, 1)), 4).tolist()} (mitsuba/cycles {ratio:.2f}); PSNR of the displayed frames "
              f"after matching means {psnr(a, bb):.1f} dB; as rendered {psnr(a, to_display(cyc, exposure=stops)):.1f} dB")
        from pets_usd.render.outputs import write_png

        raw = to_display(cyc, exposure=stops)
        write_png(folder / "mitsuba_vs_cycles.png", np.round(np.concatenate([a, raw, bb], axis=1) * 255).astype(np.uint8), force=True)
        print(f"side by side (pets-usd | cycles at the same exposure | cycles scaled to the same mean): {folder / 'mitsuba_vs_cycles.png'}")
    if args.denoise_figure:
        fig = denoise_figure(shot, res, times[len(times) // 2], folder / "denoise")
        for k, v in fig.items():
            print(f"denoise: {k:15s} PSNR vs 256 spp {v['psnr_display_db']:.2f} dB displayed, {v['psnr_linear_db']:.2f} dB linear")
        print(f"denoise strip (256 | raw 8 | denoised 8 | raw 32): {folder / 'denoise' / 'denoise_compare.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
