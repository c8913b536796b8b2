"""A USD stage as a Mitsuba scene, built once and updated per time code.

:class:`StageScene` converts meshes (triangulated, GeomSubset materials, st,
normals, displayColor), UsdPreviewSurface materials, UsdLux lights and the
camera into one ``mi.Scene``. :meth:`StageScene.set_time` then writes only what
changes (posed vertex positions and normals of deforming or moving meshes, the
camera, a fill light that follows it) through ``mi.traverse`` + ``params.update()``;
nothing is reloaded. :meth:`StageScene.pose` computes a frame's arrays without
touching Mitsuba, so the next frame can be posed while this one renders.

Stages without UsdLux lights get the automatic rig of :mod:`pets_usd.render.rig`:
indoors (:mod:`pets_usd.render.enclosure`) area lights under the ceiling and a
camera-side fill, outdoors a key and a sky.
"""

from __future__ import annotations

import dataclasses
import logging
import warnings
from dataclasses import dataclass, field

import numpy as np
from pxr import Usd, UsdGeom, UsdSkel

from pets_usd.render.camera import CameraPose, FramingConfig, camera_varies, follow_path, frame_path, usd_camera
from pets_usd.render.enclosure import Enclosure, detect_enclosure
from pets_usd.render.lights import light_dict, light_updates, stage_lights
from pets_usd.render.rig import RigLight, fill_light, interior_rig, outdoor_rig
from pets_usd.render.materials import TextureCache, emitter_for, read_preview_surface, surface_bsdf
from pets_usd.render.meshes import TRAVERSAL, RenderMesh, collect_meshes
from pets_usd.usd.stage import StageFrame

log = logging.getLogger(__name__)


@dataclass
class SceneConfig:
    """What :class:`StageScene` builds.

    Attributes:
        width, height: image size in pixels.
        spp: samples per pixel.
        max_depth: path length of the ``path`` integrator (bounces + 1).
        camera: a UsdGeom.Camera path; None takes the stage's first camera, or
            frames automatically when it has none.
        auto_camera: frame every SkelRoot's whole path over ``frame_times``
            (the whole stage when there is no SkelRoot), ignoring stage cameras.
        framing: placement of the automatic camera.
        light_strength: multiplier of the automatic light rig (stages without lights).
        aovs: also render albedo and shading-normal AOVs, for the denoiser. The pixel
            filter is then a one-pixel box: Open Image Denoise removes noise that is
            independent from pixel to pixel, and Mitsuba's default Gaussian (radius 2 px)
            spreads each sample over its neighbours, which OIDN then keeps as detail
            (measured on an interior at 8 spp: +1.3 dB over raw with the Gaussian, +10.8 dB
            with the box).
    """

    width: int = 320
    height: int = 240
    spp: int = 16
    max_depth: int = 4
    camera: str | None = None
    auto_camera: bool = False
    framing: FramingConfig = field(default_factory=FramingConfig)
    light_strength: float = 1.0
    aovs: bool = False


#: scene key of the shape group that holds the meshes that never move (emitting ones excepted)
STATIC_GROUP = "static_group"
#: scene key of the shape group that holds the moving meshes (emitting ones excepted)
DYNAMIC_GROUP = "dynamic_group"
#: put the moving meshes in a shape group of their own (see :class:`StageScene`)
_GROUP_DYNAMIC = True

#: Mitsuba ``aov`` integrator channels (after its RGBA): albedo RGB, shading normal XYZ
AOV_SPEC = "albedo:albedo,nn:sh_normal"
#: samples per pixel of the AOV pass (anti-aliased edges; the denoiser prefilters what noise is left)
AOV_SPP = 4


def _float_array(mi, a: np.ndarray):
    """A flat float32 buffer of the active variant (Dr.Jit dynamic array even in scalar variants)."""
    flat = np.ascontiguousarray(a, dtype=np.float32).reshape(-1)
    if mi.variant().startswith("scalar"):
        import drjit as dr

        return dr.scalar.ArrayXf(flat)
    return mi.Float(flat)


def _uint_array(mi, a: np.ndarray):
    flat = np.ascontiguousarray(a, dtype=np.uint32).reshape(-1)
    if mi.variant().startswith("scalar"):
        import drjit as dr

        return dr.scalar.ArrayXu(flat)
    return mi.UInt32(flat)


def _mitsuba_mesh(mi, mesh: RenderMesh, positions: np.ndarray, normals: np.ndarray | None, bsdf: dict, emitter: dict | None):
    props = mi.Properties()
    props["bsdf"] = mi.load_dict(bsdf)
    if emitter is not None:
        props["emitter"] = mi.load_dict(emitter)
    m = mi.Mesh(mesh.name, mesh.vertex_count, len(mesh.triangles), props, normals is not None, mesh.uvs is not None)
    params = mi.traverse(m)
    params["vertex_positions"] = _float_array(mi, positions)
    params["faces"] = _uint_array(mi, mesh.triangles)
    if normals is not None:
        params["vertex_normals"] = _float_array(mi, normals)
    if mesh.uvs is not None:
        params["vertex_texcoords"] = _float_array(mi, mesh.uvs)
    params.update()
    if mesh.colors is not None:
        m.add_attribute("vertex_color", 3, _float_array(mi, np.clip(mesh.colors, 0.0, None)))
    return m


def subject_bounds(meshes: list[RenderMesh], times: list[float], stage: Usd.Stage) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """World box of every SkelRoot's meshes over ``times`` (all meshes when there is none)."""
    roots = [str(p.GetPath()) for p in stage.Traverse(TRAVERSAL) if p.IsA(UsdSkel.Root)]
    chosen = [m for m in meshes if any(m.path == r or m.path.startswith(r + "/") for r in roots)] if roots else []
    if not chosen:
        chosen, roots = meshes, []
    if not chosen:
        return np.full(3, -1.0), np.full(3, 1.0), roots
    if len(times) > 24:
        idx = np.unique(np.linspace(0, len(times) - 1, 24).round().astype(int))
        times = [times[i] for i in idx]
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    posers = {id(m.poser): m.poser for m in chosen}
    for t in times if any(p.varying for p in posers.values()) else times[:1]:
        for p in posers.values():
            pts = p.points(t)
            if len(pts):
                lo, hi = np.minimum(lo, pts.min(0)), np.maximum(hi, pts.max(0))
    return lo, hi, roots


def subject_samples(meshes: list[RenderMesh], roots: list[str], times: list[float], count: int = 48) -> np.ndarray:
    """About ``count`` world points [K, 3] spread over the SkelRoots' meshes and frames (deterministic)."""
    chosen = [m for m in meshes if any(m.path == r or m.path.startswith(r + "/") for r in roots)]
    posers = list({id(m.poser): m.poser for m in chosen}.values())
    if not posers:
        return np.zeros((0, 3))
    frames = [times[i] for i in np.unique(np.linspace(0, len(times) - 1, min(len(times), 6)).round().astype(int))]
    per = max(1, count // (len(frames) * len(posers)))
    out = []
    for t in frames:
        for p in posers:
            pts = p.points(t)
            if len(pts):
                out.append(pts[np.linspace(0, len(pts) - 1, per).round().astype(int)])
                out.append(pts.mean(0, keepdims=True))
    return np.concatenate(out) if out else np.zeros((0, 3))


def subject_track(meshes: list[RenderMesh], roots: list[str], times: list[float], count: int = 48):
    """The SkelRoots' meshes frame by frame: centres [T, 3], bounding-sphere radius and extent along
    ``up`` (medians over the frames, stage units), and about ``count`` sample points per frame."""
    chosen = [m for m in meshes if any(m.path == r or m.path.startswith(r + "/") for r in roots)]
    posers = list({id(m.poser): m.poser for m in chosen}.values())
    centres, radii, points = [], [], []
    for t in times:
        pts = [p.points(t) for p in posers]
        pts = np.concatenate([x for x in pts if len(x)]) if any(len(x) for x in pts) else np.zeros((1, 3))
        lo, hi = pts.min(0), pts.max(0)
        centres.append((lo + hi) / 2.0)
        radii.append(hi - lo)
        points.append(pts[np.linspace(0, len(pts) - 1, min(count, len(pts))).round().astype(int)])
    return np.array(centres), np.median(np.array(radii), axis=0), points


def subject_front(stage: Usd.Stage, roots: list[str], time: float, frame: StageFrame) -> np.ndarray:
    """The facing direction (canonical +Z) of the first SkelRoot in world space, or a default."""
    axes = frame.axis_matrix()[:3, :3]
    front = axes @ np.array([0.0, 0.0, 1.0])
    if roots:
        m = np.array(UsdGeom.Xformable(stage.GetPrimAtPath(roots[0])).ComputeLocalToWorldTransform(Usd.TimeCode(time)))
        front = front @ m[:3, :3]
    return front


def _sampler(spp: int) -> dict:
    """Low-discrepancy samples when ``spp`` is a power of two (exactly ``spp`` of them), else independent ones."""
    kind = "ldsampler" if spp & (spp - 1) == 0 else "independent"
    return {"type": kind, "sample_count": spp}


class StageScene:
    """One Mitsuba scene for a USD stage, posed per time code.

    Example:
        >>> # scene = StageScene(stage, SceneConfig(32, 24, 4), [0.0, 1.0]); scene.set_time(1.0)
        >>> # img = scene.render(seed=1)   # float32 [24, 32, 4], linear RGBA
    """

    def __init__(self, stage: Usd.Stage, config: SceneConfig, times: list[float], mi=None):
        import mitsuba

        self.mi = mi = mi or mitsuba
        self.stage = stage
        self.config = config
        self.times = list(times)
        t0 = self.times[0]
        self.frame = StageFrame.from_stage(stage)
        self.up = self.frame.axis_matrix()[:3, :3] @ np.array([0.0, 1.0, 0.0])
        self.meshes = collect_meshes(stage, t0)
        if not self.meshes:
            warnings.warn(f"{stage.GetRootLayer().identifier}: no renderable geometry; the frames show only the background")
        self._positions_cache: dict[int, np.ndarray] = {}
        textures = TextureCache()
        surfaces: dict[str, object] = {}

        scene_dict: dict = {"type": "scene", "integrator": {"type": "path", "max_depth": int(config.max_depth)}}
        # AOVs come from a pass of their own at a few samples (one intersection each): wrapping the
        # path tracer in the aov integrator costs far more (measured 2.6x per frame).
        self._aov_integrator = mi.load_dict({"type": "aov", "aovs": AOV_SPEC}) if config.aovs else None
        shapes: dict = {}
        static: list[str] = []
        self.dynamic: list[RenderMesh] = []
        for mesh in self.meshes:
            surface = None
            if mesh.material is not None:
                key = str(mesh.material.GetPath())
                if key not in surfaces:
                    surfaces[key] = read_preview_surface(mesh.material)
                surface = surfaces[key]
            pts = self._points(mesh, t0)
            pos, nrm = mesh.world_positions(t0, pts), mesh.world_normals(t0, pts)
            bsdf = surface_bsdf(mi, surface, mesh, textures)
            emitter = emitter_for(surface)
            shapes[mesh.name] = _mitsuba_mesh(mi, mesh, pos, nrm, bsdf, emitter)
            if mesh.poser.varying:
                self.dynamic.append(mesh)
            elif emitter is None:
                static.append(mesh.name)
        #: mesh name -> its key prefix in :attr:`params` (a mesh inside a shape group is ``group.name``)
        self.param_prefix: dict[str, str] = {m.name: m.name for m in self.meshes}
        if self.dynamic and static:
            # The still meshes in one instanced shape group, the moving ones in another: Mitsuba 3.9 with
            # Embree rebuilds every BVH of the scene on each params.update(), but a shape group's own
            # Embree scene is built at Embree's medium quality, where the top level (HIGH, spatial
            # splits) costs several times more per triangle (the cat's 39k triangles: see
            # benchmarks/bench_render.py).
            scene_dict[STATIC_GROUP] = {"type": "shapegroup", **{k: shapes.pop(k) for k in static}}
            scene_dict["static_instance"] = {"type": "instance", "shapegroup": {"type": "ref", "id": STATIC_GROUP}}
            for k in static:
                self.param_prefix[k] = f"{STATIC_GROUP}.{k}"
            moving = [m.name for m in self.dynamic if m.name in shapes and shapes[m.name].emitter() is None]
            if _GROUP_DYNAMIC and moving:
                scene_dict[DYNAMIC_GROUP] = {"type": "shapegroup", **{k: shapes.pop(k) for k in moving}}
                scene_dict["dynamic_instance"] = {"type": "instance", "shapegroup": {"type": "ref", "id": DYNAMIC_GROUP}}
                for k in moving:
                    self.param_prefix[k] = f"{DYNAMIC_GROUP}.{k}"
        scene_dict.update(shapes)

        # Camera: explicit path, else the stage's first camera, else automatic framing.
        self.camera_path: str | None = None
        self.camera_dynamic = False
        self._follow: dict[float, CameraPose] = {}
        lo, hi, self.roots = subject_bounds(self.meshes, self.times, stage)
        self.subject_centre = (lo + hi) / 2.0
        if self.roots:
            c, _, _ = subject_track(self.meshes, self.roots, self.times[:1])
            self.subject_centre = c[0]
        self.ray_distance = self._ray_distance_fn(self.roots)
        aspect = config.width / config.height
        if not config.auto_camera:
            from pets_usd.render.camera import stage_cameras

            path = config.camera or next(iter(stage_cameras(stage)), None)
            if path is not None:
                self.camera = usd_camera(stage, path, t0)  # raises when path is no camera
                self.camera_path = path
                self.camera_dynamic = camera_varies(stage, path)
        if self.camera_path is None:
            self.camera = self._auto_camera(aspect, lo, hi)
            self.camera_dynamic = bool(self._follow)

        lights = stage_lights(stage, t0)
        self.light_sources = lights.sources
        self.animated_lights = lights.animated
        self.rig: list[RigLight] = []
        self.enclosure: Enclosure | None = None
        self._fill_follows = False
        if lights.emitters:
            scene_dict.update(lights.emitters)
        else:
            self.rig = self._automatic_rig()
            scene_dict.update({light.name: light.mitsuba(mi) for light in self.rig})
            self._fill_follows = self.camera_dynamic and any(lt.name == "fill" and lt.kind == "rect" for lt in self.rig)
        scene_dict["sensor"] = self._sensor_dict(self.camera)
        try:
            self.scene = mi.load_dict(scene_dict)
        except Exception as exc:  # Mitsuba raises RuntimeError with a long message
            from pets_usd.core.errors import PetsError

            raise PetsError(f"{stage.GetRootLayer().identifier}: Mitsuba could not build the scene: {str(exc).splitlines()[0]}") from exc
        self.params = mi.traverse(self.scene)
        self._time = t0

    # -- construction helpers ------------------------------------------------
    def _points(self, mesh: RenderMesh, time: float) -> np.ndarray:
        key = id(mesh.poser)
        if key not in self._positions_cache:
            self._positions_cache[key] = mesh.poser.points(time)
        return self._positions_cache[key]

    def _sensor_dict(self, cam: CameraPose) -> dict:
        mi, cfg = self.mi, self.config
        return {
            "type": "perspective",
            "fov": float(cam.fov_x),
            "fov_axis": "x",
            "near_clip": float(max(cam.near, 1e-5)),
            "far_clip": float(max(cam.far, cam.near * 10)),
            "to_world": mi.ScalarTransform4f(cam.mitsuba_matrix()),
            "film": {"type": "hdrfilm", "width": int(cfg.width), "height": int(cfg.height), "pixel_format": "rgba",
                     "rfilter": {"type": "box" if cfg.aovs else "gaussian"}},
            "sampler": _sampler(int(cfg.spp)),
        }

    @property
    def indoor(self) -> bool:
        """Whether the automatic rig is the interior one."""
        return self.enclosure is not None and self.enclosure.indoor

    def _automatic_rig(self) -> list[RigLight]:
        """Interior lights when the subject or the camera is enclosed, else the outdoor key and sky."""
        cfg, mpu = self.config, self.frame.meters_per_unit
        eye = self.camera.position
        # Without a SkelRoot the stage's centre may well lie inside a solid: only the camera counts then.
        origins = np.array([self.subject_centre, eye]) if self.roots else np.array([eye])
        self.enclosure = detect_enclosure(self.ray_distance, origins, self.up, mpu)
        if not self.enclosure.indoor:
            return outdoor_rig(self.camera.forward, self.up, cfg.light_strength)
        return interior_rig(self.enclosure, self.ray_distance, self.subject_centre, eye, self._camera_target(self.camera),
                            self.up, mpu, cfg.light_strength, self._behind(self.camera))

    def _camera_target(self, cam: CameraPose) -> np.ndarray:
        """A point the camera looks at: along its view, at the subject's distance."""
        dist = max(float(np.dot(self.subject_centre - cam.position, cam.forward)), 1e-3)
        return cam.position + cam.forward * dist

    def _behind(self, cam: CameraPose) -> float | None:
        """Free space behind the camera (stage units), or None without static geometry."""
        if self.ray_distance is None:
            return None
        t = float(self.ray_distance(cam.position[None], -cam.forward[None])[0])
        return 0.5 * t if np.isfinite(t) else None

    def _fill_at(self, cam: CameraPose) -> RigLight:
        return fill_light(cam.position, self._camera_target(cam), self.up, self.frame.meters_per_unit,
                          self.config.light_strength, self._behind(cam))

    def _auto_camera(self, aspect: float, lo: np.ndarray, hi: np.ndarray) -> CameraPose:
        roots = self.roots
        front = subject_front(self.stage, roots, self.times[0], self.frame)
        ray_distance = self.ray_distance if roots else None
        points = subject_samples(self.meshes, roots, self.times) if roots else None
        framing = self.config.framing
        mpu = self.frame.meters_per_unit
        if roots and framing.follow:
            # Track every whole time code of the range (and the rendered ones), so that the camera at a
            # frame is the same whichever frames are rendered (a contact sheet's or the whole shot's).
            first, last = min(self.times), max(self.times)
            track = sorted(set(np.arange(first, last + 0.5, 1.0).tolist()) | set(self.times))
            centres, extent, per_frame = subject_track(self.meshes, roots, track)
            size = float(np.linalg.norm(extent)) / 2.0
            height = float(np.abs(extent @ np.abs(self.up)))
            cams = follow_path(centres, size, height, front, self.up, aspect, mpu, framing, ray_distance, per_frame)
            self._follow = {float(t): c for t, c in zip(track, cams)}
            return self.camera_at(self.times[0])
        if not roots:  # the whole stage: frame its bounds as they are, no extra context
            framing = dataclasses.replace(framing, min_radius_m=0.0)
        cam = frame_path(lo, hi, front, self.up, aspect, mpu, framing, ray_distance, points)
        cam.source = "auto"
        return cam

    def camera_at(self, time: float) -> CameraPose:
        """The camera at ``time`` (the follow camera's pose, an animated USD camera's, or the fixed one)."""
        if self._follow:
            key = min(self._follow, key=lambda k: abs(k - time))
            return self._follow[key]
        if self.camera_dynamic and self.camera_path is not None:
            return usd_camera(self.stage, self.camera_path, time)
        return self.camera

    def _ray_distance_fn(self, roots: list[str]):
        """``f(origins[N, 3], dirs[N, 3]) -> t[N]`` against the static (non-SkelRoot) meshes, or None."""
        mi = self.mi
        static = {}
        for mesh in self.meshes:
            if any(mesh.path == r or mesh.path.startswith(r + "/") for r in roots):
                continue
            pts = self._points(mesh, self.times[0])
            static[mesh.name] = _mitsuba_mesh(mi, mesh, mesh.world_positions(self.times[0], pts), None,
                                              {"type": "diffuse"}, None)
        if not static:
            return None
        probe = mi.load_dict({"type": "scene", **static})
        vectorised = not mi.variant().startswith("scalar")

        def ray_distance(origins: np.ndarray, dirs: np.ndarray) -> np.ndarray:
            origins, dirs = np.asarray(origins, np.float64), np.asarray(dirs, np.float64)
            if vectorised:
                o = mi.Point3f(*(mi.Float(origins[:, i].astype(np.float32)) for i in range(3)))
                d = mi.Vector3f(*(mi.Float(dirs[:, i].astype(np.float32)) for i in range(3)))
                t = np.asarray(probe.ray_intersect(mi.Ray3f(o, d)).t, dtype=np.float64).reshape(-1)
            else:
                t = np.array([float(probe.ray_intersect(mi.Ray3f(mi.Point3f(*o), mi.Vector3f(*d))).t)
                              for o, d in zip(origins.tolist(), dirs.tolist())])
            return np.where(np.isfinite(t), t, np.inf)

        return ray_distance

    # -- per frame -------------------------------------------------------------
    def pose(self, time: float) -> dict:
        """Everything that changes at ``time``, as arrays (no Mitsuba call: safe on a worker thread).

        Returns:
            ``{mesh name: (positions [V, 3], normals [V, 3] or None)}`` for the moving meshes,
            plus ``"__camera__"``: the camera pose when it moves.
        """
        cache: dict[int, np.ndarray] = {}
        out: dict = {}
        for mesh in self.dynamic:
            key = id(mesh.poser)
            if key not in cache:
                cache[key] = mesh.poser.points(time)
            pts = cache[key]
            if mesh.source_points.max(initial=-1) >= len(pts):
                warnings.warn(f"{mesh.path}: point count changes at time {time}; mesh left as at the first frame")
                continue
            out[mesh.name] = (mesh.world_positions(time, pts), mesh.world_normals(time, pts))
        if self.camera_dynamic:
            out["__camera__"] = self.camera_at(time)
        return out

    def set_time(self, time: float, posed: dict | None = None) -> None:
        """Pose every moving mesh, the camera and animated lights at ``time``; one ``params.update()``.

        Args:
            time: the time code.
            posed: :meth:`pose` of ``time`` when already computed.
        """
        mi, params = self.mi, self.params
        posed = self.pose(time) if posed is None else posed
        changed = False
        for name, value in posed.items():
            if name == "__camera__":
                continue
            pos, nrm = value
            key = self.param_prefix[name]
            params[f"{key}.vertex_positions"] = _float_array(mi, pos)
            if nrm is not None:
                params[f"{key}.vertex_normals"] = _float_array(mi, nrm)
            changed = True
        if "__camera__" in posed:
            self.camera = posed["__camera__"]
            params["sensor.to_world"] = mi.ScalarTransform4f(self.camera.mitsuba_matrix())
            params["sensor.x_fov"] = float(self.camera.fov_x)
            if self._fill_follows:
                fill = self._fill_at(self.camera)
                params["fill.to_world"] = mi.ScalarTransform4f(fill.mitsuba_to_world().tolist())
                params["fill.emitter.radiance.value"] = mi.Color3f(*[float(x) for x in fill.value])
            changed = True
        for key, prim_path in self.animated_lights.items():
            light = light_dict(self.stage, self.stage.GetPrimAtPath(prim_path), time)
            for suffix, value in light_updates(light).items():
                name = f"{key}.{suffix}"
                if suffix == "to_world":
                    params[name] = value
                elif suffix == "position":
                    params[name] = mi.Point3f(*value)
                else:
                    params[name] = mi.Color3f(*value)
            changed = True
        if changed:
            params.update()
        self._time = time

    def render(self, seed: int = 0) -> np.ndarray:
        """Render the current time: linear RGBA float32 [H, W, 4] (the AOVs, when rendered, dropped)."""
        return self.render_layers(seed)["beauty"]

    def render_layers(self, seed: int = 0) -> dict[str, np.ndarray]:
        """Render the current time: ``beauty`` RGBA [H, W, 4], and with :attr:`SceneConfig.aovs`
        ``albedo`` [H, W, 3] and ``normal`` [H, W, 3] (world-space shading normals), float32."""
        mi = self.mi
        img = np.array(mi.render(self.scene, seed=int(seed), spp=int(self.config.spp)), dtype=np.float32)
        out = {"beauty": img[..., :4]}
        if self._aov_integrator is not None:
            spp = min(int(self.config.spp), AOV_SPP)
            aov = np.array(mi.render(self.scene, integrator=self._aov_integrator, seed=int(seed), spp=spp), dtype=np.float32)
            out["albedo"], out["normal"] = aov[..., -6:-3], aov[..., -3:]
        return out
