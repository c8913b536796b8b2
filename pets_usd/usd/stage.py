"""Stage frames, metadata and atomic saving shared by every layer the tool writes.

The project's maths runs in a canonical frame: Y-up, metres, the animal facing
+Z. A :class:`StageFrame` describes a stage's ``upAxis`` and ``metersPerUnit``
and converts between the two.
"""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pxr import Sdf, Usd, UsdGeom

from pets_usd.core.axes import rigid_scale_translation, up_axis_matrix
from pets_usd.core.errors import InputError
from pets_usd.core.io import atomic_path

AUTHORING_TOOL = "pets-usd"


@dataclass(frozen=True)
class StageFrame:
    """A stage's axis and unit convention.

    Args:
        up_axis: ``"Y"`` or ``"Z"``.
        meters_per_unit: stage units in metres (0.01 for centimetres).

    Example:
        >>> f = StageFrame("Z", 0.01)
        >>> (f.canonical_to_stage() @ [0, 1.0, 0, 1])[:3].round(6).tolist()
        [0.0, 0.0, 100.0]
    """

    up_axis: str = "Y"
    meters_per_unit: float = 1.0

    def __post_init__(self) -> None:
        if self.up_axis not in ("Y", "Z"):
            raise ValueError(f"upAxis must be Y or Z, not {self.up_axis!r}")
        if not (self.meters_per_unit > 0 and np.isfinite(self.meters_per_unit)):
            raise ValueError(f"metersPerUnit must be positive, not {self.meters_per_unit!r}")

    @classmethod
    def from_stage(cls, stage: Usd.Stage) -> "StageFrame":
        """The stage's frame; unauthored metadata takes USD's fallbacks (Y-up, centimetres), with a warning."""
        if not stage.HasAuthoredMetadata("metersPerUnit"):
            import warnings

            warnings.warn(f"{stage.GetRootLayer().identifier}: no metersPerUnit authored; "
                          "assuming USD's fallback of 0.01 (centimetres)", stacklevel=2)
        up = str(UsdGeom.GetStageUpAxis(stage))
        mpu = float(UsdGeom.GetStageMetersPerUnit(stage))
        return cls(up if up in ("Y", "Z") else "Y", mpu if mpu > 0 else 0.01)

    def axis_matrix(self) -> np.ndarray:
        """Rotation [4, 4] taking canonical (Y-up) axes to this stage's axes.

        The inverse (transpose) of :func:`pets_usd.core.axes.up_axis_matrix`, which takes
        a source's up axis to canonical: the axis maths lives there, once.
        """
        return up_axis_matrix(self.up_axis.lower()).T.copy()

    def canonical_to_stage(self) -> np.ndarray:
        """Matrix [4, 4] (column-vector convention) from canonical metres to stage units."""
        scale = np.diag([1.0 / self.meters_per_unit] * 3 + [1.0])
        return scale @ self.axis_matrix()

    def stage_to_canonical(self) -> np.ndarray:
        """Inverse of :meth:`canonical_to_stage`."""
        return np.linalg.inv(self.canonical_to_stage())

    def rigid_to_stage(self, pose: np.ndarray) -> np.ndarray:
        """Express canonical rigid poses [..., 4, 4] in stage axes and units (still rigid)."""
        c = self.axis_matrix()
        out = np.array(c @ pose @ c.T, dtype=np.float64)
        out[..., :3, 3] /= self.meters_per_unit  # divided, not scaled by 1 / m: the same bits as the stage's units
        return out

    def rigid_to_canonical(self, pose: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`rigid_to_stage`."""
        c = self.axis_matrix()
        return c.T @ rigid_scale_translation(pose, self.meters_per_unit) @ c


CANONICAL = StageFrame("Y", 1.0)


def set_stage_metadata(
    stage: Usd.Stage,
    frame: StageFrame = CANONICAL,
    default_prim: str | None = None,
    fps: float | None = None,
    start: float | None = None,
    end: float | None = None,
    comment: str | None = None,
) -> None:
    """Author defaultPrim, upAxis, metersPerUnit, time codes and authoring metadata explicitly."""
    from pets_usd import __version__

    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y if frame.up_axis == "Y" else UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, frame.meters_per_unit)
    if default_prim is not None:
        stage.SetDefaultPrim(stage.GetPrimAtPath(default_prim))
    if fps is not None:
        stage.SetTimeCodesPerSecond(fps)
        stage.SetFramesPerSecond(fps)
    if start is not None:
        stage.SetStartTimeCode(start)
    if end is not None:
        stage.SetEndTimeCode(end)
    layer = stage.GetRootLayer()
    data = dict(layer.customLayerData)
    data["creator"] = f"{AUTHORING_TOOL} {__version__}"
    layer.customLayerData = data
    layer.documentation = comment or f"Authored by {AUTHORING_TOOL} {__version__}"


def new_stage() -> Usd.Stage:
    """An in-memory stage, to fill and then :func:`save_stage`."""
    return Usd.Stage.CreateInMemory()


def save_stage(stage: Usd.Stage, path: str | os.PathLike, force: bool = False) -> Path:
    """Export the stage's root layer to ``path`` atomically (format from the suffix)."""
    return save_layer(stage.GetRootLayer(), path, force)


def save_layer(layer: Sdf.Layer, path: str | os.PathLike, force: bool = False) -> Path:
    """Export ``layer`` to ``path`` atomically; refuse to overwrite without ``force``."""
    path = Path(path)
    with atomic_path(path, force) as tmp:
        if not layer.Export(str(tmp)):
            raise OSError(f"{path}: USD could not write the layer")
    return path


def relative_asset_path(target: str | os.PathLike, from_layer: str | os.PathLike) -> str:
    """Asset path of ``target`` as written in a layer saved at ``from_layer``.

    Relative (``./x.usda``) when the two share a folder tree, so a shot folder
    can be moved as a whole; absolute otherwise.
    """
    target = Path(target).resolve()
    base = Path(from_layer).resolve().parent
    try:
        rel = os.path.relpath(target, base)
    except ValueError:
        return target.as_posix()
    rel = Path(rel).as_posix()
    return rel if rel.startswith("../") else f"./{rel}"


@contextlib.contextmanager
def captured_native_stderr():
    """Capture what native code (USD's diagnostics) writes to file descriptor 2.

    Yields a list that holds the captured text once the block exits.
    """
    import sys

    out: list[str] = []
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):
        yield out
        return
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield out
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            out.append(tmp.read().decode("utf-8", "replace"))


def usd_error_summary(text: str, path: str = "") -> str:
    """The first useful sentence of a USD error (Tf.ErrorException text), without C++ frames or the path."""
    messages = re.findall(r" : '(.*?)'\s*(?=\n|$)", text, flags=re.S) or [text.strip()]
    msg = messages[0].strip().splitlines()[0] if messages[0].strip() else "unreadable"
    if msg.startswith("Failed to open layer"):
        return "no layer could be read from it"
    if path:
        msg = msg.replace(f"<{path}> ", "it ").replace(f"{path}:", "line ")
    return msg[:200]


def open_stage(path: str | os.PathLike, load_payloads: bool = True, allow_composition_errors: bool = False) -> Usd.Stage:
    """Open a USD stage; every failure becomes one :class:`InputError` line naming the file.

    Composition errors (reference cycles, missing layers) are errors too: a stage that
    composes only in part would silently lose geometry or animation.
    """
    path = os.fspath(path)
    if not os.path.exists(path):
        raise InputError(path, "file not found")
    if os.path.isdir(path):
        raise InputError(path, "is a folder, not a USD file")
    load = Usd.Stage.LoadAll if load_payloads else Usd.Stage.LoadNone
    try:
        with captured_native_stderr():
            stage = Usd.Stage.Open(path, load)
    except Exception as exc:  # pxr raises Tf.ErrorException with C++ frames in its text
        raise InputError(path, f"not a readable USD stage ({usd_error_summary(str(exc), path)})") from None
    if stage is None:
        raise InputError(path, "not a readable USD stage")
    errors = [] if allow_composition_errors else stage.GetCompositionErrors()
    if errors:
        first = errors[0]
        kind = {"ErrorArcCycle": "cycle in composition arcs", "ErrorInvalidAssetPath": "missing layer"}.get(
            type(first).__name__, type(first).__name__.replace("Error", ""))
        text = " ".join(str(first).split())[:160]
        more = f" (+{len(errors) - 1} more)" if len(errors) > 1 else ""
        raise InputError(path, f"composition error ({kind}): {text}{more}")
    return stage
