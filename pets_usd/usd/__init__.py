"""USD authoring and reading per the project's contract (see DESIGN.md)."""

__all__ = ["animation", "asset", "scene", "scene_cache", "schema", "shot", "stage", "validate"]
