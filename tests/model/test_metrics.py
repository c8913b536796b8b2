"""Motion metrics on hand-made motions with known answers."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pets_usd.model import metrics


def _floor(n=41):
    xs = torch.linspace(-1, 1, n)
    gx, gz = torch.meshgrid(xs, xs, indexing="ij")
    return torch.stack([gx.flatten(), torch.zeros(n * n), gz.flatten()], -1)


def _path(F=10, speed=0.0, height=0.0):
    g = torch.eye(4).repeat(F, 1, 1)
    g[:, 2, 3] = torch.arange(F) * speed
    g[:, 1, 3] = height
    return g


def test_recon_and_diversity_l1():
    a, b = _path(), _path(height=0.3)
    assert abs(metrics.recon_l1(b, a) - 0.1) < 1e-6
    mask = torch.zeros(10, dtype=torch.bool)
    mask[:5] = True
    b[5:, 0, 3] = 9.0
    assert abs(metrics.recon_l1(b, a, mask) - 0.1) < 1e-6  # masked frames ignored
    s = torch.stack([_path(height=0.3), _path(height=-0.6)])
    assert abs(metrics.diversity_l1(s, a) - 0.15) < 1e-6


def test_floating_error_grows_with_height_and_ignores_jumps():
    bg = _floor()
    limb = torch.zeros(1, 3)
    low = metrics.floating_error(_path()[None], limb, bg)
    high = metrics.floating_error(_path(height=0.2)[None], limb, bg)
    assert low < 1e-3 and abs(high - 0.2) < 1e-3
    g = _path()[None].clone()
    g[0, 3:5, 1, 3] = 0.5  # a jump
    jump = torch.zeros(10, dtype=torch.bool)
    jump[3:5] = True
    assert metrics.floating_error(g, limb, bg, ~jump) < 1e-3
    assert metrics.floating_error(g, limb, bg) > 0.05


def test_signed_heights_split_penetration_from_floating():
    bg = _floor()
    pts = torch.tensor([[0.0, 0.1, 0.0], [0.0, -0.07, 0.0]])
    h = metrics.signed_heights(pts, bg)
    assert torch.allclose(h, torch.tensor([0.1, -0.07]), atol=1e-4)
    pen, flo = metrics.penetration_floating(torch.tensor([0.1, -0.07, 0.0, 0.0]))
    assert abs(pen - 0.0175) < 1e-6 and abs(flo - 0.025) < 1e-6


def test_skating_ratio():
    F = 10
    paws = torch.zeros(F, 1, 3)
    heights = torch.zeros(F, 1)
    assert metrics.skating_ratio(paws, heights, 30.0) == 0.0  # planted paw
    paws[:, 0, 0] = torch.arange(F) * 0.05  # 1.5 m/s while in contact
    assert metrics.skating_ratio(paws, heights, 30.0) == 1.0
    assert metrics.skating_ratio(paws, heights + 0.2, 30.0) == 0.0  # in the air: no contact


def test_jerk_zero_for_constant_velocity_and_known_for_cubic():
    t = torch.arange(12, dtype=torch.float64) / 30.0
    lin = torch.stack([t, 0 * t, 0 * t], -1)[:, None]
    assert metrics.jerk(lin, 30.0) < 1e-6
    cub = torch.stack([t**3, 0 * t, 0 * t], -1)[:, None]
    assert abs(metrics.jerk(cub, 30.0) - 6.0) < 1e-6  # d3/dt3 t^3 = 6


def test_apd_and_min_ade():
    a = torch.zeros(5, 2, 3)
    b = torch.ones(5, 2, 3)
    s = torch.stack([a, b, a])
    expected = (3**0.5 + 0 + 3**0.5) / 3
    assert abs(metrics.apd(s) - expected) < 1e-6
    assert metrics.apd(s[:1]) == 0.0
    assert metrics.min_ade(s, b) == 0.0
    assert abs(metrics.min_ade(torch.stack([a]), b) - 3**0.5) < 1e-6
    assert abs(metrics.mean_ade(s, b) - 2 * 3**0.5 / 3) < 1e-6  # two of the three samples are sqrt(3) away


def test_evaluate_report_files_and_ground_truth_reference(tmp_path):
    import json

    from pets_usd.model.evaluate import METRICS, evaluate, write_report
    from pets_usd.model import MotionModel
    from tests.model.conftest import synthetic_clip, tiny_config

    torch.manual_seed(0)
    clips = [synthetic_clip(i) for i in range(3)]
    clips[0]["jump"][5:9] = True
    res = evaluate(MotionModel(tiny_config()), clips, num_samples=3, seed=1)
    assert set(res.metrics) == set(METRICS) and len(res.per_clip) == 3
    # no NaN, but for the locomotion-run figures: undefined without a run of >= 1 s (these clips are 16 steps)
    runs_only = {"stride_law_share", "glide_fraction", "duty_factor"}
    assert all(v == v for k, v in res.metrics.items() if k not in runs_only)
    assert res.metrics["diversity_l1_cm"] > 0 and res.metrics["apd_path_cm"] > 0
    assert res.reference["penetration_cm"] == 0.0  # synthetic cats walk on the floor
    torch.manual_seed(0)  # the same weights as the model above
    again = evaluate(MotionModel(tiny_config()), clips, num_samples=3, seed=1)
    paths = write_report(res, tmp_path / "rep")
    assert [p.name for p in paths] == ["metrics.json", "metrics.md", "paths.png", "per_clip.png"]
    doc = json.loads((tmp_path / "rep" / "metrics.json").read_text())
    assert doc["metrics"]["floating_cm"] == res.metrics["floating_cm"]
    assert "| ground truth |" in (tmp_path / "rep" / "metrics.md").read_text()
    assert (tmp_path / "rep" / "paths.png").read_bytes()[:4] == b"\x89PNG"
    import pytest

    with pytest.raises(Exception, match="already exists"):
        write_report(res, tmp_path / "rep")
    # fixed seed: the same model and clips give the same figures, exactly (not merely floats)
    for a, b in ((again.metrics, res.metrics), (again.reference, res.reference)):
        assert a.keys() == b.keys()
        np.testing.assert_array_equal([a[k] for k in sorted(a)], [b[k] for k in sorted(b)])  # NaN equals NaN here


def test_cli_eval_refuses_pickle_checkpoint_in_one_line(tmp_path):
    import subprocess
    import sys

    bad = tmp_path / "model.safetensors"
    torch.save({"w": torch.zeros(2)}, bad)
    (tmp_path / "model.json").write_text("{}")
    proc = subprocess.run([sys.executable, "-m", "pets_usd.cli", "eval", "--checkpoint", str(bad), "--data", str(tmp_path), "-o", str(tmp_path / "r")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 3  # bad input: exit 3 (EXIT_INPUT)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert str(bad) in lines[0] and "pickle" in lines[0]


def test_ablation_json_rows_and_seed_means(tmp_path):
    import json

    from pets_usd.model.evaluate import write_ablation_json

    for name, value in {"a": 1.0, "b": 3.0}.items():
        (tmp_path / name).mkdir()
        (tmp_path / name / "metrics.json").write_text(json.dumps({"metrics": {"floating_cm": value, "recon_l1_cm": 2 * value}}))
    rows = write_ablation_json({"full": [tmp_path / "a", tmp_path / "b"], "full (seed 0)": tmp_path / "a"}, tmp_path / "ablation.json")
    assert rows == json.loads((tmp_path / "ablation.json").read_text())
    assert rows[0] == {"name": "full", "recon_l1_cm": 4.0, "floating_cm": 2.0}
    assert rows[1] == {"name": "full (seed 0)", "recon_l1_cm": 2.0, "floating_cm": 1.0}


def test_paired_difference_compares_each_clip_with_itself():
    from pets_usd.model.evaluate import paired_difference

    # clip values vary far more between clips (0..9) than between models (a is 0.1 lower on each),
    # so only a paired comparison finds the difference: its interval lies below zero
    a = [{"per_clip": [{"floating_cm": c - 0.1} for c in range(10)]}, {"per_clip": [{"floating_cm": c + 0.4} for c in range(10)]}]
    b = [{"per_clip": [{"floating_cm": float(c)} for c in range(10)]}, {"per_clip": [{"floating_cm": c + 0.5} for c in range(10)]}]
    d = paired_difference(a, b, "floating_cm")
    assert d["pairs"] == 20 and abs(d["mean"] + 0.1) < 1e-9 and d["hi"] < 0 and d["a_lower_share"] == 1.0
    with pytest.raises(ValueError, match="same clips"):
        paired_difference(a, [{"per_clip": b[0]["per_clip"][:5]}, b[1]], "floating_cm")
