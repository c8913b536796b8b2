"""ClipDataset: the batch contract, scene-held-out splits, the cache, augmentation invariance, bad input."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pets_usd.data import ClipDataset, DataConfig
from pets_usd.core.errors import InputError
from pets_usd.core.geometry.rotations import yaw_of
from pets_usd.core.geometry.se3 import rigid_from_9d
from pets_usd.core.motion import BEHAVIOURS

T = 32


@pytest.fixture(scope="module")
def ds(corpus):
    return ClipDataset(corpus, DataConfig(T=T, n_bg=512, n_limb=64, augment=False), split="all")


def test_batch_contract(ds):
    assert len(ds) > 10
    x = ds[0]
    shapes = {"p_bg": (512, 3), "p_limb": (64, 3), "d_fg": (1,), "g": (T + 1, 4, 4), "dg": (T, 9),
              "a": (T + 1, 25, 3), "jump": (T + 1,), "labels": (T + 1,)}
    dtypes = {"jump": torch.bool, "labels": torch.int64}
    for k, shape in shapes.items():
        assert tuple(x[k].shape) == shape, k
        assert x[k].dtype == dtypes.get(k, torch.float32), k
        if x[k].is_floating_point():
            assert torch.isfinite(x[k]).all()


def test_start_frame_and_relative_steps(ds):
    for i in range(0, len(ds), 5):
        x = ds[i]
        g = x["g"].double().numpy()
        assert np.abs(g[0, :3, 3]).max() < 1e-5  # G_0: zero translation
        assert abs(float(yaw_of(g[0, :3, :3]))) < 1e-5  # and zero yaw
        step = rigid_from_9d(x["dg"].double().numpy())
        assert np.abs(g[:-1] @ step - g[1:]).max() < 1e-4  # G_t = G_{t-1} dG_t
        assert x["d_fg"].item() > 0.05  # the body centre is above the surface it stands on
        labels = x["labels"].numpy()
        assert labels.min() >= 0 and labels.max() < len(BEHAVIOURS)
        jump = np.isin(labels, [BEHAVIOURS.index("jump_up"), BEHAVIOURS.index("jump_down")])
        assert np.array_equal(jump, x["jump"].numpy())
        # the hindsight goal: the window's last root position and heading in the start frame
        scale = ds.template_of(i).skeleton.body_scale
        assert np.allclose(x["goal"].numpy(), g[-1, :3, 3], atol=1e-5 / scale)
        end_yaw = float(yaw_of(g[-1, :3, :3]))
        assert np.allclose(x["goal_heading"].numpy(), [np.sin(end_yaw), np.cos(end_yaw)], atol=1e-5)


def test_values_match_the_usd_shot(ds):
    from pets_usd.usd.animation import read_animation

    clip, start = ds.window(3)
    m = read_animation(clip.shot)
    x = ds[3]
    assert np.allclose(x["a"].numpy(), m.so3[start : start + T + 1], atol=1e-5)
    rel = np.linalg.inv(m.root[start]) @ m.root[start + T]
    g = x["g"].double().numpy()
    assert np.allclose(np.linalg.inv(g[0]) @ g[-1], rel, atol=1e-4)
    assert [BEHAVIOURS[i] for i in x["labels"].tolist()] == m.labels[start : start + T + 1]


def test_background_points_near_start_in_start_frame(ds):
    x = ds[0]
    p = x["p_bg"].numpy()
    assert np.linalg.norm(p[:, [0, 2]], axis=1).max() < 3.0 + 2.5  # triangles within 3 m (plus their size)
    # the procedural floor is world y = 0, so in the start frame (origin at the root) it lies at
    # minus the root's height, whether the clip starts on the floor or on a piece of furniture;
    # the floor is most of a room's area within 3 m (0.06 m: the crouch plus float32 slack)
    clip, start = ds.window(0)
    floor = -clip.root[start][1, 3]
    assert (np.abs(p[:, 1] - floor) < 0.06).mean() > 0.2
    limb = x["p_limb"].numpy()
    assert limb[:, 1].max() < 0.2  # legs and paws of the rest mesh


def test_split_holds_out_whole_scenes(corpus):
    cfg = DataConfig(T=T, n_bg=64, n_limb=16, val_fraction=0.34)
    train, val = ClipDataset(corpus, cfg, "train"), ClipDataset(corpus, cfg, "val")
    every = ClipDataset(corpus, cfg, "all")
    tr = {c.scene_id for c in train.clips}
    va = {c.scene_id for c in val.clips}
    assert tr and va and not (tr & va)
    assert len(train) + len(val) == len(every)
    assert {c.scene_id for c in ClipDataset(corpus, cfg, "val").clips} == va  # deterministic


def test_cache_gives_identical_samples(corpus, tmp_path):
    cfg = DataConfig(T=T, n_bg=256, n_limb=32, augment=False, cache_dir=tmp_path)
    cold = ClipDataset(corpus, cfg, "all")
    assert cold.cache_hits == 0
    warm = ClipDataset(corpus, cfg, "all")
    assert warm.cache_hits == 6
    assert len(cold) == len(warm)
    for i in (0, len(cold) - 1):
        a, b = cold[i], warm[i]
        for k in a:
            assert torch.equal(a[k], b[k]), k
    assert all(p.suffix == ".safetensors" for p in tmp_path.iterdir())


def test_augmentation_moves_the_world_but_changes_nothing_in_the_start_frame(corpus):
    from pets_usd.data.augment import random_yaw_translation

    ds = ClipDataset(corpus, DataConfig(T=T, n_bg=256, n_limb=32, augment=True), "all")
    xf = random_yaw_translation(np.random.default_rng(3))
    assert abs(float(yaw_of(xf[:3, :3]))) > 0.1 and np.abs(xf[:3, 3]).max() > 0.1
    plain = ds.sample(2, np.random.default_rng(9), augment=False)
    moved = ds.sample(2, np.random.default_rng(9), augment=False, transform=xf)
    for k in plain:
        assert torch.allclose(plain[k].double(), moved[k].double(), atol=2e-4), k
    # __getitem__ with augmentation draws new background points each time, same motion tensors
    a, b = ds[2], ds[2]
    assert not torch.equal(a["p_bg"], b["p_bg"])
    for k in ("g", "dg", "a", "labels", "jump", "p_limb"):
        assert torch.allclose(a[k].double(), b[k].double(), atol=2e-4), k


def test_dataloader_batches(ds):
    loader = torch.utils.data.DataLoader(ds, batch_size=4, shuffle=False)
    batch = next(iter(loader))
    assert batch["g"].shape == (4, T + 1, 4, 4) and batch["p_bg"].shape == (4, 512, 3)


def test_bad_input(tmp_path):
    with pytest.raises(InputError, match="no USD shots"):
        ClipDataset(tmp_path)
    with pytest.raises(InputError, match="not a folder"):
        ClipDataset(tmp_path / "missing")
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.CreateNew(str(tmp_path / "empty.usda"))
    UsdGeom.Xform.Define(stage, "/World")
    stage.GetRootLayer().Save()
    with pytest.raises(InputError, match="no USD shots"):  # a stage without an animated pet is not a shot
        ClipDataset(tmp_path)
    del stage
    (tmp_path / "broken.usda").write_text("#usda 1.0\nthis is not usd\n")
    with pytest.raises(InputError, match="broken.usda"):
        ClipDataset(tmp_path)


def test_short_clips_are_skipped_with_a_warning(corpus):
    import json

    longest = max(c["frames"] for s in json.loads((corpus / "corpus.json").read_text())["scenes"] for c in s["clips"])
    with pytest.warns(UserWarning, match="fewer than"):
        ds = ClipDataset(corpus, DataConfig(T=longest, n_bg=16, n_limb=8), "all")  # a window needs T + 1 frames
    assert len(ds) == 0


def test_start_height_offset_starts_off_the_surface_and_eases_back(corpus):
    """The window (and its history) start ``offset`` up, then follow the ground truth after the ramp."""
    ramp = 8
    base = dict(T=32, n_bg=16, n_limb=8, history_frames=4, body_units=True)
    plain = ClipDataset(corpus, DataConfig(**base), "all")
    noisy = ClipDataset(corpus, DataConfig(**base, start_height_noise_m=0.05, start_height_ramp_frames=ramp), "all")
    index = len(plain) - 1  # a window with a history (not at its clip's start)
    assert plain.window(index)[1] > 0
    eye = np.eye(4)
    a = plain.sample(index, np.random.default_rng(3), True, transform=eye)
    b = noisy.sample(index, np.random.default_rng(3), True, transform=eye)
    offset = np.random.default_rng(3).normal(0.0, 0.05)  # the first draw of the window's rng (body units)
    dy = (b["g"][:, 1, 3] - a["g"][:, 1, 3]).numpy().astype(np.float64)
    # the start frame moved up with the window's start: relative heights drop by the offset once eased back
    assert abs(dy[0]) < 1e-6
    np.testing.assert_allclose(dy[ramp:], -offset, atol=1e-5)
    assert np.all(np.diff(dy[: ramp + 1]) * np.sign(-offset) >= -1e-6)  # monotone ease, no overshoot
    # the history moved with the start: in the start frame it is the ground truth's
    np.testing.assert_allclose(b["hist"].numpy(), a["hist"].numpy(), atol=1e-5)
