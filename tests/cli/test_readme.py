"""The README's Python code blocks run as written, each in a fresh interpreter in an empty folder.

A block that defines ``test_`` functions is a pytest file: it is run with the installed plugin,
first with ``--pets-usd-update-golden`` (it writes its golden) and then as a plain run (it compares).
The folder holds a copy of ``samples/`` because the composing example opens the committed sample shot.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BLOCKS = re.findall(r"^```python\n(.*?)^```", (ROOT / "README.md").read_text(), flags=re.S | re.M)
ENV = {**os.environ, "OMP_NUM_THREADS": "1"}


def test_readme_has_the_python_examples():
    assert len(BLOCKS) >= 3  # composing the layers, the Python API, the pytest plugin
    assert any("def test_" in b for b in BLOCKS) and any("pets_usd.generate(" in b for b in BLOCKS)


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_python_block_runs(tmp_path, index):
    code = BLOCKS[index]
    shutil.copytree(ROOT / "samples", tmp_path / "samples")
    if "def test_" in code:
        (tmp_path / "test_readme_example.py").write_text(code)
        for extra in (["--pets-usd-update-golden"], []):
            r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "test_readme_example.py",
                                *extra], cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=600)
            assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
        assert (tmp_path / "golden").is_dir()
        return
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"README block {index} failed:\n{code}\n{r.stderr[-3000:]}"
