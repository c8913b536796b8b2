"""``pets-usd train``: train the motion model on a corpus (also under torchrun for DDP)."""

from __future__ import annotations

DESCRIPTION = """Train the Trajectory VAE + Articulation VAE (paper Sec. 3.2) on the clips of a corpus
folder written by `pets-usd synth` (or any folder pets_usd.data.ClipDataset reads). Writes RUN_DIR/
model.safetensors + model.json (the checkpoint `pets-usd eval` and `pets-usd generate` load), resumable
state, and a validation log. Fixed seeds: the same command gives the same weights. Run it under
`torchrun --nproc_per_node N pets_usd/cli.py train ...` (or `python -m torch.distributed.run ...
-m pets_usd.cli train ...`) to train data-parallel: gloo on CPU, nccl on GPU (set PETS_USD_DEVICE=cuda)."""


def add_parser(sub, name, help_text):
    from pets_usd.cli.arguments import add_force

    p = sub.add_parser(name, help=help_text, description=DESCRIPTION)
    p.add_argument("--data", required=True, metavar="DIR", help="corpus folder with the training clips")
    p.add_argument("--val-data", metavar="DIR", help="separate corpus folder for validation (default: the corpus's "
                   "own validation split, or a seeded share of --data, see train.val_fraction)")
    p.add_argument("-o", "--output", required=True, metavar="RUN_DIR", help="run folder to write (checkpoints, log)")
    p.add_argument("--config", metavar="FILE", help='JSON file {"model": {...}, "train": {...}} overriding the defaults '
                   "of pets_usd.model.ModelConfig and pets_usd.model.train.TrainConfig")
    p.add_argument("--resume", action="store_true", help="continue the run in RUN_DIR exactly where it stopped")
    p.add_argument("--init", metavar="CHECKPOINT", help="fine-tune: start from this checkpoint's weights and data "
                   "statistics (a folder holding model.safetensors, a run folder, or 'default' for the shipped model)")
    p.add_argument("--steps", type=int, metavar="N", help="total optimisation steps (overrides the config)")
    p.add_argument("--seed", type=int, metavar="N", help="random seed (overrides the config)")
    p.add_argument("--batch-size", type=int, metavar="N", help="global batch size (default 16, the paper's)")
    p.add_argument("--no-floating-loss", action="store_true", help="ablation: train without the floating loss L_CDD")
    p.add_argument("--no-dfg", action="store_true", help="ablation: train without the D_fg condition")
    p.add_argument("--threads", type=int, metavar="N", help="torch CPU threads per process")
    add_force(p, "overwrite an existing run in RUN_DIR")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def run(args) -> int:
    import dataclasses
    import os
    import sys
    from pathlib import Path

    from pets_usd.cli.arguments import flags_for
    from pets_usd.core.errors import InputError
    from pets_usd.model.config import ModelConfig
    from pets_usd.model.train import TrainConfig, open_clip_dataset, read_config_file, train

    if args.resume:  # the run's own configs; only --steps/--threads may change
        state = Path(args.output) / "state.json"
        if not state.is_file():
            raise InputError(args.output, "nothing to resume (no state.json)")
        model_cfg, train_cfg = read_config_file(state, sections=("model", "train"))
    else:
        model_cfg, train_cfg = (ModelConfig(), TrainConfig()) if not args.config else read_config_file(args.config)
    init = None
    if args.init and not args.resume:
        from pets_usd.model.checkpoint import DEFAULT_CHECKPOINT, check_safetensors, checkpoint_paths

        init = os.fspath(DEFAULT_CHECKPOINT if args.init == "default" else args.init)
        check_safetensors(checkpoint_paths(init)[0])
    over = {k: v for k, v in (("steps", args.steps), ("seed", args.seed), ("batch_size", args.batch_size),
                              ("num_threads", args.threads), ("init_from", init)) if v is not None}
    with flags_for({"num_threads": "--threads", "init_from": "--init"}):
        train_cfg = dataclasses.replace(train_cfg, **over)
    if args.no_floating_loss:
        model_cfg = dataclasses.replace(model_cfg, use_cdd=False)
    if args.no_dfg:
        model_cfg = dataclasses.replace(model_cfg, use_dfg=False)
    if not Path(args.data).is_dir():
        raise InputError(args.data, "corpus folder not found")
    train_set, val_set = open_clip_dataset(args.data, model_cfg, "train", training=True, progress=not args.quiet)
    if args.val_data:
        val_set, _ = open_clip_dataset(args.val_data, model_cfg, "all")
    res = train(
        args.output,
        train_set,
        val_set,
        model_cfg,
        train_cfg,
        resume=args.resume,
        force=args.force,
        progress=not args.quiet,
        info={"data": os.fspath(args.data), "command": " ".join(["pets-usd", *sys.argv[1:]])},
    )
    if int(os.environ.get("RANK", "0")) == 0:
        val = res.final_val
        summary = ", ".join(f"{k} {v:.4f}" for k, v in val.items()) if val else "no validation clips"
        print(f"trained {res.steps} steps in {res.seconds:.0f} s -> {Path(args.output) / 'model.safetensors'} ({summary})")
    return 0
