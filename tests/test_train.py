"""Training: overfitting one clip, exact resume, DDP on CPU equals one process."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import torch

from pets_usd.errors import OutputExistsError
from pets_usd.model import load_model
from pets_usd.train import TrainConfig, global_batch, split_indices, train
from tests.model.conftest import synthetic_clip, tiny_config

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(autouse=True)
def _one_thread():
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def _weights(run: Path):
    return load_model(run / "model.safetensors").state_dict()


def test_global_batches_cover_every_clip_each_epoch():
    seen = sum((global_batch(s, 4, 12, 0) for s in range(3)), [])
    assert sorted(i for _, i in seen) == list(range(12)) and {e for e, _ in seen} == {0}
    nxt = global_batch(3, 4, 12, 0)
    assert {e for e, _ in nxt} == {1} and [i for _, i in nxt] != [i for _, i in global_batch(0, 4, 12, 0)]
    tr, va = split_indices(20, 0.1, 0)
    assert len(va) == 2 and not set(tr) & set(va) and len(tr) + len(va) == 20


def test_overfit_one_clip_recon_falls_tenfold(tmp_path):
    clip = [synthetic_clip(5)]
    cfg = tiny_config(channels=32, hidden=64, latent_trajectory=4, latent_articulation=4)
    tc = TrainConfig(steps=300, batch_size=4, lr=2e-3, val_every=300, checkpoint_every=300, seed=1)
    res = train(tmp_path / "run", clip, clip, cfg, tc)
    m = load_model(tmp_path / "run" / "model.safetensors")
    fresh = train(tmp_path / "run0", clip, clip, cfg, TrainConfig(steps=0, batch_size=4, seed=1))
    m0 = load_model(tmp_path / "run0" / "model.safetensors")
    batch = {k: v[None] for k, v in clip[0].items()}
    with torch.no_grad():
        e0 = [m0(batch)[k] for k in ("recon_dg", "recon_a")]
        e1 = [m(batch)[k] for k in ("recon_dg", "recon_a")]
        p0 = (m0(batch)["g_pred"] - batch["g"]).abs().mean()
        p1 = (m(batch)["g_pred"] - batch["g"]).abs().mean()
    assert e1[0] < e0[0] / 10, (e0, e1)
    assert e1[1] < e0[1] / 10, (e0, e1)
    assert p1 < p0 / 10
    assert res.history and "val" in res.history[-1]
    assert fresh.steps == 0


def test_resume_is_exact_and_refuses_existing_run(tmp_path):
    clips = [synthetic_clip(i) for i in range(6)]
    cfg = tiny_config()
    tc = TrainConfig(steps=6, batch_size=4, val_every=3, checkpoint_every=3, seed=2)
    train(tmp_path / "full", clips, clips[:2], cfg, tc)
    train(tmp_path / "half", clips, clips[:2], cfg, tc, stop_after=3)
    assert json.loads((tmp_path / "half" / "state.json").read_text())["step"] == 3
    train(tmp_path / "half", clips, clips[:2], resume=True)
    a, b = _weights(tmp_path / "full"), _weights(tmp_path / "half")
    assert all(torch.equal(a[k], b[k]) for k in a)
    ha = json.loads((tmp_path / "full" / "state.json").read_text())["history"]
    hb = json.loads((tmp_path / "half" / "state.json").read_text())["history"]
    assert [h["val"] for h in ha] == [h["val"] for h in hb]
    with pytest.raises(OutputExistsError):
        train(tmp_path / "full", clips, clips[:2], cfg, tc)


DDP_SCRIPT = textwrap.dedent(
    """
    import sys, torch
    torch.set_num_threads(1)
    sys.path.insert(0, {root!r})
    from tests.model.conftest import synthetic_clip, tiny_config
    from pets_usd.train import TrainConfig, train
    clips = [synthetic_clip(i) for i in range(8)]
    train(sys.argv[1], clips, clips[:2], tiny_config(), TrainConfig(steps=4, batch_size=4, val_every=4, checkpoint_every=4, seed=3))
    """
)


def test_ddp_two_processes_equal_single_process(tmp_path):
    script = tmp_path / "ddp_train.py"
    script.write_text(DDP_SCRIPT.format(root=str(ROOT)))
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PETS_USD_DEVICE": "cpu"}
    env.pop("WORLD_SIZE", None)
    cmd = [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node", "2", "--master_port", "29533", str(script), str(tmp_path / "ddp")]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    subprocess.run([sys.executable, str(script), str(tmp_path / "single")], env=env, check=True, timeout=300)
    a, b = _weights(tmp_path / "ddp"), _weights(tmp_path / "single")
    assert json.loads((tmp_path / "ddp" / "model.json").read_text())["info"]["world_size"] == 2
    for k in a:
        assert torch.allclose(a[k], b[k], atol=1e-5, rtol=1e-4), k
    train(tmp_path / "init", [synthetic_clip(i) for i in range(8)], None, tiny_config(), TrainConfig(steps=0, batch_size=4, seed=3))
    init = _weights(tmp_path / "init")
    assert any(not torch.allclose(a[k], init[k]) for k in a)  # it really trained
