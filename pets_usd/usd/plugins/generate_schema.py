"""Regenerate petsUsd/resources/{generatedSchema.usda,plugInfo.json} beside this file.

Run ``make schema`` (``python -m pets_usd.usd.plugins.generate_schema``) after editing
``schema.usda`` beside this file; the
generated files are committed, so users need no jinja2 or codegen step.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent
OUT = ROOT / "petsUsd" / "resources"


def main() -> int:
    import pxr

    base = Path(pxr.__file__).parent / "pluginfo" / "usd" / "resources"
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "schema.usda"
        shutil.copy(ROOT / "schema.usda", src)
        (Path(tmp) / "usd").mkdir()
        shutil.copy(base / "usd" / "schema.usda", Path(tmp) / "usd" / "schema.usda")
        gen = Path(tmp) / "gen"
        gen.mkdir()
        subprocess.run([sys.executable, "-m", "pxr.Usd.usdGenSchema", "-q", str(src), str(gen)], check=True, cwd=tmp)
        OUT.mkdir(parents=True, exist_ok=True)
        shutil.copy(gen / "generatedSchema.usda", OUT / "generatedSchema.usda")
        text = (gen / "plugInfo.json").read_text()
        text = (text.replace("@PLUG_INFO_LIBRARY_PATH@", "")
                .replace("@PLUG_INFO_RESOURCE_PATH@", "resources")
                .replace("@PLUG_INFO_ROOT@", ".."))
        (OUT / "plugInfo.json").write_text(text)
    (ROOT / "plugInfo.json").write_text(json.dumps({"Includes": ["*/resources/"]}, indent=4) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
