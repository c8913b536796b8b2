"""Preview rendering of any USD stage with Mitsuba 3 (CPU).

Public API:
    render_stage(stage_path, out_dir, RenderSettings(...)) -> RenderResult
    apply_texture_preset(stage, material_path_or_mesh, preset, out_dir) -> material path
    StageScene: the stage as one Mitsuba scene, updated per time code.

Mitsuba, OpenImageIO and colour-science are imported lazily (inside the
functions that need them), so importing this package is cheap.
"""

from pets_usd.render.frames import RenderResult, RenderSettings, render_stage
from pets_usd.render.textures import (
    COAT_PRESETS,
    PRESETS,
    SURFACE_PRESETS,
    ProceduralTexturer,
    Texturer,
    TextureMaps,
    TextureRequest,
    apply_texture_preset,
)

__all__ = [
    "RenderResult",
    "RenderSettings",
    "render_stage",
    "apply_texture_preset",
    "PRESETS",
    "COAT_PRESETS",
    "SURFACE_PRESETS",
    "Texturer",
    "TextureMaps",
    "TextureRequest",
    "ProceduralTexturer",
]
