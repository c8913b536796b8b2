"""Corpus statistics: behaviour frequencies, jump heights and path lengths, as text and a PNG plot.

Read from the USD shots themselves (any folder of shots, not only the procedural corpus),
so the report shows what a consumer of the corpus will see.
"""

from __future__ import annotations

import os
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pets_usd.core.motion import BEHAVIOURS, JUMP_BEHAVIOURS


@dataclass
class CorpusStats:
    """What :func:`corpus_stats` measures.

    Attributes:
        clips: number of clips (motion variants).
        frames: total frames; fps: their rate (of the first clip).
        label_frames: frames per behaviour label.
        label_clips: clips in which each label occurs.
        jump_heights: per jump (a run of frames with one jump label), root height at its end minus
            at its start (metres; up > 0). Jumps cut by the ends of a clip are measured as they are.
        path_lengths: per clip, horizontal distance travelled by the root (metres).
        top_speeds: per clip, largest horizontal root speed outside jumps (m/s).
    """

    clips: int = 0
    frames: int = 0
    fps: float = 30.0
    label_frames: Counter = field(default_factory=Counter)
    label_clips: Counter = field(default_factory=Counter)
    jump_heights: list = field(default_factory=list)
    path_lengths: list = field(default_factory=list)
    top_speeds: list = field(default_factory=list)

    def add(self, motion) -> None:
        labels = motion.labels or ["idle"] * motion.num_frames
        self.clips += 1
        self.frames += motion.num_frames
        self.fps = motion.fps
        self.label_frames.update(labels)
        self.label_clips.update(set(labels))
        p = motion.root_translation
        step = np.linalg.norm(np.diff(p[:, [0, 2]], axis=0), axis=1)
        self.path_lengths.append(float(step.sum()))
        lab = np.array(labels)
        jump = np.isin(lab, JUMP_BEHAVIOURS)
        ground = ~(jump[1:] | jump[:-1])
        self.top_speeds.append(float((step * motion.fps)[ground].max()) if ground.any() else 0.0)
        # one jump = a run of frames with the same jump label (a jump up may be followed at once by one down)
        same = np.r_[False, lab[1:] == lab[:-1]]
        starts = np.flatnonzero(jump & ~same)
        ends = np.flatnonzero(jump & ~np.r_[same[1:], False])
        for a, b in zip(starts, ends):
            self.jump_heights.append(float(p[b, 1] - p[a, 1]))

    def text(self) -> str:
        """A plain-text report."""
        lines = [f"clips: {self.clips}   frames: {self.frames} ({self.frames / self.fps / 60:.1f} min at {self.fps:g} fps)"]
        lines.append("behaviour       frames   share   clips")
        names = [b for b in BEHAVIOURS if b in self.label_frames] + sorted(set(self.label_frames) - set(BEHAVIOURS))
        for b in names:
            lines.append(f"  {b:<12} {self.label_frames[b]:>7}  {100 * self.label_frames[b] / max(self.frames, 1):5.1f}%"
                         f"  {self.label_clips[b]:>6}")
        h = np.array(self.jump_heights)
        up, down = h[h > 0], -h[h < 0]
        lines.append(f"jumps up:   {len(up):>5}" + (f"   height mean {up.mean():.2f} m, min {up.min():.2f}, max {up.max():.2f}"
                                                     if len(up) else ""))
        lines.append(f"jumps down: {len(down):>5}" + (f"   height mean {down.mean():.2f} m, min {down.min():.2f}, max {down.max():.2f}"
                                                      if len(down) else ""))
        pl = np.array(self.path_lengths) if self.path_lengths else np.zeros(1)
        lines.append(f"path length per clip: mean {pl.mean():.2f} m, median {np.median(pl):.2f}, max {pl.max():.2f}")
        ts = np.array(self.top_speeds) if self.top_speeds else np.zeros(1)
        lines.append(f"top ground speed per clip: median {np.median(ts):.2f} m/s, max {ts.max():.2f}")
        return "\n".join(lines)

    def plot(self, path: str | os.PathLike, force: bool = False) -> Path:
        """Write a PNG with behaviour frequencies, jump heights and path lengths."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from pets_usd.core.io import atomic_path

        fig, ax = plt.subplots(1, 3, figsize=(14, 4))
        names = [b for b in BEHAVIOURS if b in self.label_frames]
        ax[0].bar(names, [self.label_frames[b] / max(self.frames, 1) for b in names], color="#4a7")
        ax[0].set_title("behaviour frequency (share of frames)")
        ax[0].tick_params(axis="x", rotation=45)
        ax[1].hist(self.jump_heights or [0.0], bins=20, color="#c63")
        ax[1].set_title(f"jump heights (m), {len(self.jump_heights)} jumps; up > 0")
        ax[2].hist(self.path_lengths or [0.0], bins=20, color="#37a")
        ax[2].set_title(f"path length per clip (m), {self.clips} clips")
        fig.tight_layout()
        path = Path(path)
        with atomic_path(path, force) as tmp:
            fig.savefig(tmp, dpi=100, format="png")
        plt.close(fig)
        return path


def iter_motions(folder: str | os.PathLike, progress: bool = False):
    """Yield (shot path, variant, Motion) for every clip of a folder of shots."""
    from pxr import Usd

    from pets_usd.data.dataset import _animated_pet, find_shots
    from pets_usd.core.errors import InputError
    from pets_usd.usd.animation import read_animation
    from pets_usd.usd.asset import open_stage

    shots = find_shots(folder)
    if progress:
        from tqdm import tqdm

        shots = tqdm(shots, desc="reading shots", unit="shot")
    found = False
    for path in shots:
        stage = open_stage(path)
        pet = _animated_pet(stage)
        if pet is None:
            continue  # an asset, animation layer or scene beside the shots
        found = True
        sets = pet.GetVariantSets()
        variants = list(sets.GetVariantSet("motion").GetVariantNames()) if sets.HasVariantSet("motion") else [None]
        with Usd.EditContext(stage, stage.GetSessionLayer()):
            for v in variants:
                if v is not None:
                    sets.GetVariantSet("motion").SetVariantSelection(v)
                yield path, v, read_animation(stage, prim_path=str(pet.GetPath()))
    if not found:
        raise InputError(folder, "no USD shots found (a shot composes a pet with a bound animation)")


def corpus_stats(folder: str | os.PathLike, progress: bool = False) -> CorpusStats:
    """Statistics over every clip of a corpus or folder of shots.

    Example:
        >>> stats = corpus_stats("corpus")  # doctest: +SKIP
        >>> print(stats.text())  # doctest: +SKIP
    """
    stats = CorpusStats()
    for _, _, motion in iter_motions(folder, progress):
        stats.add(motion)
    return stats
