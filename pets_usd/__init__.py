"""pets-usd: animatable animals moving in USD scenes (Virtual Pets, CVPR 2024).

Importing the package registers the project's codeless USD schemas
(``PetsProvenanceAPI``, ``PetsLimbAPI``, ``PetsBehaviorAPI``) with USD's plug-in
registry, so it must happen before the first stage is opened.
"""

from __future__ import annotations

from pathlib import Path

__version__ = "0.1.0"

#: The project's USD plug-in folder (``plugInfo.json``, ``generatedSchema.usda``, the schema
#: source), shipped inside the package; point ``PXR_PLUGINPATH_NAME`` here to load the schemas
#: in a DCC without importing pets_usd.
PLUGIN_DIR = Path(__file__).resolve().parent / "usd" / "plugins"


def _register_schemas() -> None:
    from pxr import Plug

    if not (PLUGIN_DIR / "plugInfo.json").is_file():
        raise ImportError(f"pets_usd: schema plug-in not found in {PLUGIN_DIR} (a broken install?)")
    Plug.Registry().RegisterPlugins(str(PLUGIN_DIR))


_register_schemas()
