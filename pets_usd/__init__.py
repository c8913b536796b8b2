"""pets-usd: animatable animals moving in USD scenes (Virtual Pets, CVPR 2024).

Importing the package registers the project's codeless USD schemas
(``PetsProvenanceAPI``, ``PetsLimbAPI``, ``PetsBehaviorAPI``, ``PetsGoalAPI``) with USD's
plug-in registry, so it must happen before the first stage is opened. Nothing else is
imported until it is used (not even ``pxr`` when it is not loaded yet): the names in
:data:`__all__` load their module on first access.

The embedding API::

    import pets_usd
    pets_usd.write_cat_asset(pets_usd.default_cat(), "cat.usda")
    result = pets_usd.generate("room.usda", "cat.usda", "shot.usda",
                               pets_usd.GenerateConfig(samples=1, seconds=2), auto_start=True)
    assert pets_usd.validate_layer(result.shot) == []
    pets_usd.render_stage(result.shot, "frames", pets_usd.RenderSettings(formats=("png",)))

``pets_usd.generate`` is both the subpackage and, called, the function
:func:`pets_usd.generate.sampling.generate` (the subpackage is made callable).
"""

from __future__ import annotations

import importlib
import sys
import types
from pathlib import Path

__version__ = "0.1.0"

#: The project's USD plug-in folder (``plugInfo.json``, ``generatedSchema.usda``, the schema
#: source), shipped inside the package; point ``PXR_PLUGINPATH_NAME`` here to load the schemas
#: in a DCC without importing pets_usd.
PLUGIN_DIR = Path(__file__).resolve().parent / "usd" / "plugins"

# exported name -> module that defines it (imported on first access)
_EXPORTS: dict[str, str] = {
    # generation
    "generate": "pets_usd.generate.sampling",
    "GenerateConfig": "pets_usd.generate.sampling",
    "GenerateResult": "pets_usd.generate.sampling",
    "MAX_SAMPLES": "pets_usd.generate.limits",
    "MAX_FRAMES_PER_SAMPLE": "pets_usd.generate.limits",
    # rendering
    "render_stage": "pets_usd.render.frames",
    "RenderSettings": "pets_usd.render.frames",
    "RenderResult": "pets_usd.render.frames",
    # assets, animation and shot layers
    "default_cat": "pets_usd.core.species.template",
    "CatTemplate": "pets_usd.core.species.template",
    "write_cat_asset": "pets_usd.usd.asset",
    "read_cat_asset": "pets_usd.usd.asset",
    "write_animation": "pets_usd.usd.animation",
    "read_animation": "pets_usd.usd.animation",
    "write_shot": "pets_usd.usd.shot",
    "package_shot": "pets_usd.usd.shot",
    "Motion": "pets_usd.core.motion",
    "StageFrame": "pets_usd.usd.stage",
    "open_stage": "pets_usd.usd.stage",
    # validation
    "validate_layer": "pets_usd.usd.validate",
    "assert_valid": "pets_usd.usd.validate",
    "ValidationIssue": "pets_usd.usd.validate",
    # importers
    "import_lab4d": "pets_usd.ingest.lab4d",
    "import_bvh": "pets_usd.ingest.bvh",
    "import_mesh": "pets_usd.ingest.meshes",
    "rig_mesh": "pets_usd.ingest.rig",
    "fit_frames": "pets_usd.ingest.fit",
    # errors
    "PetsError": "pets_usd.core.errors",
    "InputError": "pets_usd.core.errors",
    "LimitError": "pets_usd.core.errors",
    "OutputExistsError": "pets_usd.core.errors",
}

__all__ = ["__version__", "PLUGIN_DIR", *_EXPORTS]


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'pets_usd' has no attribute {name!r}")
    if name == "generate":  # the subpackage, callable as its generate() (see _CallableGenerate)
        return importlib.import_module("pets_usd.generate")
    value = getattr(importlib.import_module(module), name)
    vars(_package)[name] = value  # cached: later accesses skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))


class _CallableGenerate(types.ModuleType):
    """The ``pets_usd.generate`` subpackage, callable as :func:`pets_usd.generate.sampling.generate`.

    ``pets_usd.generate`` names both the embedding function and the subpackage (the import
    system sets the subpackage as an attribute of ``pets_usd`` whenever it is imported), so the
    subpackage itself is made callable: ``pets_usd.generate(scene, pet, shot, config)`` and
    ``from pets_usd import generate`` call the function, while ``pets_usd.generate.sampling``
    and ``import pets_usd.generate.goals as goals`` keep working.
    """

    def __call__(self, *args, **kwargs):
        return self.sampling.generate(*args, **kwargs)


class _Package(types.ModuleType):
    """``pets_usd`` itself: makes the ``generate`` subpackage callable when it is imported."""

    def __setattr__(self, name: str, value) -> None:
        if name == "generate" and isinstance(value, types.ModuleType) and value.__name__ == f"{__name__}.generate":
            import inspect

            from pets_usd.generate import sampling

            value.__class__ = _CallableGenerate
            value.__signature__ = inspect.signature(sampling.generate)
        super().__setattr__(name, value)


_package = sys.modules[__name__]
_package.__class__ = _Package


def _register_schemas() -> None:
    """Make USD's plug-in registry load :data:`PLUGIN_DIR` without importing pxr when it can.

    Before any ``pxr`` module is loaded the folder is added to ``PXR_PLUGINPATH_NAME``, which
    USD reads when its registry starts (so ``import pets_usd``, ``pets-usd --help`` and the
    pytest plugin cost no USD import); once ``pxr`` is loaded it is registered directly.
    """
    import os

    if not (PLUGIN_DIR / "plugInfo.json").is_file():
        raise ImportError(f"pets_usd: schema plug-in not found in {PLUGIN_DIR} (a broken install?)")
    if any(name == "pxr" or name.startswith("pxr.") for name in sys.modules):
        from pxr import Plug

        Plug.Registry().RegisterPlugins(str(PLUGIN_DIR))
        return
    paths = [p for p in os.environ.get("PXR_PLUGINPATH_NAME", "").split(os.pathsep) if p]
    if str(PLUGIN_DIR) not in paths:
        os.environ["PXR_PLUGINPATH_NAME"] = os.pathsep.join([str(PLUGIN_DIR), *paths])


_register_schemas()
