"""Run every pxr.UsdValidation validator on a stage or layer file."""

from __future__ import annotations

import os
from dataclasses import dataclass

from pxr import Usd, UsdValidation


@dataclass(frozen=True)
class ValidationIssue:
    """One validation error: the validator's identifier, its message and the prim paths at fault."""

    identifier: str
    message: str
    sites: tuple[str, ...]

    def __str__(self) -> str:
        where = ", ".join(self.sites) or "<stage>"
        return f"{where}: {self.identifier}: {self.message}"


_CONTEXT = None


def _context() -> "UsdValidation.ValidationContext":
    global _CONTEXT
    if _CONTEXT is None:
        registry = UsdValidation.ValidationRegistry()
        _CONTEXT = UsdValidation.ValidationContext(registry.GetOrLoadAllValidators())
    return _CONTEXT


def validate_layer(path_or_stage) -> list[ValidationIssue]:
    """Validation errors (warnings and infos are not errors) of a stage or a USD file.

    Example:
        >>> from pxr import Usd, UsdGeom
        >>> stage = Usd.Stage.CreateInMemory()
        >>> _ = UsdGeom.Xform.Define(stage, "/A")
        >>> any("defaultPrim" in i.message for i in validate_layer(stage))
        True
    """
    if isinstance(path_or_stage, Usd.Stage):
        stage = path_or_stage
    else:
        from pets_usd.usd.stage import open_stage

        stage = open_stage(os.fspath(path_or_stage), allow_composition_errors=True)
    from pets_usd.usd.stage import captured_native_stderr

    with captured_native_stderr():  # USD's own warnings repeat what the validators report
        errors = _context().Validate(stage)
    issues = []
    for err in errors:
        if err.GetType() != UsdValidation.ValidationErrorType.Error:
            continue
        sites = tuple(str(s.GetPrim().GetPath()) if s.GetPrim() else str(s.GetProperty().GetPath()) if s.GetProperty() else ""
                      for s in err.GetSites())
        issues.append(ValidationIssue(str(err.GetIdentifier()), err.GetMessage(), tuple(s for s in sites if s)))
    return issues


def assert_valid(path_or_stage) -> None:
    """Raise AssertionError listing every UsdValidation error of a stage or USD file (none: returns).

    Example:
        >>> from pxr import Usd, UsdGeom
        >>> stage = Usd.Stage.CreateInMemory()
        >>> stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/A").GetPrim())
        >>> UsdGeom.SetStageMetersPerUnit(stage, 1.0)
        True
        >>> UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
        True
        >>> assert_valid(stage)
    """
    issues = validate_layer(path_or_stage)
    if issues:
        name = path_or_stage.GetRootLayer().identifier if isinstance(path_or_stage, Usd.Stage) else os.fspath(path_or_stage)
        listing = "\n".join(f"  {i}" for i in issues[:20]) + (f"\n  ... {len(issues) - 20} more" if len(issues) > 20 else "")
        raise AssertionError(f"{name}: {len(issues)} UsdValidation error{'s' if len(issues) != 1 else ''}:\n{listing}")


__all__ = ["ValidationIssue", "assert_valid", "validate_layer"]
