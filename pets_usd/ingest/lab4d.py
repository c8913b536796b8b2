"""Lab4D exports -> a cat asset, its animation, the scene, a camera and a shot.

Reading and checking the export folder is :mod:`pets_usd.ingest.lab4d_export`; recovering
the rest skeleton and reading the bone files is :mod:`pets_usd.ingest.lab4d_skeleton`; this
module converts (:func:`convert_export`) and writes the layers (:func:`import_lab4d`). The
names of both are re-exported here.

Decisions where Lab4D is silent or the export does not say:

- Axes. The foreground object space is Lab4D's OpenCV-style one: its GL rest skeleton
  (+y up, head +z, left +x) with y and z negated, so y down and head towards -z. The
  real ``cat-pikachu-mesh.obj`` is so (its legs point to +y, its tail to +z), whatever
  its README says. ``object_axes="gl"`` reads an export whose object space is already
  GL (the canonical frame's axes). ``field2cam`` maps into OpenCV cameras;
  the scene (background field) and ``field2world``'s world are OpenCV-like too
  (``world_axes="gl"`` if a world is already y-up); OpenCV -> USD is ``diag(1, -1, -1)``.
- Scale. The export's unit is not metric. Metres per export unit ``s``: ``world_scale``
  when given (the ``--world-scale`` flag, else ``camera.json``'s ``bg_scale``), otherwise
  the rest skeleton's nose-to-tail-base length is made ``body_length`` (0.45 m, a cat).
- Canonical placement. The asset is the export's object space scaled by ``s`` and shifted
  (as the template is) so the lowest paw joint sits at paw height above y = 0; the root
  path absorbs the shift, so world positions are exactly the export's.
- Rest skeleton. Recovered from the export, not assumed: ``t_articulation`` gives each
  bone's posed rotation (which must equal the chain of ``exp(joint_so3)``) and its centre
  (midpoint of the joint and the mean of its children; a leaf's centre is its joint);
  the rest offsets follow by linear least squares over all frames.
- Root. ``object_to_scene = inv(field2cam_bg) @ field2cam_fg`` (then ``field2world``) with
  a background; without one the world is the (assumed static) camera.
- Skin weights. From the Gaussian bones the bone files draw when they hold one ellipsoid per
  joint (fitted exactly, moved to the rest pose through ``t_articulation``); otherwise (no
  bone files, or Lab4D's skeleton drawing of spheres and links) from the recovered skeleton.
- Time. Frame ``i`` of the export is time code ``i`` at ``fps`` (30 unless given); Lab4D's
  absolute frame ids are kept in the animation layer's customLayerData.
"""

from __future__ import annotations

import logging
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from pets_usd.core.axes import CV_TO_GL
from pets_usd.core.config import Skinning, check_choice, check_positive, check_range
from pets_usd.core.errors import InputError
from pets_usd.core.species.quad import CAT_BODY_LENGTH
from pets_usd.ingest.lab4d_export import LAYOUT_MAIN, LAYOUT_PPR, Lab4DExport, detect_layout, read_export  # noqa: F401
from pets_usd.ingest.lab4d_skeleton import (  # noqa: F401  (re-exported: the import path of the whole importer)
    articulation_rotations,
    bone_centre_matrix,
    fit_ellipsoid,
    read_bone_ellipsoids,
    read_skeleton_drawing,
    recover_rest_joints,
)

log = logging.getLogger(__name__)


#: Axes of a Lab4D space: ``cv`` = OpenCV-like (y down), ``gl`` = OpenGL/USD (y up).
Lab4DAxes = Literal["cv", "gl"]


@dataclass
class Lab4DImportConfig:
    """Options of :func:`import_lab4d`; checked on construction.

    Attributes:
        fps: frames per second of the export (Lab4D does not store it; positive).
        body_length: nose-to-tail-base metres used for the scale when no world scale is known (positive).
        world_scale: metres per export unit (positive); overrides camera.json's ``bg_scale`` and ``body_length``.
        object_axes: ``"cv"`` (y down, head -z: Lab4D's object space) or ``"gl"`` (+y up, head +z).
        world_axes: axes of the scene / field2world world: ``"cv"`` (y down) or ``"gl"`` (y up).
        skinning: the asset's skinning method, ``"dqs"`` or ``"lbs"``.
        top_k: influences per vertex (1 to 8).

    Raises:
        ConfigError: a field outside its choices or range (the error names the field).

    Example:
        >>> Lab4DImportConfig(world_axes="up")
        Traceback (most recent call last):
            ...
        pets_usd.core.errors.ConfigError: world_axes 'up': expected one of cv, gl
    """

    fps: float = 30.0
    body_length: float = CAT_BODY_LENGTH
    world_scale: float | None = None
    object_axes: Lab4DAxes = "cv"
    world_axes: Lab4DAxes = "cv"
    skinning: Skinning = "dqs"
    top_k: int = 4

    def __post_init__(self) -> None:
        check_positive("fps", self.fps)
        check_positive("body_length", self.body_length)
        check_positive("world_scale", self.world_scale, optional=True)
        check_choice("object_axes", self.object_axes, Lab4DAxes)
        check_choice("world_axes", self.world_axes, Lab4DAxes)
        check_choice("skinning", self.skinning, Skinning)
        check_range("top_k", self.top_k, 1, 8)


@dataclass
class Lab4DImport:
    """The converted export, canonical frame (Y-up, metres) and USD world axes.

    Attributes:
        template: the asset's CatTemplate (rest mesh, recovered skeleton, weights).
        motion: root poses (canonical -> world) and joint_so3.
        metres_per_unit: the scale used.
        object_to_canonical: [4, 4] similarity from export object space to the asset's frame.
        export_world_to_world: [4, 4] similarity from the export's world (scene or camera
            frame, export units) to the USD world in metres.
        camera: [T, 4, 4] USD camera-to-world, or None.
        weights_from: ``"ellipsoids"`` or ``"skeleton"``.
        rest_residual: RMS bone-centre residual of the rest skeleton fit (export units).
        drawing_error: where the bone file is Lab4D's skeleton drawing, the largest distance
            (fraction of body length) between its joints and the recovered skeleton's at frame 0.
    """

    export: Lab4DExport
    template: object
    motion: object
    metres_per_unit: float
    object_to_canonical: np.ndarray
    export_world_to_world: np.ndarray
    object_to_world_export: np.ndarray
    camera: np.ndarray | None
    weights_from: str
    rest_residual: float
    drawing_error: float | None = None


def _axes(name: Lab4DAxes, what: str) -> np.ndarray:
    check_choice(what, name, Lab4DAxes)
    return np.eye(4) if name == "gl" else CV_TO_GL.copy()


def object_to_world_export(exp: Lab4DExport) -> np.ndarray:
    """[T, 4, 4] object -> export world (``field2world @ inv(field2cam_bg) @ field2cam_fg``; camera without bg)."""
    from pets_usd.core.geometry.se3 import invert_rigid

    if exp.field2cam_bg is None:
        return exp.field2cam_fg.copy()
    out = invert_rigid(exp.field2cam_bg) @ exp.field2cam_fg
    if exp.field2world is not None:
        out = exp.field2world @ out
    return out


def convert_export(exp: Lab4DExport, config: Lab4DImportConfig | None = None, progress: bool = False) -> Lab4DImport:
    """Convert a read export to the canonical frame: skeleton, mesh, weights, motion, camera."""
    from pets_usd.core.geometry.se3 import invert_rigid
    from pets_usd.ingest.meshes import load_mesh_file
    from pets_usd.core.motion import Motion
    from pets_usd.core.species.bones import GaussianBones, gaussian_bones, skinning_weights
    from pets_usd.core.species.quad import canonicalise, quad_from_rest
    from pets_usd.core.species.template import CatTemplate

    config = config or Lab4DImportConfig()
    from pets_usd.core.species.quad import QUAD_PARENTS

    parents = np.array(QUAD_PARENTS)
    rest_obj, resid = recover_rest_joints(exp.t_articulation, exp.joint_so3, parents, str(exp.root))
    a_obj = _axes(config.object_axes, "object_axes")
    a_world = _axes("cv" if exp.field2cam_bg is None else config.world_axes, "world_axes")
    rest_axes = rest_obj @ a_obj[:3, :3].T
    raw = quad_from_rest(rest_axes)
    raw_len = raw.body_length
    if not raw_len > 0:
        raise InputError(exp.root, "the recovered rest skeleton has no positive nose-to-tail length (wrong object axes?)")
    s = config.world_scale or exp.bg_scale or (config.body_length / raw_len)
    canon = canonicalise(rest_axes, body_length=s * raw_len)
    offset = (canon - s * rest_axes).mean(0)  # canonical = s * A_obj x + offset
    skeleton = quad_from_rest(canon)
    k_obj = np.eye(4)
    k_obj[:3, :3] = s * a_obj[:3, :3]
    k_obj[:3, 3] = offset
    w_world = np.diag([s, s, s, 1.0]) @ a_world  # export world -> USD world metres

    # Motion: G_t = W E_t K^-1 (rigid).
    e = object_to_world_export(exp)
    root = w_world @ e @ np.linalg.inv(k_obj)
    root[:, 3] = [0, 0, 0, 1]
    # orthonormalise numerically
    u, _, vt = np.linalg.svd(root[:, :3, :3])
    root[:, :3, :3] = u @ vt
    # joint_so3 are local rotations in object axes; re-express in canonical axes.
    so3 = exp.joint_so3 @ a_obj[:3, :3].T
    motion = Motion(config.fps, root, so3, None)

    meshes = load_mesh_file(exp.rest_mesh)
    pts = np.concatenate([m.points for m in meshes])
    faces = np.concatenate([m.faces + sum(len(mm.points) for mm in meshes[:i]) for i, m in enumerate(meshes)])
    points = pts @ k_obj[:3, :3].T + k_obj[:3, 3]

    weights_from = "skeleton"
    drawing_error = None
    bones = gaussian_bones(skeleton)
    if exp.bone_meshes:
        ell = read_bone_ellipsoids(exp.bone_meshes[0], exp.num_joints)
        if ell is not None:
            centres, rots, radii = ell
            to_obj = np.eye(4) if exp.frame_meshes_space == "object" else invert_rigid(exp.field2cam_fg[0])
            tart = exp.t_articulation[0]
            rest_centres = bone_centre_matrix(parents) @ rest_obj
            c_obj = centres @ to_obj[:3, :3].T + to_obj[:3, 3]
            r_obj = to_obj[:3, :3] @ rots
            c_rest = rest_centres + np.einsum("jba,jb->ja", tart[:, :3, :3], c_obj - tart[:, :3, 3])
            r_rest = np.einsum("jba,jbc->jac", tart[:, :3, :3], r_obj)
            bones = GaussianBones(c_rest @ k_obj[:3, :3].T + k_obj[:3, 3],
                                  np.einsum("ab,jbc->jac", a_obj[:3, :3], r_rest), radii * s)
            weights_from = "ellipsoids"
        else:
            log.info("%s: bone file is not one ellipsoid per joint; weights from the skeleton", exp.bone_meshes[0])
            drawn = read_skeleton_drawing(exp.bone_meshes[0], exp.num_joints)
            if drawn is not None:  # Lab4D's skeleton drawing: check the recovered skeleton against it
                from pets_usd.core.kinematics.skinning import joint_world_positions

                to_space = exp.field2cam_fg[0] if exp.frame_meshes_space == "camera" else np.eye(4)
                p0 = joint_world_positions(quad_from_rest(rest_obj), exp.joint_so3[:1])[0]
                p0 = p0 @ to_space[:3, :3].T + to_space[:3, 3]
                drawing_error = float(np.linalg.norm(p0 - drawn, axis=1).max() / raw_len)
                if drawing_error > 0.02:
                    warnings.warn(f"{exp.bone_meshes[0]}: the drawn skeleton is {drawing_error:.1%} of the body length "
                                  "from the one motion.json gives (axes or layout not as expected?)", stacklevel=2)
    idx, w = skinning_weights(points, bones, top_k=config.top_k)
    normals = np.concatenate([m.normals for m in meshes]) @ a_obj[:3, :3].T
    uv_list = [m.uvs if m.uvs is not None else np.zeros((len(m.points), 2)) for m in meshes]
    template = CatTemplate(skeleton, points, faces.astype(np.int32), normals.astype(np.float32),
                           np.concatenate(uv_list).astype(np.float32), idx, w)

    camera = None
    if exp.field2cam_bg is not None or exp.intrinsics is not None:
        if exp.field2cam_bg is not None:
            cam_to_world_export = invert_rigid(exp.field2cam_bg)
            if exp.field2world is not None:
                cam_to_world_export = exp.field2world @ cam_to_world_export
        else:
            cam_to_world_export = np.repeat(np.eye(4)[None], exp.num_frames, 0)
        # USD camera axes (x right, y up, looking down -z) -> OpenCV camera axes: diag(1, -1, -1)
        camera = w_world @ cam_to_world_export @ CV_TO_GL @ np.diag([1 / s, 1 / s, 1 / s, 1.0])
        camera[:, 3] = [0, 0, 0, 1]
    return Lab4DImport(exp, template, motion, s, k_obj, w_world, e, camera, weights_from, resid, drawing_error)


def _write_camera(path: Path, result: Lab4DImport, fps: float, force: bool) -> Path:
    """A camera layer: ``/Camera`` with time-sampled transform and intrinsics."""
    from pxr import Gf, Sdf, UsdGeom

    from pets_usd.usd.animation import set_time_samples
    from pets_usd.usd.schema import gf_matrix
    from pets_usd.usd.stage import CANONICAL, new_stage, save_stage, set_stage_metadata

    exp = result.export
    t = exp.num_frames
    stage = new_stage()
    cam = UsdGeom.Camera.Define(stage, "/Camera")
    op = cam.AddTransformOp()
    cam.CreateClippingRangeAttr(Gf.Vec2f(0.01, 1000.0))
    cam.CreateProjectionAttr(UsdGeom.Tokens.perspective)
    layer = stage.GetRootLayer()
    times = np.arange(t, dtype=np.float64)
    h_ap = 36.0  # mm; focal length and offsets follow from the pixel intrinsics
    focal = v_ap = h_off = v_off = None
    if exp.intrinsics is not None:
        fx, fy, cx, cy = exp.intrinsics.T
        if exp.raw_size is not None:
            width, height = exp.raw_size
        else:
            width, height = 2 * np.median(cx), 2 * np.median(cy)
        pitch = h_ap / width
        focal = fx * pitch
        v_ap = height * pitch * fx / fy  # keeps fy with one focal length
        h_off = (cx - width / 2) * pitch
        v_off = -(cy - height / 2) * pitch * fx / fy
    series = []
    if focal is not None:
        cam.CreateHorizontalApertureAttr(h_ap)
        series = [(cam.CreateFocalLengthAttr(), focal), (cam.CreateVerticalApertureAttr(), v_ap),
                  (cam.CreateHorizontalApertureOffsetAttr(), h_off), (cam.CreateVerticalApertureOffsetAttr(), v_off)]
    with Sdf.ChangeBlock():
        set_time_samples(layer, op.GetAttr().GetPath(), times, [gf_matrix(m) for m in result.camera])
        for attr, values in series:
            set_time_samples(layer, attr.GetPath(), times, [float(v) for v in values])
    set_stage_metadata(stage, CANONICAL, default_prim="/Camera", fps=fps, start=0, end=t - 1,
                       comment="pets-usd camera from a Lab4D export")
    return save_stage(stage, path, force)


def import_lab4d(export_dir: str | os.PathLike, out_dir: str | os.PathLike, config: Lab4DImportConfig | None = None,
                 force: bool = False, progress: bool = False) -> dict[str, Path]:
    """Import a Lab4D export as USD layers (``pets-usd import lab4d``).

    Writes ``cat.usda`` (asset), ``anim.usda`` (motion), ``scene.usda`` (background mesh,
    when the export has one), ``camera.usda`` (when it has a background or intrinsics) and
    ``shot.usda`` composing them, all in the canonical frame (Y-up, metres). Nothing is left
    behind when any step fails.

    Returns:
        name -> written path.

    Example:
        >>> import_lab4d("logdir/cat-pikachu/export_0000", "pikachu_usd")   # doctest: +SKIP
        {'cat': ..., 'anim': ..., 'shot': ...}
    """
    from tqdm import tqdm

    from pets_usd.core.io import check_writable, rollback_on_error
    from pets_usd.ingest.meshes import load_mesh_file, write_scene_layer
    from pets_usd.usd.animation import write_animation
    from pets_usd.usd.asset import write_cat_asset
    from pets_usd.usd.schema import Provenance
    from pets_usd.usd.shot import write_shot
    from pets_usd.usd.stage import CANONICAL

    config = config or Lab4DImportConfig()
    out_dir = Path(out_dir)
    exp = read_export(export_dir)  # checks everything before any progress is shown
    paths = {"cat": out_dir / "cat.usda", "anim": out_dir / "anim.usda", "shot": out_dir / "shot.usda"}
    if exp.bg_mesh is not None:
        paths["scene"] = out_dir / "scene.usda"
    if exp.field2cam_bg is not None or exp.intrinsics is not None:
        paths["camera"] = out_dir / "camera.usda"
    for p in paths.values():  # refuse before any work
        check_writable(p, force)
    steps = tqdm(total=6, desc="import lab4d", disable=not progress, unit="step")
    steps.update()
    try:
        result = convert_export(exp, config)
    except BaseException:
        steps.close()
        raise
    steps.update()
    scene_meshes = None
    if exp.bg_mesh is not None:
        scene_meshes = load_mesh_file(exp.bg_mesh)
        w = result.export_world_to_world
        sw = np.eye(4) if exp.field2world is None else exp.field2world
        m = w @ sw
        for sm in scene_meshes:
            sm.points = sm.points @ m[:3, :3].T + m[:3, 3]
            if sm.normals is not None:
                sm.normals = sm.normals @ (m[:3, :3] / result.metres_per_unit).T
    out_dir.mkdir(parents=True, exist_ok=True)
    tex = out_dir / "scene_textures"  # write_scene_layer's textures for scene.usda
    try:
        with rollback_on_error([tex]) as written:
            written.append(write_cat_asset(result.template, paths["cat"], skinning=config.skinning, force=force,
                                           source=f"lab4d:{exp.layout}:{exp.root.name}"))
            steps.update()
            prov = Provenance(model_id="lab4d-import", source=str(exp.root.name))
            written.append(write_animation(result.motion, paths["anim"], result.template.skeleton, CANONICAL,
                                           provenance=prov, force=force))
            _record_frame_ids(paths["anim"], exp.frame_ids)
            steps.update()
            if scene_meshes is not None:
                written.append(write_scene_layer(scene_meshes, paths["scene"], CANONICAL, force=force,
                                                 comment=f"Background of the Lab4D export {exp.root.name}"))
                written.extend(tex.iterdir() if tex.is_dir() else ())
            if result.camera is not None:
                written.append(_write_camera(paths["camera"], result, config.fps, force))
            steps.update()
            written.append(write_shot(paths["shot"], paths.get("scene"), paths["cat"], {"lab4d": paths["anim"]},
                                      CANONICAL, config.fps, 0, exp.num_frames - 1, force=force))
            if "camera" in paths:
                _add_camera_to_shot(paths["shot"], paths["camera"])
            steps.update()
    finally:
        steps.close()
    if result.rest_residual > 1e-3 * result.template.skeleton.body_length / result.metres_per_unit:
        warnings.warn(f"{exp.root}: t_articulation centres fit the recovered skeleton with RMS "
                      f"{result.rest_residual:.3g} export units (expected ~0)", stacklevel=2)
    return paths


def _record_frame_ids(path: Path, frame_ids: list[int]) -> None:
    from pxr import Sdf, Vt

    from pets_usd.usd.stage import save_layer

    layer = Sdf.Layer.FindOrOpen(str(path))
    data = dict(layer.customLayerData)
    data["lab4dFrameIds"] = Vt.IntArray([int(i) for i in frame_ids])
    layer.customLayerData = data
    save_layer(layer, path, force=True)


def _add_camera_to_shot(shot: Path, camera: Path) -> None:
    from pxr import Sdf, UsdGeom, Usd

    from pets_usd.usd.stage import relative_asset_path, save_layer

    layer = Sdf.Layer.FindOrOpen(str(shot))
    stage = Usd.Stage.Open(layer)
    prim = UsdGeom.Camera.Define(stage, "/Shot/Camera").GetPrim()
    prim.GetReferences().AddReference(relative_asset_path(camera, shot))
    save_layer(layer, shot, force=True)
