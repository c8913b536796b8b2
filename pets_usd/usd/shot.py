"""Shot layers: the scene and the pet referenced together, motions as variants.

```
/Shot            Xform (kind assembly), defaultPrim
/Shot/Scene      references the scene layer's defaultPrim
/Shot/Cat        references the pet asset; variantSet "motion" whose variants each
                 reference one animation layer (its overs on /Cat)
```
Asset paths are written relative to the shot when the layers share a folder tree.
"""

from __future__ import annotations

import os
from pathlib import Path

from pxr import Kind, Sdf, Usd, UsdGeom

from pets_usd.core.io import atomic_path
from pets_usd.usd.stage import StageFrame, relative_asset_path, set_stage_metadata

VARIANT_SET = "motion"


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
    """
    path = Path(path)
    with atomic_path(path, force) as tmp:
        # Authored in place beside the target so relative asset paths resolve while composing.
        stage = Usd.Stage.CreateNew(str(tmp))
        _author_shot(stage, path, scene_path, asset_path, animations, selected, scene_prim)
        set_stage_metadata(stage, frame, default_prim="/Shot", fps=fps, start=start, end=end, comment="pets-usd shot")
        stage.GetRootLayer().Save()
        del stage
    return path


def _author_shot(stage, path, scene_path, asset_path, animations, selected, scene_prim) -> None:
    shot = UsdGeom.Xform.Define(stage, "/Shot")
    Usd.ModelAPI(shot.GetPrim()).SetKind(Kind.Tokens.assembly)
    if scene_path is not None:
        scene = UsdGeom.Xform.Define(stage, "/Shot/Scene").GetPrim()
        ref = relative_asset_path(scene_path, path)
        if scene_prim:
            scene.GetReferences().AddReference(ref, Sdf.Path(scene_prim))
        else:
            scene.GetReferences().AddReference(ref)
    cat = stage.DefinePrim("/Shot/Cat")
    cat.GetReferences().AddReference(relative_asset_path(asset_path, path))
    if animations:
        vset = cat.GetVariantSets().AddVariantSet(VARIANT_SET)
        for name, anim in animations.items():
            vset.AddVariant(name)
            vset.SetVariantSelection(name)
            with vset.GetVariantEditContext():
                cat.GetReferences().AddReference(relative_asset_path(anim, path))
        vset.SetVariantSelection(selected or next(iter(animations)))
