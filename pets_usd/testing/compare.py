"""Compare two USD stages (or layers) up to a float tolerance, time samples included."""

from __future__ import annotations

import difflib
import math
import os
from dataclasses import dataclass

import numpy as np
from pxr import Gf, Sdf, Usd, Vt

_STAGE_METADATA = ("upAxis", "metersPerUnit", "timeCodesPerSecond", "startTimeCode", "endTimeCode", "defaultPrim")


@dataclass(frozen=True)
class StageDifference:
    """Where two stages differ: a prim path, a property (or metadata key), a time code and both values."""

    path: str
    prop: str
    time: float | None
    expected: object
    actual: object
    what: str = "value"

    def __str__(self) -> str:
        at = "" if self.time is None else f" at time {self.time:g}"
        where = f"{self.path}.{self.prop}" if self.prop else self.path
        return f"{where}{at}: {self.what} differs: expected {_short(self.expected)}, got {_short(self.actual)}"


def _short(v, limit: int = 160) -> str:
    s = repr(v)
    return s if len(s) <= limit else s[: limit - 3] + "..."


def _open(x) -> Usd.Stage:
    if isinstance(x, Usd.Stage):
        return x
    if isinstance(x, Sdf.Layer):
        return Usd.Stage.Open(x)
    stage = Usd.Stage.Open(os.fspath(x))
    if stage is None:
        raise ValueError(f"{x}: cannot open as a USD stage")
    return stage


def _as_array(v):
    if isinstance(v, (Vt.Vec3fArray, Vt.Vec3dArray, Vt.Vec2fArray, Vt.FloatArray, Vt.DoubleArray, Vt.QuatfArray,
                      Vt.QuatdArray, Vt.Vec3hArray, Vt.Matrix4dArray, Vt.IntArray, Vt.HalfArray, Vt.Vec4fArray)):
        return np.asarray(v, dtype=np.float64) if not isinstance(v, Vt.Matrix4dArray) else np.array([np.array(m) for m in v])
    if isinstance(v, (Gf.Matrix4d, Gf.Matrix3d, Gf.Vec3d, Gf.Vec3f, Gf.Vec2f, Gf.Vec4f, Gf.Vec3h, Gf.Vec2d)):
        return np.array(v, dtype=np.float64)
    if isinstance(v, (Gf.Quatd, Gf.Quatf, Gf.Quath)):
        return np.array([v.GetReal(), *v.GetImaginary()], dtype=np.float64)
    return None


def values_close(a, b, atol: float, rtol: float) -> bool:
    """Equality of USD values with a float tolerance on numeric types."""
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, rel_tol=rtol, abs_tol=atol) or (math.isnan(a) and math.isnan(b))
    na, nb = _as_array(a), _as_array(b)
    if na is not None and nb is not None:
        return na.shape == nb.shape and bool(np.allclose(na, nb, atol=atol, rtol=rtol, equal_nan=True))
    return a == b


def diff_stages(expected, actual, atol: float = 1e-6, rtol: float = 1e-6, limit: int = 50) -> list[StageDifference]:
    """Differences between two composed stages: metadata, prims, types, schemas, properties, time samples."""
    a, b = _open(expected), _open(actual)
    out: list[StageDifference] = []

    def add(*args, **kw):
        if len(out) < limit:
            out.append(StageDifference(*args, **kw))

    for key in _STAGE_METADATA:
        va = a.GetMetadata(key) if a.HasAuthoredMetadata(key) else None
        vb = b.GetMetadata(key) if b.HasAuthoredMetadata(key) else None
        if not values_close(va, vb, atol, rtol):
            add("/", key, None, va, vb, "stage metadata")
    prims_a = {str(p.GetPath()): p for p in a.TraverseAll()}
    prims_b = {str(p.GetPath()): p for p in b.TraverseAll()}
    for path in sorted(set(prims_a) - set(prims_b)):
        add(path, "", None, "prim", None, "prim presence")
    for path in sorted(set(prims_b) - set(prims_a)):
        add(path, "", None, None, "prim", "prim presence")
    for path in sorted(set(prims_a) & set(prims_b)):
        pa, pb = prims_a[path], prims_b[path]
        if pa.GetTypeName() != pb.GetTypeName():
            add(path, "", None, str(pa.GetTypeName()), str(pb.GetTypeName()), "type")
        if list(pa.GetAppliedSchemas()) != list(pb.GetAppliedSchemas()):
            add(path, "", None, list(pa.GetAppliedSchemas()), list(pb.GetAppliedSchemas()), "applied schemas")
        props_a = {p.GetName(): p for p in pa.GetAuthoredProperties()}
        props_b = {p.GetName(): p for p in pb.GetAuthoredProperties()}
        for name in sorted(set(props_a) ^ set(props_b)):
            add(path, name, None, name in props_a, name in props_b, "property presence")
        for name in sorted(set(props_a) & set(props_b)):
            qa, qb = props_a[name], props_b[name]
            if isinstance(qa, Usd.Relationship) or isinstance(qb, Usd.Relationship):
                ta = [str(t) for t in qa.GetTargets()] if isinstance(qa, Usd.Relationship) else None
                tb = [str(t) for t in qb.GetTargets()] if isinstance(qb, Usd.Relationship) else None
                if ta != tb:
                    add(path, name, None, ta, tb, "targets")
                continue
            if qa.GetTypeName() != qb.GetTypeName():
                add(path, name, None, str(qa.GetTypeName()), str(qb.GetTypeName()), "type")
                continue
            ts_a, ts_b = qa.GetTimeSamples(), qb.GetTimeSamples()
            if not values_close(qa.Get(Usd.TimeCode.Default()), qb.Get(Usd.TimeCode.Default()), atol, rtol):
                add(path, name, None, qa.Get(Usd.TimeCode.Default()), qb.Get(Usd.TimeCode.Default()), "default value")
            if ts_a != ts_b:
                add(path, name, None, f"{len(ts_a)} samples {ts_a[:3]}...", f"{len(ts_b)} samples {ts_b[:3]}...", "time samples")
                continue
            for t in ts_a:
                va, vb = qa.Get(t), qb.Get(t)
                if not values_close(va, vb, atol, rtol):
                    add(path, name, t, va, vb)
                    break
    return out


def _text(x) -> str:
    stage = _open(x)
    return stage.Flatten().ExportToString()


def assert_stages_equal(expected, actual, atol: float = 1e-6, rtol: float = 1e-6, context: int = 2) -> None:
    """Assert two stages (paths, layers or stages) are equal up to a float tolerance.

    On failure the AssertionError names each prim path, property and time code that
    differs, followed by a unified diff of the flattened layers around the change.

    Example:
        >>> from pxr import Usd, UsdGeom
        >>> a = Usd.Stage.CreateInMemory(); _ = UsdGeom.Sphere.Define(a, "/S")
        >>> b = Usd.Stage.CreateInMemory(); _ = UsdGeom.Sphere.Define(b, "/S").CreateRadiusAttr(2.0)
        >>> try:
        ...     assert_stages_equal(a, b)
        ... except AssertionError as e:
        ...     print(str(e).splitlines()[1])
          /S.radius: property presence differs: expected False, got True
    """
    diffs = diff_stages(expected, actual, atol, rtol)
    if not diffs:
        return
    lines = [f"stages differ in {len(diffs)} place(s):"] + [f"  {d}" for d in diffs]
    text_diff = list(difflib.unified_diff(_text(expected).splitlines(), _text(actual).splitlines(),
                                          "expected", "actual", n=context, lineterm=""))
    if text_diff:
        lines += ["", "flattened layer diff:"] + [line[:200] for line in text_diff[:80]]
        if len(text_diff) > 80:
            lines.append(f"... ({len(text_diff) - 80} more diff lines)")
    raise AssertionError("\n".join(lines))
