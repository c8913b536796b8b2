"""``pets-usd eval``: the paper's metrics and physical ones for a checkpoint on held-out clips."""

from __future__ import annotations

DESCRIPTION = """Evaluate a motion-model checkpoint on the clips of a corpus folder: Recon L1, Diversity and
Floating error (jump frames excluded) as in the paper, plus signed penetration / floating of the lowest
paw, paw skating ratio, jerk, APD and best-of-N minADE for path and joints. Writes REPORT_DIR/metrics.json,
metrics.md (Markdown table) and PNG plots (paths.png, per_clip.png)."""


def add_parser(sub, name, help_text):
    p = sub.add_parser(name, help=help_text, description=DESCRIPTION)
    p.add_argument("--checkpoint", required=True, metavar="CKPT", help="checkpoint (.safetensors with its .json, a folder "
                   "holding model.safetensors, a run folder, or 'default' for the shipped model)")
    p.add_argument("--data", required=True, metavar="DIR", help="corpus folder with the evaluation clips")
    p.add_argument("--split", default="val", choices=("val", "train", "all"), help="which clips of the corpus: 'val' = its "
                   "held-out scenes (default; the split `pets-usd train` validates on), 'train', or 'all'")
    p.add_argument("--samples", type=int, default=10, metavar="N", help="samples per clip for Diversity, APD, minADE (default 10)")
    p.add_argument("--max-clips", type=int, metavar="N", help="evaluate at most N clips")
    p.add_argument("--limb-points", type=int, default=64, metavar="N", help="limb points used by the floating error "
                   "(evenly strided subset of P_limb; default 64, for CPU time)")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="seed of the sample draws (default 0)")
    p.add_argument("-o", "--output", required=True, metavar="REPORT_DIR", help="folder for metrics.json, metrics.md, PNGs")
    p.add_argument("--force", action="store_true", help="overwrite an existing report")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def run(args) -> int:
    import time
    from pathlib import Path

    from pets_usd.core.errors import InputError
    from pets_usd.model.evaluate import evaluate, write_report
    from pets_usd.model.checkpoint import load_default_model, load_model
    from pets_usd.model.train import open_clip_dataset

    t0 = time.perf_counter()
    if args.samples < 1:
        from pets_usd.cli.arguments import cli_error

        raise cli_error("--samples", args.samples, "at least 1")
    model = load_default_model() if args.checkpoint == "default" else load_model(args.checkpoint)
    if not Path(args.data).is_dir():
        raise InputError(args.data, "corpus folder not found")
    clips, _ = open_clip_dataset(args.data, model.cfg, args.split, progress=not args.quiet)
    if len(clips) == 0:
        raise InputError(args.data, f"no clips in split {args.split!r}")
    res = evaluate(model, clips, num_samples=args.samples, seed=args.seed, max_clips=args.max_clips, progress=not args.quiet,
                   limb_points=args.limb_points)
    res.info["checkpoint"] = str(args.checkpoint)
    res.info["data"] = str(args.data)
    written = write_report(res, args.output, title=f"Evaluation of {args.checkpoint}", force=args.force)
    m = res.metrics
    if getattr(args, "json", False):
        from pets_usd.cli.main import emit_json

        emit_json({"command": "eval", "ok": True, "exit_code": 0, "checkpoint": str(args.checkpoint), "data": str(args.data),
                   "split": args.split, "clips": int(res.info["clips"]), "samples": int(args.samples),
                   "metrics": {k: float(v) for k, v in m.items()},
                   "ground_truth_reference": {k: float(v) for k, v in res.reference.items()},
                   "files": [str(p) for p in written], "report": str(Path(args.output) / "metrics.json"),
                   "timings": {"total": time.perf_counter() - t0}})
        return 0
    print(f"{res.info['clips']} clips: recon {m['recon_l1_cm']:.2f} cm, diversity {m['diversity_l1_cm']:.2f} cm, "
          f"floating {m['floating_cm']:.2f} cm -> {Path(args.output) / 'metrics.md'}")
    return 0
