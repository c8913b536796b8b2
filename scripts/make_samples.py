"""Regenerate ``samples/``: the demo's layers (and, unless ``--no-render``, its contact sheet).

The committed samples are exactly what the demo writes on its embedded defaults
(:class:`pets_usd.cli.demo.DemoConfig`: sample room seed 7, the default cat, the shipped
checkpoint, 3 samples x 6 s, seed 0), generated with one torch thread so the numbers do not
depend on the machine's core count; other CPUs' kernels move them (the sampler's model being
float64) by less than ``CPU_SPREAD``. ``tests/test_samples.py`` calls :func:`make_samples` with
``render=False`` into a temporary folder and compares every layer with the committed one
(``usd_assert_equal``, to within ``CPU_SPREAD``), so after a change to generation, regenerate
with::

    make samples                      # = python scripts/make_samples.py samples

``samples/checkpoint_card.md`` is written by hand, not here.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

LAYERS = ("room.usda", "cat.usda", "shot.usda", "anim_shot_sample_0.usda", "anim_shot_sample_1.usda",
          "anim_shot_sample_2.usda")
CONTACT_SHEET = "contact_sheet.png"


def make_samples(out_dir, render: bool = True, progress: bool = False) -> list[Path]:
    """Write the sample layers (and the preview's contact sheet as ``contact_sheet.png`` when
    ``render``) into ``out_dir``, replacing what is there; returns the files written."""
    import torch

    from pets_usd.cli.demo import DemoConfig, run_demo

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the same floats whatever the core count
    try:
        with tempfile.TemporaryDirectory(prefix="pets-usd-samples-") as tmp:
            summary = run_demo(tmp, DemoConfig(render=render), force=True, progress=progress)
            written = []
            for name in LAYERS:
                shutil.copyfile(Path(tmp) / name, out / name)
                written.append(out / name)
            if render:
                sheet = next(p for p in summary.files if p.name.endswith("_contact.png"))
                shutil.copyfile(sheet, out / CONTACT_SHEET)
                written.append(out / CONTACT_SHEET)
    finally:
        torch.set_num_threads(threads)
    return written


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", default=str(Path(__file__).resolve().parent.parent / "samples"))
    parser.add_argument("--no-render", action="store_true", help="layers only (no contact sheet)")
    args = parser.parse_args(argv)
    for p in make_samples(args.out, render=not args.no_render, progress=sys.stderr.isatty()):
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
