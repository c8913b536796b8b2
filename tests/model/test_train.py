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

from pets_usd.core.errors import InputError, OutputExistsError
from pets_usd.model import load_model
from pets_usd.model.train import TrainConfig, epoch_order, global_batch, split_indices, train
from tests.model.conftest import synthetic_clip, tiny_config

ROOT = Path(__file__).resolve().parents[2]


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
    from pets_usd.model.train import TrainConfig, train
    clips = [synthetic_clip(i) for i in range(8)]
    train(sys.argv[1], clips, clips[:2], tiny_config(), TrainConfig(steps=4, batch_size=4, val_every=4, checkpoint_every=4, seed=3))
    """
)


def test_ddp_two_processes_equal_single_process(tmp_path):
    script = tmp_path / "ddp_train.py"
    script.write_text(DDP_SCRIPT.format(root=str(ROOT)))
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PETS_USD_DEVICE": "cpu"}
    env.pop("WORLD_SIZE", None)
    # --standalone: a c10d rendezvous on a port the OS picks, so no fixed port can collide
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2", str(script), str(tmp_path / "ddp")]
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


TINY_JSON = {
    "model": {"num_steps": 16, "pointnet_widths": [16, 32], "code_dim": 16, "channels": 16, "hidden": 32, "time_dim": 16,
              "latent_trajectory": 8, "latent_articulation": 8, "num_bg_points": 256, "num_limb_points": 64},
    "train": {"steps": 4, "batch_size": 4, "val_every": 2, "checkpoint_every": 2, "augment_draws": 2},
}


@pytest.fixture(scope="module")
def tiny_corpus(tmp_path_factory):
    """A real two-room corpus written by the project's own `pets-usd synth`."""
    out = tmp_path_factory.mktemp("corpus") / "c"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    subprocess.run([sys.executable, "-m", "pets_usd.cli", "synth", "-o", str(out), "--scenes", "2", "--clips-per-scene", "1",
                    "--min-seconds", "3", "--max-seconds", "3", "--no-progress"], check=True, env=env, timeout=300, capture_output=True)
    return out


def _cli(*args, env=None, timeout=300):
    env = {**os.environ, "OMP_NUM_THREADS": "1", **(env or {})}
    return subprocess.run([sys.executable, "-m", "pets_usd.cli", *args], capture_output=True, text=True, env=env, timeout=timeout)


@pytest.mark.slow
def test_cli_train_resume_eval_on_real_corpus(tiny_corpus, tmp_path):
    cfg = tmp_path / "tiny.json"
    cfg.write_text(json.dumps(TINY_JSON))
    run = tmp_path / "run"
    p = _cli("train", "--data", str(tiny_corpus), "-o", str(run), "--config", str(cfg), "--quiet", "--steps", "2")
    assert p.returncode == 0, p.stderr[-2000:]
    assert json.loads((run / "state.json").read_text())["step"] == 2
    p = _cli("train", "--data", str(tiny_corpus), "-o", str(run), "--resume", "--steps", "4", "--quiet")
    assert p.returncode == 0, p.stderr[-2000:]
    state = json.loads((run / "state.json").read_text())
    assert state["step"] == 4 and [h["step"] for h in state["history"]] == [2, 4] and "val" in state["history"][-1]
    # same command from scratch gives the same weights as 2 + resume 2
    p = _cli("train", "--data", str(tiny_corpus), "-o", str(tmp_path / "run2"), "--config", str(cfg), "--quiet")
    assert p.returncode == 0, p.stderr[-2000:]
    a, b = _weights(run), _weights(tmp_path / "run2")
    assert all(torch.equal(a[k], b[k]) for k in a)
    # an existing run is not overwritten
    p = _cli("train", "--data", str(tiny_corpus), "-o", str(run), "--config", str(cfg), "--quiet")
    assert p.returncode == 3 and "already exists" in p.stderr and len(p.stderr.strip().splitlines()) == 1
    rep = tmp_path / "rep"
    p = _cli("eval", "--checkpoint", str(run), "--data", str(tiny_corpus), "--split", "all", "--samples", "3", "-o", str(rep), "--quiet")
    assert p.returncode == 0, p.stderr[-2000:]
    doc = json.loads((rep / "metrics.json").read_text())
    assert doc["info"]["clips"] >= 2 and doc["metrics"]["floating_cm"] > 0
    assert (rep / "metrics.md").is_file() and (rep / "paths.png").is_file()


def test_cli_bad_inputs_one_line(tmp_path):
    p = _cli("train", "--data", str(tmp_path / "nope"), "-o", str(tmp_path / "r"))
    assert p.returncode == 3 and "corpus folder not found" in p.stderr and "Traceback" not in p.stderr  # bad input: exit 3 (EXIT_INPUT)
    bad = tmp_path / "bad.json"
    bad.write_text('{"model": {"wings": 2}}')
    p = _cli("train", "--data", str(tmp_path), "-o", str(tmp_path / "r"), "--config", str(bad))
    assert p.returncode == 3 and "wings" in p.stderr and str(bad) in p.stderr and len(p.stderr.strip().splitlines()) == 1
    p = _cli("train", "--data", str(tmp_path), "-o", str(tmp_path / "r"), "--resume")
    assert p.returncode == 3 and "Traceback" not in p.stderr
    p = _cli("train", "--data", str(tmp_path), "-o", str(tmp_path / "r"), "--init", str(tmp_path / "nothing"))
    assert p.returncode == 3 and "nothing" in p.stderr and len(p.stderr.strip().splitlines()) == 1


@pytest.mark.slow
def test_cli_torchrun_ddp_on_real_corpus(tiny_corpus, tmp_path):
    cfg = tmp_path / "tiny.json"
    cfg.write_text(json.dumps(TINY_JSON))
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PETS_USD_DEVICE": "cpu"}
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2", "-m", "pets_usd.cli",
           "train", "--data", str(tiny_corpus), "-o", str(tmp_path / "ddp"), "--config", str(cfg), "--quiet"]
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    p = _cli("train", "--data", str(tiny_corpus), "-o", str(tmp_path / "one"), "--config", str(cfg), "--quiet")
    assert p.returncode == 0, p.stderr[-2000:]
    a, b = _weights(tmp_path / "ddp"), _weights(tmp_path / "one")
    for k in a:
        assert torch.allclose(a[k], b[k], atol=1e-5, rtol=1e-4), k


def test_jump_windows_are_read_jump_repeat_times_per_epoch():
    jump = torch.zeros(5, 17, dtype=torch.bool)
    jump[1, 8] = jump[4, 0] = True
    order = epoch_order(jump, 4)
    assert [order.count(i) for i in range(5)] == [1, 4, 1, 1, 4]
    assert epoch_order(jump, 1) == list(range(5))
    # one epoch of global batches over that order reads each jump window four times
    seen = [order[i] for s in range(len(order)) for _, i in global_batch(s, 1, len(order), 0)]
    assert sorted(seen) == sorted(order)


def test_windows_that_settle_into_a_rest_are_read_settle_repeat_times():
    from pets_usd.core.motion import BEHAVIOURS

    walk, sit, lie = (BEHAVIOURS.index(b) for b in ("walk", "sit", "lie"))
    labels = torch.full((4, 9), walk)
    labels[1, 5:] = sit  # walks, then sits: settles
    labels[2] = lie  # lies throughout: already resting, read once
    labels[3, -1] = lie
    jump = torch.zeros(4, 9, dtype=torch.bool)
    jump[3, 2] = True  # a jump that also settles: the larger count
    order = epoch_order(jump, 2, labels, 3)
    assert [order.count(i) for i in range(4)] == [1, 3, 1, 3]
    assert epoch_order(jump, 2, labels, 1) == [0, 1, 2, 3, 3]


def test_init_from_starts_at_the_checkpoints_weights_and_statistics(tmp_path):
    clips = [synthetic_clip(i) for i in range(6)]
    cfg = tiny_config()
    first = train(tmp_path / "first", clips, clips[:2], cfg, TrainConfig(steps=3, batch_size=4, seed=1))
    start = _weights(first.run_dir)
    # zero steps from the checkpoint: the weights and the normalisation are the checkpoint's, not the data's
    other = [synthetic_clip(i + 20) for i in range(6)]
    zero = train(tmp_path / "zero", other, other[:2], cfg, TrainConfig(steps=0, batch_size=4, init_from=str(first.run_dir)))
    again = _weights(zero.run_dir)
    assert all(torch.equal(start[k], again[k]) for k in start)
    fresh = _weights(train(tmp_path / "fresh", other, other[:2], cfg, TrainConfig(steps=0, batch_size=4)).run_dir)
    assert not torch.equal(fresh["dg_std"], start["dg_std"])
    with pytest.raises(InputError, match="architecture"):
        train(tmp_path / "wide", clips, clips[:2], tiny_config(hidden=48), TrainConfig(steps=1, batch_size=4, init_from=str(first.run_dir)))


@pytest.mark.parametrize("part, kept", [("trajectory", "articulation"), ("articulation", "trajectory")])
def test_train_parts_moves_only_that_part(tmp_path, part, kept):
    clips = [synthetic_clip(i) for i in range(6)]
    cfg = tiny_config()
    first = train(tmp_path / "first", clips, clips[:2], cfg, TrainConfig(steps=2, batch_size=4, seed=1))
    start = _weights(first.run_dir)
    tc = TrainConfig(steps=3, batch_size=4, init_from=str(first.run_dir), train_parts=part)
    after = _weights(train(tmp_path / part, clips, clips[:2], cfg, tc).run_dir)
    moved = {k for k in start if not torch.equal(start[k], after[k])}
    assert moved and all(k.startswith(part + ".") for k in moved)
    assert any(k.startswith(kept + ".") for k in start)
    with pytest.raises(ValueError, match="train_parts"):
        TrainConfig.from_dict({"train_parts": "legs"})
