"""Checkpoints: safetensors + JSON round trip; pickles and mismatched files are refused."""

from __future__ import annotations

import json
import pickle

import pytest
import torch

from pets_usd.core.errors import InputError
from pets_usd.model import MotionModel, load_model, save_model
from pets_usd.model.checkpoint import DEFAULT_CHECKPOINT, load_default_model
from tests.model.conftest import synthetic_clip, tiny_config


def _cond():
    c = synthetic_clip(2)
    return {"p_bg": c["p_bg"], "p_limb": c["p_limb"], "d_fg": c["d_fg"]}


def test_save_load_identical_outputs(tmp_path):
    torch.manual_seed(0)
    m = MotionModel(tiny_config()).eval()
    w = save_model(m, tmp_path / "ck", info={"note": "x"})
    assert w.suffix == ".safetensors" and (tmp_path / "ck.json").is_file()
    m2 = load_model(w)
    g1, a1 = m.sample(_cond(), 3, torch.Generator().manual_seed(1))
    g2, a2 = m2.sample(_cond(), 3, torch.Generator().manual_seed(1))
    assert torch.equal(g1, g2) and torch.equal(a1, a2)
    assert m2.checkpoint_info == {"note": "x"}
    # saving twice gives byte-identical files
    save_model(m2, tmp_path / "ck2")
    assert (tmp_path / "ck.safetensors").read_bytes() == (tmp_path / "ck2.safetensors").read_bytes()


def test_save_refuses_overwrite_without_force(tmp_path):
    m = MotionModel(tiny_config())
    save_model(m, tmp_path / "ck")
    with pytest.raises(Exception, match="already exists"):
        save_model(m, tmp_path / "ck")
    save_model(m, tmp_path / "ck", force=True)


def test_refuses_pickle(tmp_path):
    m = MotionModel(tiny_config())
    save_model(m, tmp_path / "ck")
    torch.save(m.state_dict(), tmp_path / "ck.safetensors")
    with pytest.raises(InputError, match="pickle"):
        load_model(tmp_path / "ck.safetensors")
    (tmp_path / "ck.safetensors").write_bytes(pickle.dumps({"a": 1}))
    with pytest.raises(InputError, match="pickle"):
        load_model(tmp_path / "ck.safetensors")


def test_safetensors_whose_header_length_starts_like_a_pickle_loads(tmp_path):
    # a header length of 0x..80 bytes makes the file's first byte 0x80, the pickle protocol
    # marker: found when a trained checkpoint was refused as a pickle
    from safetensors.torch import save_file

    from pets_usd.model.checkpoint import check_safetensors, read_tensors

    for pad in range(300):
        path = tmp_path / "t.safetensors"
        save_file({"w": torch.zeros(3)}, str(path), metadata={"pad": "x" * pad})
        if path.read_bytes()[0] == 0x80:
            break
    else:
        pytest.fail("no header length with low byte 0x80 in 300 paddings")
    check_safetensors(path)
    assert torch.equal(read_tensors(path)["w"], torch.zeros(3))


def test_refuses_shape_mismatch(tmp_path):
    save_model(MotionModel(tiny_config(code_dim=16)), tmp_path / "a")
    save_model(MotionModel(tiny_config(code_dim=24)), tmp_path / "b")
    # weights of b with the config of a
    (tmp_path / "b.json").write_text((tmp_path / "a.json").read_text())
    with pytest.raises(InputError, match="shape mismatch") as exc:
        load_model(tmp_path / "b.safetensors")
    assert str(tmp_path / "b.safetensors") in str(exc.value)


def test_refuses_garbage_missing_config_and_bad_json(tmp_path):
    save_model(MotionModel(tiny_config()), tmp_path / "x")
    (tmp_path / "x.json").write_text("{}")
    with pytest.raises(InputError, match="format"):
        load_model(tmp_path / "x.safetensors")
    save_model(MotionModel(tiny_config()), tmp_path / "y")
    (tmp_path / "y.safetensors").write_bytes(b"hello world, not tensors")
    with pytest.raises(InputError, match="not a safetensors"):
        load_model(tmp_path / "y.safetensors")
    save_model(MotionModel(tiny_config()), tmp_path / "z")
    (tmp_path / "z.json").unlink()
    with pytest.raises(InputError, match="config JSON not found"):
        load_model(tmp_path / "z.safetensors")
    save_model(MotionModel(tiny_config()), tmp_path / "u")
    doc = json.loads((tmp_path / "u.json").read_text())
    doc["model_config"]["bogus"] = 1
    (tmp_path / "u.json").write_text(json.dumps(doc))
    with pytest.raises(InputError, match="bogus"):
        load_model(tmp_path / "u.safetensors")


def test_default_checkpoint_loads_and_samples():
    if not (DEFAULT_CHECKPOINT / "model.safetensors").is_file():
        pytest.skip("default checkpoint not trained yet")
    assert (DEFAULT_CHECKPOINT / "model.safetensors").stat().st_size <= 20 * 1024 * 1024
    m = load_default_model()
    c = synthetic_clip(0, T=m.cfg.num_steps, n_bg=2048, n_limb=256)
    g, a = m.sample({"p_bg": c["p_bg"], "p_limb": c["p_limb"], "d_fg": c["d_fg"]}, 2, torch.Generator().manual_seed(0))
    assert g.shape == (2, m.cfg.num_steps + 1, 4, 4) and torch.isfinite(g).all() and torch.isfinite(a).all()


def test_config_saved_before_the_floating_loss_keys_keeps_its_training_meaning(tmp_path):
    save_model(MotionModel(tiny_config()), tmp_path / "ck")
    doc = json.loads((tmp_path / "ck.json").read_text())
    assert doc["model_config"]["cdd_unit_m"] == 0.01 and doc["model_config"]["cdd_prior_weight"] == 0.1
    for key in ("cdd_unit_m", "cdd_prior_weight"):
        del doc["model_config"][key]
    (tmp_path / "ck.json").write_text(json.dumps(doc))
    cfg = load_model(tmp_path / "ck.safetensors").cfg
    assert cfg.cdd_unit_m == 1.0 and cfg.cdd_prior_weight == 0.0
