"""The dataset reads Lab4D imports (shots written by pets_usd.ingest.lab4d) like the corpus."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "ingest"))


def test_lab4d_import_reads_as_clips(tmp_path):
    from lab4d_fixtures import write_lab4d_export

    from pets_usd.data import ClipDataset, DataConfig
    from pets_usd.ingest.lab4d import Lab4DImportConfig, import_lab4d
    from pets_usd.usd.animation import read_animation

    fx = write_lab4d_export(tmp_path / "export", layout="ppr", num_frames=12, with_bg=True, max_vertices=1500)
    out = import_lab4d(fx.folder, tmp_path / "usd", Lab4DImportConfig(world_scale=fx.scale))
    ds = ClipDataset(tmp_path / "usd", DataConfig(T=8, n_bg=128, n_limb=32, augment=False), split="all")
    assert len(ds) >= 1
    x = ds[0]
    assert x["g"].shape == (9, 4, 4) and x["a"].shape == (9, 25, 3) and x["p_bg"].shape == (128, 3)
    assert torch.isfinite(x["p_bg"]).all() and x["d_fg"].item() >= 0
    assert np.abs(x["g"][0, :3, 3].numpy()).max() < 1e-5
    m = read_animation(out["shot"])
    assert np.allclose(x["a"].numpy(), m.so3[:9], atol=1e-5)
    expected = m.labels[:9] if m.labels else ["idle"] * 9
    from pets_usd.core.motion import BEHAVIOURS

    assert [BEHAVIOURS[i] if expected[0] in BEHAVIOURS else "idle" for i in x["labels"].tolist()] == [
        e if e in BEHAVIOURS else "idle" for e in expected]
    # its limb points are the imported asset's, not the default template's
    from pets_usd.core.species.template import default_cat

    assert not np.allclose(ds.template_of(0).points[:10], default_cat().points[:10])


@pytest.fixture(autouse=True)
def _no_extra_threads():
    torch.set_num_threads(1)
    yield
