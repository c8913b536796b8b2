"""pets-usd: animatable animals moving in USD scenes (Virtual Pets, CVPR 2024).

Importing the package registers the project's codeless USD schemas
(``PetsProvenanceAPI``, ``PetsLimbAPI``, ``PetsBehaviorAPI``) with USD's plug-in
registry, so it must happen before the first stage is opened.
"""

from __future__ import annotations

from pathlib import Path

__version__ = "0.1.0"

_PLUGIN_DIRS = (
    Path(__file__).resolve().parent.parent / "plugins",  # source checkout / editable install
    Path(__file__).resolve().parent / "plugins",  # wheel install (package data)
)


def _register_schemas() -> None:
    from pxr import Plug

    for folder in _PLUGIN_DIRS:
        if (folder / "plugInfo.json").is_file():
            Plug.Registry().RegisterPlugins(str(folder))
            return
    raise ImportError("pets_usd: schema plug-in folder not found (looked in %s)" % ", ".join(map(str, _PLUGIN_DIRS)))


_register_schemas()
