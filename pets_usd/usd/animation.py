"""Animation layers: a SkelAnimation and the root trajectory, as overs on the asset.

```
over "Cat"                      root trajectory: xformOp:translate, xformOp:orient (time-sampled),
                                and, on non-canonical stages, static xformOp:scale:units and
                                xformOp:rotateX:upAxis converting the Y-up metre asset
    over "Skel"                 rel skel:animationSource = </Cat/Motion>
    def SkelAnimation "Motion"  joints, translations/rotations/scales, PetsBehaviorAPI
                                (pets:behavior, a sample where the label changes), PetsProvenanceAPI
```
Frame ``i`` of a motion is time code ``start + i``; ``timeCodesPerSecond`` is its fps.
Time samples are written at the Sdf level inside one ``Sdf.ChangeBlock``, which is
what makes long animations fast (see benchmarks/bench_authoring.py).

Authoring is sparse, the idea of ``UsdUtils.SparseValueWriter``: a channel whose value is
the same at every frame (the joint translations and scales always, the root ops of a pet
that stays put, the rotations of a frozen pose, a single behaviour label) is written once
as its default instead of at every time code; every other channel is sampled at every
frame. Composed values are identical at every time code (a default holds at all times).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt

from pets_usd.core.errors import InputError
from pets_usd.core.geometry.rotations import axis_angle_to_quaternion, matrix_to_quaternion, quaternion_to_axis_angle
from pets_usd.core.motion import Motion
from pets_usd.core.species.quad import Skeleton
from pets_usd.usd.schema import ATTR_BEHAVIOR, BEHAVIOR_API, Provenance, apply_provenance, np_matrix
from pets_usd.usd.stage import CANONICAL, StageFrame, save_stage, set_stage_metadata

ANIM_PRIM = "Motion"
OP_TRANSLATE = "xformOp:translate"
OP_ORIENT = "xformOp:orient"
OP_UNITS = "xformOp:scale:units"
OP_UP = "xformOp:rotateX:upAxis"


def set_time_samples(layer: Sdf.Layer, attr_path: Sdf.Path, times: np.ndarray, values: list) -> None:
    """Author many time samples of one attribute at the Sdf level (call inside an Sdf.ChangeBlock)."""
    for t, v in zip(times, values):
        layer.SetTimeSample(attr_path, float(t), v)


def author_channel(layer: Sdf.Layer, spec: Sdf.AttributeSpec, times: np.ndarray, values: np.ndarray, to_vt) -> bool:
    """Author one channel sparsely: its default when ``values`` [T, ...] is constant, else a sample per frame.

    ``to_vt`` converts one frame's value (``values[i]``) to what USD stores. Returns True when
    time samples were written. Call inside an ``Sdf.ChangeBlock``.
    """
    values = np.asarray(values)
    if len(values) and (values == values[0]).all():
        spec.default = to_vt(values[0])
        return False
    set_time_samples(layer, spec.path, times, [to_vt(v) for v in values])
    return True


def _attr_spec(prim: Sdf.PrimSpec, name: str, type_name, variability=Sdf.VariabilityVarying) -> Sdf.AttributeSpec:
    return Sdf.AttributeSpec(prim, name, type_name, variability)


def _root_ops(motion: Motion, frame: StageFrame) -> tuple[np.ndarray, np.ndarray]:
    """Stage-frame root translations [T, 3] and orientations [T, 4] (w, x, y, z)."""
    pose = frame.rigid_to_stage(motion.root)
    return pose[:, :3, 3], matrix_to_quaternion(pose[:, :3, :3])


def write_animation(
    motion: Motion,
    path: str | os.PathLike,
    skeleton: Skeleton,
    frame: StageFrame = CANONICAL,
    prim_name: str = "Cat",
    provenance: Provenance | None = None,
    force: bool = False,
    start_time: float = 0.0,
) -> Path:
    """Write ``motion`` as an animation layer of overs onto the asset's ``/<prim_name>``.

    Args:
        motion: canonical-frame motion whose joints follow ``skeleton``.
        path: output layer; refused if it exists unless ``force``.
        skeleton: the asset's skeleton (joint tokens and rest translations).
        frame: the target stage's axes and units (the root ops convert to them).
        prim_name: name of the SkelRoot prim the layer composes onto.
        provenance: recorded with PetsProvenanceAPI on the SkelAnimation.
        start_time: time code of the first frame.
    """
    if motion.num_joints != skeleton.num_joints:
        raise ValueError(f"motion has {motion.num_joints} joints, skeleton {skeleton.num_joints}")
    layer = Sdf.Layer.CreateAnonymous(".usda")
    times = start_time + np.arange(motion.num_frames, dtype=np.float64)
    root_path = Sdf.Path(f"/{prim_name}")
    anim_path = root_path.AppendChild(ANIM_PRIM)
    quats = axis_angle_to_quaternion(motion.so3).astype(np.float32)[..., [1, 2, 3, 0]]  # Vt layout: (x, y, z, w)
    local_t = np.ascontiguousarray(skeleton.local_rest_translations(), dtype=np.float32)
    trans, orient = _root_ops(motion, frame)
    with Sdf.ChangeBlock():
        root = Sdf.CreatePrimInLayer(layer, root_path)
        root.specifier = Sdf.SpecifierOver
        ops = [OP_TRANSLATE, OP_ORIENT]
        t_attr = _attr_spec(root, OP_TRANSLATE, Sdf.ValueTypeNames.Double3)
        o_attr = _attr_spec(root, OP_ORIENT, Sdf.ValueTypeNames.Quatd)
        author_channel(layer, t_attr, times, trans, lambda v: Gf.Vec3d(*v.tolist()))
        author_channel(layer, o_attr, times, orient, lambda q: Gf.Quatd(*q.tolist()))
        if frame.meters_per_unit != 1.0:
            ops.append(OP_UNITS)
            s = 1.0 / frame.meters_per_unit
            _attr_spec(root, OP_UNITS, Sdf.ValueTypeNames.Double3).default = Gf.Vec3d(s, s, s)
        if frame.up_axis == "Z":
            ops.append(OP_UP)
            _attr_spec(root, OP_UP, Sdf.ValueTypeNames.Double).default = 90.0
        _attr_spec(root, "xformOpOrder", Sdf.ValueTypeNames.TokenArray, Sdf.VariabilityUniform).default = Vt.TokenArray(ops)

        skel = Sdf.CreatePrimInLayer(layer, root_path.AppendChild("Skel"))
        skel.specifier = Sdf.SpecifierOver
        skel.SetInfo("apiSchemas", Sdf.TokenListOp.Create(prependedItems=["SkelBindingAPI"]))
        rel = Sdf.RelationshipSpec(skel, "skel:animationSource", custom=False)
        rel.targetPathList.explicitItems = [anim_path]

        anim = Sdf.CreatePrimInLayer(layer, anim_path)
        anim.specifier = Sdf.SpecifierDef
        anim.typeName = "SkelAnimation"
        _attr_spec(anim, "joints", Sdf.ValueTypeNames.TokenArray, Sdf.VariabilityUniform).default = Vt.TokenArray(skeleton.joint_paths)
        tr = _attr_spec(anim, "translations", Sdf.ValueTypeNames.Float3Array)
        ro = _attr_spec(anim, "rotations", Sdf.ValueTypeNames.QuatfArray)
        sc = _attr_spec(anim, "scales", Sdf.ValueTypeNames.Half3Array)
        # The rig's joint translations and unit scales hold for the whole motion: one default each.
        tr.default = Vt.Vec3fArray.FromNumpy(local_t)
        sc.default = Vt.Vec3hArray.FromNumpy(np.ones((skeleton.num_joints, 3), dtype=np.float16))
        author_channel(layer, ro, times, quats, Vt.QuatfArray.FromNumpy)
        if motion.labels is not None:
            beh = _attr_spec(anim, ATTR_BEHAVIOR, Sdf.ValueTypeNames.Token)
            beh.custom = False
            if len(set(motion.labels)) == 1:
                beh.default = motion.labels[0]
            else:  # tokens hold their value: a sample where the label changes
                prev = None
                for t, label in zip(times, motion.labels):
                    if label != prev:
                        layer.SetTimeSample(beh.path, float(t), label)
                        prev = label
    stage = Usd.Stage.Open(layer)
    anim_prim = stage.GetPrimAtPath(anim_path)
    if motion.labels is not None:
        anim_prim.ApplyAPI(BEHAVIOR_API)
    apply_provenance(anim_prim, provenance or Provenance())
    set_stage_metadata(stage, frame, default_prim=str(root_path), fps=motion.fps, start=times[0], end=times[-1],
                       comment="pets-usd animation layer")
    return save_stage(stage, path, force)


def _find_root(stage: Usd.Stage, prim_path: str | None, source: str) -> Usd.Prim:
    if prim_path:
        prim = stage.GetPrimAtPath(prim_path)
        if not prim:
            raise InputError(source, f"no prim at {prim_path}")
        return prim
    default = stage.GetDefaultPrim()
    candidates = [default] if default else []
    candidates += [p for p in stage.Traverse() if p.IsA(UsdSkel.Root)]
    for prim in candidates:
        if prim.IsA(UsdSkel.Root):
            return prim
    raise InputError(source, "no SkelRoot prim found")


def _motion_times(stage: Usd.Stage, root: Usd.Prim, anim: UsdSkel.Animation) -> list:
    """The frames of a (sparsely authored) motion: every time code any channel is sampled at.

    A constant channel is a default, so the frames are the union of the varying channels'
    samples; a motion with no varying channel spans the stage's start..end time codes.
    """
    attrs = [anim.GetRotationsAttr(), anim.GetTranslationsAttr(), anim.GetScalesAttr()]
    attrs += [a for a in root.GetAttributes() if a.GetName().startswith("xformOp:")]
    times = sorted({t for a in attrs if a for t in a.GetTimeSamples()})
    if times:
        return times
    if stage.HasAuthoredTimeCodeRange() and stage.GetEndTimeCode() > stage.GetStartTimeCode():
        return [float(t) for t in np.arange(stage.GetStartTimeCode(), stage.GetEndTimeCode() + 0.5)]
    return [Usd.TimeCode.Default()]


def read_animation(path_or_stage, prim_path: str | None = None, skeleton: Skeleton | None = None) -> Motion:
    """Read the motion of a SkelRoot on a composed stage, in the canonical frame.

    Args:
        path_or_stage: a stage, or a file (an animation layer over its asset, or a shot).
        prim_path: the SkelRoot; default: the defaultPrim or the first SkelRoot.
        skeleton: joint order of the result; default: the bound Skeleton's joints.
    """
    from pets_usd.usd.asset import open_stage

    stage = path_or_stage if isinstance(path_or_stage, Usd.Stage) else open_stage(path_or_stage)
    source = stage.GetRootLayer().identifier
    frame = StageFrame.from_stage(stage)
    root = _find_root(stage, prim_path, source)
    cache = UsdSkel.Cache()
    skel_root = UsdSkel.Root(root)
    if not skel_root:
        raise InputError(source, f"{root.GetPath()} is not a SkelRoot")
    cache.Populate(skel_root, Usd.TraverseInstanceProxies())
    skel_prims = [p for p in Usd.PrimRange(root, Usd.TraverseInstanceProxies()) if p.IsA(UsdSkel.Skeleton)]
    if not skel_prims:
        raise InputError(source, f"{root.GetPath()}: no Skeleton")
    skel_query = cache.GetSkelQuery(UsdSkel.Skeleton(skel_prims[0]))
    anim_query = skel_query.GetAnimQuery()
    if not anim_query:
        raise InputError(source, f"{skel_prims[0].GetPath()}: no skel:animationSource bound")
    anim = UsdSkel.Animation(anim_query.GetPrim())
    anim_joints = [str(t) for t in anim.GetJointsAttr().Get() or []]
    tokens = [str(t) for t in skel_query.GetJointOrder()] if skeleton is None else skeleton.joint_paths
    missing = [t for t in tokens if t not in anim_joints]
    if missing:
        raise InputError(source, f"{anim.GetPath()}: animation lacks joints {missing[:3]}")
    order = np.array([anim_joints.index(t) for t in tokens])
    rot_attr = anim.GetRotationsAttr()
    times = _motion_times(stage, root, anim)
    xformable = UsdGeom.Xformable(root)
    quats = np.stack([np.asarray(rot_attr.Get(t), dtype=np.float64) for t in times])[:, order][..., [3, 0, 1, 2]]
    so3 = quaternion_to_axis_angle(quats)
    pose = np.stack([np_matrix(xformable.ComputeLocalToWorldTransform(t)) for t in times])
    # The root's ops include the static unit/axis conversion: undo it to get the canonical pose.
    root_pose = frame.stage_to_canonical() @ pose
    root_pose[:, 3, :] = [0, 0, 0, 1]
    labels = None
    beh = anim.GetPrim().GetAttribute(ATTR_BEHAVIOR)
    if beh and beh.HasAuthoredValue():
        labels = [str(beh.Get(t)) for t in times]
    fps = stage.GetTimeCodesPerSecond()
    return Motion(fps, root_pose, so3, labels)
