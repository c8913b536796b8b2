"""Shot layers: the scene and the pet referenced together, motions as variants.

```
/Shot            Xform (kind assembly), defaultPrim
/Shot/Scene      references the scene layer's defaultPrim
/Shot/Cat        references the pet asset; variantSet "motion" whose variants each
                 reference one animation layer (its overs on /Cat)
/Shot/Goals      (directed motions) one Xform per beat, PetsGoalAPI applied, positioned in
                 the shot's units and axes; :func:`read_shot_goals` reads them back
```
Asset paths (:func:`shot_asset_path`): by default a referenced layer under the shot's folder
is written relative (``./anim_shot_sample_0.usda``), so the folder moves as a whole, and one
elsewhere absolute, so the shot still finds it wherever the folder goes;
``asset_paths="relative"`` or ``"absolute"`` forces one form. :func:`package_shot` bundles a shot
and everything it references into one ``.usdz``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from pxr import Kind, Sdf, Usd, UsdGeom

from pets_usd.core.io import atomic_path
from pets_usd.usd.stage import StageFrame, relative_asset_path, set_stage_metadata

VARIANT_SET = "motion"
#: How :func:`write_shot` writes asset paths: ``auto`` (relative under the shot's folder, absolute
#: elsewhere), ``relative`` (always, ``../`` included) or ``absolute`` (always).
ASSET_PATH_MODES = ("auto", "relative", "absolute")


def shot_asset_path(target: str | os.PathLike, shot: str | os.PathLike, mode: str = "auto") -> str:
    """The asset path of ``target`` as written in the shot layer saved at ``shot``.

    Example:
        >>> shot_asset_path("/a/shot/anim.usda", "/a/shot/shot.usda")
        './anim.usda'
        >>> shot_asset_path("/studio/lib/room.usda", "/a/shot/shot.usda")
        '/studio/lib/room.usda'
        >>> shot_asset_path("/studio/lib/room.usda", "/a/shot/shot.usda", "relative")
        '../../studio/lib/room.usda'
    """
    if mode not in ASSET_PATH_MODES:
        raise ValueError(f"asset path mode {mode!r}: expected one of {', '.join(ASSET_PATH_MODES)}")
    target_abs = Path(target).resolve()
    if mode == "absolute" or (mode == "auto" and not target_abs.is_relative_to(Path(shot).resolve().parent)):
        return target_abs.as_posix()
    return relative_asset_path(target, shot)


def write_shot(
    path: str | os.PathLike,
    scene_path: str | os.PathLike | None,
    asset_path: str | os.PathLike,
    animations: dict[str, str | os.PathLike],
    frame: StageFrame,
    fps: float,
    start: float,
    end: float,
    selected: str | None = None,
    force: bool = False,
    scene_prim: str | None = None,
    goals: "list[ShotGoal] | None" = None,
    asset_paths: str = "auto",
) -> Path:
    """Write a shot composing a scene, a pet and its motions.

    Args:
        path: output shot layer.
        scene_path: the scene stage (referenced through its defaultPrim, or ``scene_prim``);
            None for a pet alone.
        asset_path: the pet asset layer.
        animations: variant name -> animation layer; the variants of the ``motion`` variantSet.
        frame: the shot's axes and units (match the scene stage's).
        fps, start, end: time metadata.
        selected: the variant selected by default (the first one when None).
        scene_prim: prim path inside the scene layer when it has no defaultPrim.
        goals: the direction's beats, authored under ``/Shot/Goals`` (:func:`author_goals`).
        asset_paths: one of :data:`ASSET_PATH_MODES` (see :func:`shot_asset_path`).
    """
    path = Path(path)
    with atomic_path(path, force) as tmp:
        # Authored in place beside the target so relative asset paths resolve while composing.
        stage = Usd.Stage.CreateNew(str(tmp))
        _author_shot(stage, path, scene_path, asset_path, animations, selected, scene_prim, asset_paths)
        if goals:
            author_goals(stage, goals)
        set_stage_metadata(stage, frame, default_prim="/Shot", fps=fps, start=start, end=end, comment="pets-usd shot")
        stage.GetRootLayer().Save()
        del stage
    return path


def _author_shot(stage, path, scene_path, asset_path, animations, selected, scene_prim, mode="auto") -> None:
    shot = UsdGeom.Xform.Define(stage, "/Shot")
    Usd.ModelAPI(shot.GetPrim()).SetKind(Kind.Tokens.assembly)
    if scene_path is not None:
        scene = UsdGeom.Xform.Define(stage, "/Shot/Scene").GetPrim()
        ref = shot_asset_path(scene_path, path, mode)
        if scene_prim:
            scene.GetReferences().AddReference(ref, Sdf.Path(scene_prim))
        else:
            scene.GetReferences().AddReference(ref)
    cat = stage.DefinePrim("/Shot/Cat")
    cat.GetReferences().AddReference(shot_asset_path(asset_path, path, mode))
    if animations:
        vset = cat.GetVariantSets().AddVariantSet(VARIANT_SET)
        for name, anim in animations.items():
            vset.AddVariant(name)
            vset.SetVariantSelection(name)
            with vset.GetVariantEditContext():
                cat.GetReferences().AddReference(shot_asset_path(anim, path, mode))
        vset.SetVariantSelection(selected or next(iter(animations)))


GOALS_PATH = "/Shot/Goals"


@dataclass(frozen=True)
class ShotGoal:
    """One beat of a direction as a prim under ``/Shot/Goals`` (stage units and axes).

    Attributes:
        position: [3] where the goal is (ignored when ``in_place``).
        order: visiting order.
        behavior: behaviour label at the goal ("" = the model's choice).
        wait: seconds to stay after arriving.
        source_prim: the scene prim it was resolved from ("" for a point).
        in_place: a beat without a target (a wait or a behaviour where the pet is).
    """

    position: tuple[float, float, float]
    order: int
    behavior: str = ""
    wait: float = 0.0
    source_prim: str = ""
    in_place: bool = False


def author_goals(stage: Usd.Stage, goals: "list[ShotGoal]") -> None:
    """Author ``/Shot/Goals/Goal_<order>`` Xforms with PetsGoalAPI (translate = the goal position)."""
    from pxr import Gf

    from pets_usd.usd.schema import (ATTR_GOAL_BEHAVIOR, ATTR_GOAL_IN_PLACE, ATTR_GOAL_ORDER, ATTR_GOAL_SOURCE_PRIM,
                                     ATTR_GOAL_WAIT, GOAL_API)

    UsdGeom.Xform.Define(stage, GOALS_PATH)
    for g in goals:
        xf = UsdGeom.Xform.Define(stage, f"{GOALS_PATH}/Goal_{g.order:02d}")
        xf.AddTranslateOp().Set(Gf.Vec3d(*map(float, g.position)))
        prim = xf.GetPrim()
        prim.ApplyAPI(GOAL_API)
        prim.GetAttribute(ATTR_GOAL_ORDER).Set(int(g.order))
        prim.GetAttribute(ATTR_GOAL_BEHAVIOR).Set(g.behavior or "")
        prim.GetAttribute(ATTR_GOAL_WAIT).Set(float(g.wait))
        prim.GetAttribute(ATTR_GOAL_SOURCE_PRIM).Set(g.source_prim or "")
        prim.GetAttribute(ATTR_GOAL_IN_PLACE).Set(bool(g.in_place))


def read_shot_goals(path: str | os.PathLike) -> "list[ShotGoal]":
    """The goals under ``/Shot/Goals`` of a shot, in order, positions from their composed world transforms.

    Raises:
        InputError: the shot cannot be opened or has no goals.
    """
    from pets_usd.core.errors import InputError
    from pets_usd.usd.schema import (ATTR_GOAL_BEHAVIOR, ATTR_GOAL_IN_PLACE, ATTR_GOAL_ORDER, ATTR_GOAL_SOURCE_PRIM,
                                     ATTR_GOAL_WAIT, GOAL_API)

    try:
        stage = Usd.Stage.Open(str(path), Usd.Stage.LoadNone)
    except Exception:
        stage = None
    if stage is None:
        raise InputError(path, "cannot open the shot")
    root = stage.GetPrimAtPath(GOALS_PATH)
    if not root:
        raise InputError(path, f"the shot has no {GOALS_PATH} (it was not directed)")
    cache = UsdGeom.XformCache(Usd.TimeCode.Default())
    out = []
    for prim in Usd.PrimRange(root):
        if GOAL_API not in prim.GetAppliedSchemas():
            continue
        m = cache.GetLocalToWorldTransform(prim)
        p = m.ExtractTranslation()
        out.append(ShotGoal((p[0], p[1], p[2]), int(prim.GetAttribute(ATTR_GOAL_ORDER).Get() or 0),
                            str(prim.GetAttribute(ATTR_GOAL_BEHAVIOR).Get() or ""),
                            float(prim.GetAttribute(ATTR_GOAL_WAIT).Get() or 0.0),
                            str(prim.GetAttribute(ATTR_GOAL_SOURCE_PRIM).Get() or ""),
                            bool(prim.GetAttribute(ATTR_GOAL_IN_PLACE).Get())))
    if not out:
        raise InputError(path, f"{GOALS_PATH} holds no PetsGoalAPI prims")
    return sorted(out, key=lambda g: g.order)


def package_shot(shot: str | os.PathLike, output: str | os.PathLike, force: bool = False, arkit: bool = False) -> Path:
    """Bundle ``shot`` and every layer and texture it references (variants included) into one ``.usdz``.

    Uses ``UsdUtils.CreateNewUsdzPackage`` (``CreateNewARKitUsdzPackage`` with ``arkit``, which
    flattens the stage into one layer), written beside ``output`` and renamed when complete.
    The package is then checked with every UsdValidation validator, the usdUtils package
    validators included (in usd-core 26 they replace ``UsdUtils.ComplianceChecker``'s rules;
    where an older usd-core still ships ``ComplianceChecker`` it runs too).

    Raises:
        InputError: the shot cannot be opened or composes with errors.
        PetsError: USD could not write the package, or the package fails validation (nothing is left).
    """
    from pxr import UsdUtils

    from pets_usd.core.errors import InputError, PetsError
    from pets_usd.usd.stage import open_stage
    from pets_usd.usd.validate import validate_layer

    shot, output = Path(shot), Path(output)
    if output.suffix != ".usdz":
        raise InputError(output, "a package must be a .usdz file")
    open_stage(shot)  # one-line InputError for a missing, unreadable or badly composed shot
    with atomic_path(output, force) as tmp:
        make = UsdUtils.CreateNewARKitUsdzPackage if arkit else UsdUtils.CreateNewUsdzPackage
        from pets_usd.usd.stage import captured_native_stderr

        with captured_native_stderr() as log:
            ok = make(Sdf.AssetPath(str(shot)), str(tmp))
        if not ok or not tmp.exists():
            raise PetsError(f"{output}: USD could not write the package ({' '.join(''.join(log).split())[:160]})")
        problems = [str(i) for i in validate_layer(tmp)] + _compliance_errors(tmp, arkit)
        if problems:
            raise PetsError(f"{output}: the package fails validation: {problems[0]} (+{len(problems) - 1} more)")
    return output


def _compliance_errors(path: Path, arkit: bool) -> list[str]:
    """``UsdUtils.ComplianceChecker``'s errors where this usd-core still has it (removed in usd-core 26)."""
    from pxr import UsdUtils

    checker_cls = getattr(UsdUtils, "ComplianceChecker", None)
    if checker_cls is None:
        return []
    checker = checker_cls(arkit=arkit, skipARKitRootLayerCheck=False, rootPackageOnly=False, skipVariants=False)
    checker.CheckCompliance(str(path))
    return [str(e) for e in checker.GetErrors()] + [str(e) for e in checker.GetFailedChecks()]
