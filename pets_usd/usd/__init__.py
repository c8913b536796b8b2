"""USD authoring and reading per the project's contract (see DESIGN.md)."""
