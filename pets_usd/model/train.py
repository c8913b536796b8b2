"""Training loop of the motion model: fixed seeds, exact resume, periodic validation, DDP.

Run under ``torchrun --nproc_per_node N`` it trains data-parallel (gloo on CPU, nccl on GPU):
each process takes every N-th sample of the same global batch, so N processes compute the same
update as one process on the whole batch. All randomness (data order, reparameterisation noise)
is drawn per sample from generators seeded by (seed, step, position), so a resumed run continues
exactly as an uninterrupted one. The paper's augmentation (a random yaw + shift of motion and
scene together) is the dataset's (pets_usd.data.augment): the training split is read
``augment_draws`` times into memory and epoch e reads pass e % augment_draws.

Run folder layout::

    RUN_DIR/config.json          model + train config
    RUN_DIR/state.safetensors    model + optimiser tensors (resume)
    RUN_DIR/state.json           step, optimiser scalars, history
    RUN_DIR/model.safetensors    latest weights (+ model.json): what eval/generate load
    RUN_DIR/log.jsonl            one JSON line per validation
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import torch

from pets_usd.core.errors import InputError, OutputExistsError, PetsError
from pets_usd.core.io import atomic_write_text
from pets_usd.model.checkpoint import load_model, read_tensors, save_model, write_tensors
from pets_usd.model.config import ModelConfig
from pets_usd.model.motion_model import MotionModel, rest_frames

log = logging.getLogger(__name__)

BATCH_KEYS = ("p_bg", "p_limb", "d_fg", "g", "dg", "a", "jump", "labels", "goal", "goal_mask", "goal_label", "goal_heading", "a_prev", "hist", "rest")
LOSS_KEYS = ("loss", "recon_dg", "path", "heading", "tilt", "height", "kl_g", "cdd", "cdd_prior", "goal_end", "recon_a", "kl_a", "paw", "skate")


@dataclass
class TrainConfig:
    """Optimisation settings (paper: Adam, lr 5e-4, batch 16; the rest are this project's).

    Example:
        >>> TrainConfig.from_dict({"steps": 10}).steps
        10
    """

    steps: int = 3000
    batch_size: int = 16  # global batch (split across DDP processes)
    lr: float = 5e-4
    seed: int = 0
    val_every: int = 250
    checkpoint_every: int = 250
    val_fraction: float = 0.1  # held out when the dataset has no split of its own
    max_val_clips: int = 64
    grad_clip: float = 1.0
    augment_draws: int = 2  # passes over an augmenting dataset held in memory; epoch e uses pass e % draws
    num_threads: int = 0  # torch.set_num_threads (0 = leave as is)
    # each training window with a jump frame is read this many times per epoch (1 = as often as
    # the rest; jumps are 166 of the 1909 training windows of the shipped corpus). Measured with 4
    # (session 6): the raw gait degraded in both trainings that used it (ModelConfig.goal_end_weight).
    # Session 11, 4 with settle_repeat 4 alone, seeds 0 and 1: goals with the behaviour 12 / 19 %
    # (procedural), 10 / 10 % (bedroom), against the shipped recipe's 29 / 21 % and 14 / 6 %.
    # Session 12, 4 with settle_repeat 4 from step 4000 to 10000 on a corpus with 6x the jumps:
    # 29 / 14 %, but the raw paws glide in 59 / 73 % of locomotion runs (shipped 3 / 0 %)
    jump_repeat: int = 1
    # each window that settles into a rest (ends in sit, lie or groom and starts in something
    # else) is read this many times per epoch: such transitions are 109 of the 1909 training
    # windows, and they are what a goal with an arrival behaviour asks for. Session 7, with
    # ModelConfig.tilt_weight 1.0 and 3: goals reached 13 % (tilt alone 29 %, shipped 60 %)
    settle_repeat: int = 1
    # a checkpoint folder whose weights and data statistics the run starts from (fine-tuning; its
    # architecture must match the model config); empty: fresh weights
    init_from: str = ""
    # which weights the optimiser moves: "all", "trajectory" (the articulation VAE kept as it is) or
    # "articulation" (the trajectory VAE kept: the articulation re-learns on what it now decodes)
    train_parts: str = "all"

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "TrainConfig":
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"unknown train config keys: {', '.join(unknown)}")
        cfg = cls(**d)
        if cfg.steps < 0 or cfg.batch_size < 1 or cfg.lr <= 0 or cfg.jump_repeat < 1 or cfg.settle_repeat < 1:
            raise ValueError("steps >= 0, batch_size >= 1, lr > 0, jump_repeat >= 1 and settle_repeat >= 1 are required")
        if cfg.train_parts not in ("all", "trajectory", "articulation"):
            raise ValueError(f"train_parts must be 'all', 'trajectory' or 'articulation', got {cfg.train_parts!r}")
        return cfg


def read_config_file(path: str | os.PathLike, sections: tuple[str, ...] | None = None) -> tuple[ModelConfig, TrainConfig]:
    """Read ``{"model": {...}, "train": {...}}`` (either part optional) from a JSON file.

    ``sections`` names the only keys read (others are ignored: a run's state.json)."""
    p = Path(path)
    try:
        doc = json.loads(p.read_text())
    except FileNotFoundError:
        raise InputError(p, "config file not found") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(p, f"not valid JSON ({exc})") from None
    if isinstance(doc, dict) and sections:
        doc = {k: v for k, v in doc.items() if k in sections}
    if not isinstance(doc, dict) or set(doc) - {"model", "train"}:
        raise InputError(p, "expected a JSON object with only 'model' and 'train' sections")
    try:
        return ModelConfig.from_dict(doc.get("model", {})), TrainConfig.from_dict(doc.get("train", {}))
    except (TypeError, ValueError) as exc:
        raise InputError(p, str(exc)) from None


# ---- data ---------------------------------------------------------------------------------------
def stack_clips(dataset, indices: Sequence[int], progress: bool = False) -> dict[str, torch.Tensor]:
    """Load clips ``dataset[i]`` (unbatched dicts) and stack them: {key: [N, ...]}."""
    from tqdm import tqdm

    items = [dataset[int(i)] for i in tqdm(indices, desc="loading clips", disable=not progress, leave=False)]
    if not items:
        return {}
    keys = [k for k in BATCH_KEYS if k in items[0]]
    return {k: torch.stack([torch.as_tensor(it[k]) for it in items]) for k in keys}


def split_indices(n: int, val_fraction: float, seed: int) -> tuple[list[int], list[int]]:
    """Deterministic (train, val) split of range(n); at least one of each when n >= 2."""
    g = torch.Generator().manual_seed(10_007 + seed)
    perm = torch.randperm(n, generator=g).tolist()
    n_val = min(n - 1, max(1, round(n * val_fraction))) if n >= 2 else 0
    return sorted(perm[n_val:]), sorted(perm[:n_val])


def spread(n: int, k: int | None) -> list[int]:
    """At most ``k`` indices spread evenly over range(n) (all of them when k is None or >= n).

    Example:
        >>> spread(10, 3)
        [0, 4, 9]
    """
    if k is None or k >= n:
        return list(range(n))
    if k <= 1:
        return [0][:k]
    return sorted({round(i * (n - 1) / (k - 1)) for i in range(k)})


def sample_generator(seed: int, step: int, position: int, stream: int) -> torch.Generator:
    """Generator for one sample of one step (stream 1: latent noise)."""
    return torch.Generator().manual_seed(((seed * 1_000_003 + step) * 4096 + position) * 4 + stream)


def global_batch(step: int, batch_size: int, n: int, seed: int) -> list[tuple[int, int]]:
    """(epoch, index into the training set) of each sample of the global batch of ``step``:
    a fresh seeded shuffle every epoch."""
    out = []
    for k in range(step * batch_size, (step + 1) * batch_size):
        epoch, pos = divmod(k, n)
        out.append((epoch, _epoch_perm(epoch, n, seed)[pos]))
    return out


_PERM_CACHE: dict[tuple[int, int, int], list[int]] = {}


def _epoch_perm(epoch: int, n: int, seed: int) -> list[int]:
    key = (epoch, n, seed)
    if key not in _PERM_CACHE:
        if len(_PERM_CACHE) > 8:
            _PERM_CACHE.clear()
        _PERM_CACHE[key] = torch.randperm(n, generator=torch.Generator().manual_seed(seed * 7919 + epoch)).tolist()
    return _PERM_CACHE[key]


def epoch_order(jump: torch.Tensor, repeat: int, labels: torch.Tensor | None = None, settle_repeat: int = 1) -> list[int]:
    """Training-set indices one epoch reads: every window once, those with a jump frame
    (``jump`` [N, T+1] bool) ``repeat`` times, and those that settle into a rest (``labels``
    [N, T+1] behaviour ids: the last frame's is sit, lie or groom and the first frame's is not)
    ``settle_repeat`` times; a window that does both is read the larger number of times.

    Example:
        >>> epoch_order(torch.tensor([[False, False], [False, True], [False, False]]), 3)
        [0, 1, 1, 1, 2]
        >>> epoch_order(torch.zeros(2, 2, dtype=torch.bool), 3, torch.tensor([[1, 4], [4, 4]]), 2)
        [0, 0, 1]
    """
    has_jump = jump.flatten(1).any(dim=1).tolist()
    settles = [False] * len(has_jump)
    if labels is not None:
        end, first = labels[:, -1], labels[:, 0]
        settles = (rest_frames(end) & (end != first)).tolist()
    reads = [max(repeat if j else 1, settle_repeat if st else 1) for j, st in zip(has_jump, settles)]
    return [i for i, r in enumerate(reads) for _ in range(r)]


def make_batch(draws: Sequence[Mapping[str, torch.Tensor]], items: Sequence[tuple[int, int]]) -> dict[str, torch.Tensor]:
    """Gather one (local) batch from (epoch, index) items; epoch e reads augmentation pass e % len(draws)."""
    keys = list(draws[0])
    return {k: torch.stack([draws[e % len(draws)][k][i] for e, i in items]) for k in keys}


def latent_noise(model_cfg: ModelConfig, seed: int, step: int, positions: Sequence[int]
                 ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Reparameterisation noise [b, Z_G], [b, Z_A], prior draws [b, Z_G] and the uniform draws
    [b, 2] of the goal dropout and the decoded-trajectory share, for the samples at ``positions``."""
    eg, ea, zp, u = [], [], [], []
    for pos in positions:
        g = sample_generator(seed, step, pos, 1)
        eg.append(torch.randn(model_cfg.latent_trajectory, generator=g))
        ea.append(torch.randn(model_cfg.latent_articulation, generator=g))
        zp.append(torch.randn(model_cfg.latent_trajectory, generator=sample_generator(seed, step, pos, 2)))
        u.append(torch.rand(2, generator=sample_generator(seed, step, pos, 3)))
    return torch.stack(eg), torch.stack(ea), torch.stack(zp), torch.stack(u)


# ---- distributed --------------------------------------------------------------------------------
@dataclass
class DistInfo:
    rank: int = 0
    world: int = 1
    device: str = "cpu"

    @property
    def main(self) -> bool:
        return self.rank == 0


def init_distributed() -> DistInfo:
    """Join the torchrun process group when WORLD_SIZE > 1 (gloo on CPU, nccl on GPU)."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world <= 1:
        return DistInfo(device="cuda" if torch.cuda.is_available() and os.environ.get("PETS_USD_DEVICE") == "cuda" else "cpu")
    import torch.distributed as dist

    use_cuda = torch.cuda.is_available() and os.environ.get("PETS_USD_DEVICE", "cuda" if torch.cuda.is_available() else "cpu") == "cuda"
    if not dist.is_initialized():
        dist.init_process_group(backend="nccl" if use_cuda else "gloo")
    rank = dist.get_rank()
    device = "cpu"
    if use_cuda:
        local = int(os.environ.get("LOCAL_RANK", "0"))
        torch.cuda.set_device(local)
        device = f"cuda:{local}"
    return DistInfo(rank=rank, world=dist.get_world_size(), device=device)


# ---- state --------------------------------------------------------------------------------------
def _save_state(run_dir: Path, model: MotionModel, opt: torch.optim.Optimizer, step: int, history: list, model_cfg, train_cfg, info) -> None:
    tensors = {f"model.{k}": v for k, v in model.state_dict().items()}
    osd = opt.state_dict()
    scalars: dict[str, Any] = {"param_groups": osd["param_groups"], "state": {}}
    for pid, st in osd["state"].items():
        entry = {}
        for k, v in st.items():
            if torch.is_tensor(v) and v.dim() > 0:
                tensors[f"optim.{pid}.{k}"] = v
            else:
                entry[k] = float(v)
        scalars["state"][str(pid)] = entry
    write_tensors(tensors, run_dir / "state.safetensors", force=True)
    doc = {"step": step, "optimizer": scalars, "history": history, "model": model_cfg.to_dict(), "train": train_cfg.to_dict()}
    atomic_write_text(run_dir / "state.json", json.dumps(doc, indent=1, sort_keys=True) + "\n", force=True)
    save_model(model, run_dir / "model", info={**info, "step": step}, force=True)


def _load_state(run_dir: Path, model: MotionModel, opt: torch.optim.Optimizer) -> tuple[int, list]:
    from pets_usd.model.checkpoint import load_state

    sj = run_dir / "state.json"
    if not sj.is_file():
        raise InputError(run_dir, "nothing to resume (no state.json)")
    doc = json.loads(sj.read_text())
    tensors = read_tensors(run_dir / "state.safetensors")
    load_state(model, {k[6:]: v for k, v in tensors.items() if k.startswith("model.")}, run_dir / "state.safetensors")
    state: dict[int, dict] = {}
    for pid, entry in doc["optimizer"]["state"].items():
        st = {k: torch.tensor(v) for k, v in entry.items()}
        for k, v in tensors.items():
            if k.startswith(f"optim.{pid}."):
                st[k[len(f"optim.{pid}.") :]] = v
        state[int(pid)] = st
    opt.load_state_dict({"state": state, "param_groups": doc["optimizer"]["param_groups"]})
    return int(doc["step"]), list(doc.get("history", []))


def _init_weights(model: MotionModel, checkpoint: str) -> None:
    """Start from a checkpoint's weights and statistics (the normalisation its weights were trained with)."""
    source = load_model(checkpoint)
    try:
        model.load_state_dict(source.state_dict())
    except RuntimeError as err:
        raise InputError(checkpoint, f"its architecture does not match the model config ({str(err).splitlines()[0]})") from None


@torch.no_grad()
def validate(model: MotionModel, data: Mapping[str, torch.Tensor], chunk: int = 16) -> dict[str, float]:
    """Mean loss terms over a stacked split (posterior means, no augmentation)."""
    n = next(iter(data.values())).shape[0]
    sums = {k: 0.0 for k in LOSS_KEYS}
    was = model.training
    model.eval()
    for s in range(0, n, chunk):
        batch = {k: v[s : s + chunk] for k, v in data.items()}
        out = model(batch)
        b = batch["g"].shape[0]
        for k in LOSS_KEYS:
            sums[k] += float(out[k]) * b
    model.train(was)
    return {k: v / n for k, v in sums.items()}


@dataclass
class TrainResult:
    run_dir: Path
    steps: int
    seconds: float
    history: list = field(default_factory=list)
    final_val: dict = field(default_factory=dict)


def train(
    run_dir: str | os.PathLike,
    train_set,
    val_set=None,
    model_cfg: ModelConfig | None = None,
    train_cfg: TrainConfig | None = None,
    resume: bool = False,
    force: bool = False,
    progress: bool = False,
    info: Mapping[str, Any] | None = None,
    stop_after: int | None = None,
) -> TrainResult:
    """Train a MotionModel on clip datasets and write the run folder.

    Args:
        run_dir: output folder (refused when it holds a run, unless ``resume`` or ``force``).
        train_set, val_set: datasets of unbatched clip dicts (the pets_usd.data batch contract);
            ``val_set`` None holds out ``train_cfg.val_fraction`` of ``train_set``.
        resume: continue from ``run_dir/state.*`` (configs are taken from the run).
        stop_after: stop (with a saved state) after this many steps in this call (tests of resume).
        info: provenance recorded in the checkpoint JSON (e.g. the data folder).

    Returns:
        TrainResult with the validation history.

    Example:
        >>> from pets_usd.data import ClipDataset  # doctest: +SKIP
        >>> train("runs/a", ClipDataset("corpus"), train_cfg=TrainConfig(steps=100))  # doctest: +SKIP
    """
    from tqdm import tqdm

    run_dir = Path(run_dir)
    dist_info = init_distributed()
    if resume:
        sj = run_dir / "state.json"
        if not sj.is_file():
            raise InputError(run_dir, "nothing to resume (no state.json)")
        doc = json.loads(sj.read_text())
        model_cfg = ModelConfig.from_saved(doc["model"])
        tc = TrainConfig.from_dict(doc["train"])  # runs saved before jump_repeat read each window once: its default
        if train_cfg is not None and train_cfg.steps != tc.steps:
            tc = dataclasses.replace(tc, steps=train_cfg.steps)  # allow extending a run
        train_cfg = tc
    else:
        model_cfg = model_cfg or ModelConfig()
        train_cfg = train_cfg or TrainConfig()
        if (run_dir / "state.json").exists() and not force:
            raise OutputExistsError(run_dir / "state.json")
    if train_cfg.batch_size % dist_info.world:
        raise PetsError(f"batch_size {train_cfg.batch_size} is not divisible by the {dist_info.world} processes")
    if train_cfg.num_threads:
        torch.set_num_threads(train_cfg.num_threads)
    torch.manual_seed(train_cfg.seed)

    if val_set is None:
        tr_idx, va_idx = split_indices(len(train_set), train_cfg.val_fraction, train_cfg.seed)
        val_source = train_set
    else:
        tr_idx, va_idx = list(range(len(train_set))), spread(len(val_set), train_cfg.max_val_clips)
        val_source = val_set
    if not tr_idx:
        raise PetsError("the training set is empty")
    # an augmenting dataset (pets_usd.data.ClipDataset, train split) gives a new draw on every read
    augmenting = bool(getattr(getattr(train_set, "config", None), "augment", False)) and getattr(train_set, "split", "") == "train"
    draws = [stack_clips(train_set, tr_idx, progress and dist_info.main) for _ in range(train_cfg.augment_draws if augmenting else 1)]
    data = draws[0]
    val_data = stack_clips(val_source, va_idx[: train_cfg.max_val_clips], progress and dist_info.main) if va_idx else {}
    order = (epoch_order(data["jump"], train_cfg.jump_repeat, data.get("labels"), train_cfg.settle_repeat)
             if "jump" in data else list(range(len(tr_idx))))
    n = len(order)

    model = MotionModel(model_cfg)
    if train_cfg.init_from and not resume:
        _init_weights(model, train_cfg.init_from)  # its statistics with its weights
    else:
        model.set_statistics(data["dg"] if "dg" in data else _dg(data["g"]), data["a"])
    if train_cfg.train_parts != "all":
        (model.articulation if train_cfg.train_parts == "trajectory" else model.trajectory).requires_grad_(False)
    opt = torch.optim.Adam([p for p in model.parameters() if p.requires_grad], lr=train_cfg.lr)
    start, history = 0, []
    if resume:
        start, history = _load_state(run_dir, model, opt)
    model.to(dist_info.device)
    run_dir.mkdir(parents=True, exist_ok=True)
    info = dict(info or {})
    info.update({"train_clips": len(tr_idx), "epoch_reads": n, "val_clips": len(va_idx), "world_size": dist_info.world})
    if dist_info.main and not resume:
        atomic_write_text(run_dir / "config.json", json.dumps({"model": model_cfg.to_dict(), "train": train_cfg.to_dict()}, indent=2, sort_keys=True) + "\n", force=True)

    net = model
    if dist_info.world > 1:
        from torch.nn.parallel import DistributedDataParallel

        net = DistributedDataParallel(model, device_ids=None if dist_info.device == "cpu" else [dist_info.device])
    positions = list(range(dist_info.rank, train_cfg.batch_size, dist_info.world))
    end = train_cfg.steps if stop_after is None else min(train_cfg.steps, start + stop_after)
    t0 = time.perf_counter()
    bar = tqdm(total=train_cfg.steps, initial=start, desc="train", disable=not (progress and dist_info.main), dynamic_ncols=True)
    model.train()
    last = {}
    for step in range(start, end):
        items = [(e, order[i]) for e, i in global_batch(step, train_cfg.batch_size, n, train_cfg.seed)]
        batch = make_batch(draws, [items[p] for p in positions])
        batch = {k: v.to(dist_info.device) for k, v in batch.items()}
        eps_g, eps_a, z_prior, aux = (x.to(dist_info.device) for x in latent_noise(model_cfg, train_cfg.seed, step, positions))
        out = net(batch, eps_g, eps_a, z_prior, aux)
        opt.zero_grad(set_to_none=True)
        out["loss"].backward()
        if train_cfg.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(model.parameters(), train_cfg.grad_clip)
        opt.step()
        last = {k: float(out[k].detach()) for k in LOSS_KEYS}
        bar.update(1)
        bar.set_postfix(loss=f"{last['loss']:.3f}", cdd=f"{last['cdd']:.3f}", cdd_prior=f"{last['cdd_prior']:.3f}")
        done = step + 1
        if done % train_cfg.val_every == 0 or done == train_cfg.steps:
            entry = {"step": done, "seconds": round(time.perf_counter() - t0, 2), "train": last}
            if val_data and dist_info.main:
                entry["val"] = validate(model, {k: v.to(dist_info.device) for k, v in val_data.items()})
            if dist_info.main:
                history.append(entry)
                with open(run_dir / "log.jsonl", "a") as fh:
                    fh.write(json.dumps(entry, sort_keys=True) + "\n")
                log.info("step %d: %s", done, entry)
        if dist_info.main and (done % train_cfg.checkpoint_every == 0 or done == end):
            _save_state(run_dir, model, opt, done, history, model_cfg, train_cfg, info)
    bar.close()
    if start >= end and dist_info.main:
        _save_state(run_dir, model, opt, start, history, model_cfg, train_cfg, info)
    if dist_info.world > 1:
        import torch.distributed as dist

        dist.barrier()
    final_val = history[-1].get("val", {}) if history else {}
    return TrainResult(run_dir=run_dir, steps=end, seconds=time.perf_counter() - t0, history=history, final_val=final_val)


def _dg(g: torch.Tensor) -> torch.Tensor:
    from pets_usd.model.motion_model import relative_steps

    return relative_steps(g)


def open_clip_dataset(folder: str | os.PathLike, model_cfg: ModelConfig, split: str = "all", training: bool = False,
                      progress: bool = False):
    """Open a corpus folder with pets_usd.data.ClipDataset -> (dataset, validation dataset or None).

    Args:
        split: "train", "val" (the corpus's held-out scenes) or "all".
        training: the training view: ``split`` must be "train"; it is augmented, and the held-out
            scenes come back as the validation set (None when there are none).

    The scene split is the dataset's (DataConfig.val_fraction, seed 0), the same for every run.
    """
    from pets_usd.data import ClipDataset, DataConfig

    base = dict(T=model_cfg.num_steps, n_bg=model_cfg.num_bg_points, n_limb=model_cfg.num_limb_points,
                cache_dir=os.environ.get("PETS_USD_CACHE") or None, body_units=model_cfg.body_units,
                history_frames=model_cfg.history_frames, near_share=model_cfg.bg_near_share)
    if training:
        noise = dict(start_height_noise_m=model_cfg.start_height_noise_m,
                     start_height_ramp_frames=model_cfg.start_height_ramp_frames)
        train_set = ClipDataset(folder, DataConfig(**base, **noise, augment=True), split="train", progress=progress)
        val_set = ClipDataset(folder, DataConfig(**base, augment=False), split="val")
        return train_set, (val_set if len(val_set) else None)
    return ClipDataset(folder, DataConfig(**base, augment=False), split=split, progress=progress), None
