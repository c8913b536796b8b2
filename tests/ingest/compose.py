"""Compose an imported animation layer onto its cat asset, as a TD would, and read the motion back."""

from __future__ import annotations


def composed_motion(asset, animation, prim: str = "/Cat"):
    """The :class:`~pets_usd.core.motion.Motion` of ``prim`` on an in-memory Y-up metre stage that
    references ``asset`` and then ``animation`` (the layer of overs an importer wrote)."""
    from pxr import Usd, UsdGeom

    from pets_usd.usd.animation import read_animation

    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    refs = stage.DefinePrim(prim).GetReferences()
    refs.AddReference(str(asset))
    refs.AddReference(str(animation))
    return read_animation(stage, prim)
