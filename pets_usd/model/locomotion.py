"""Locomotion metrics of a motion: does the body go somewhere, and do its paws step?

Pure numpy over a motion given as root poses ``root`` [F, 4, 4] (canonical frame: Y up,
metres), joint rotations ``so3`` [F, J, 3], its frame rate and the skeleton.

Definitions (see ``../shared/REFERENCE.md``, gait section):

- **Leg height** h: the mean rest-pose height of the shoulders and hips above their paws
  (:func:`leg_height`), the standing leg length of dynamic similarity.
- **Body speed**: horizontal speed of the root (the origin lies between shoulders and hips),
  central differences smoothed over :data:`SPEED_SMOOTH_S`.
- **Moving**: Froude number Fr = v^2 / (g h) >= :data:`MOVING_FROUDE` (0.02, a slow walk).
- **Stance** (the contact rule of these metrics): a paw is in stance when its horizontal
  speed is below :data:`STANCE_SPEED_RATIO` x the body speed and, when the scene is known,
  its sole is within :data:`pets_usd.model.metrics.CONTACT_HEIGHT_M` of the surface.
  The generator's clean-up (:mod:`pets_usd.generate.contact`) plants paws by an absolute
  paw-speed threshold (0.15 m/s) alone; this rule is relative to the body (a swing paw must
  outrun the body on average, a stance paw stands still whatever the body does) and also
  asks the paw to be on a surface, so a paw the clean-up would plant on a gliding or floating
  body does not count here.
- **Locomotion run**: a maximal run of moving frames lasting >= :data:`MIN_RUN_S` (1 s).
- **Stride** lambda: body path between two successive touch-downs (swing -> stance) of one
  paw, i.e. stance-to-stance period x speed; relative stride lambda / h against the law
  lambda / h = 2.3 Fr^0.3 (Alexander & Jayes 1983), Fr from the stride's mean speed.
- **Duty factor**: share of a run's frames a paw is in stance (mean over paws).
- **Glide**: a run without one complete step cycle: no paw touches down, lifts off and
  touches down again within it (the paws never leave contact, or never make it).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from pets_usd.core.physics import GRAVITY as G
from pets_usd.model.metrics import CONTACT_HEIGHT_M

MOVING_FROUDE = 0.02  # faster than a slow walk (Alexander & Jayes: walking starts near Fr 0.02-0.05)
MIN_RUN_S = 1.0  # locomotion runs last at least this long
SPEED_SMOOTH_S = 0.2  # body speed is smoothed over this window (well under a stride period of 0.3-0.7 s)
STANCE_SPEED_RATIO = 0.5  # a stance paw moves slower than this fraction of the body speed
MIN_PHASE_S = 0.05  # stance or swing phases shorter than this are flicker (half the corpus's shortest swing, 0.09 s)
LAW_COEFFICIENT, LAW_EXPONENT = 2.3, 0.3  # lambda / h = 2.3 Fr^0.3
LAW_BAND = (0.67, 1.5)  # a run's stride agrees with the law within this ratio band (issue 13)
WINDOW_S = 10.0  # path length and net displacement are given per this many seconds

__all__ = [
    "LocomotionReport", "RunStats", "analyse_motion", "body_speed", "bootstrap_ci", "debounce", "froude", "leg_height",
    "locomotion_runs", "moving_mask", "path_stats", "paw_positions", "runs_of", "seam_jumps", "seam_jumps_at", "stance_mask",
    "stride_law", "summarise", "window_paths",
]


def leg_height(skeleton) -> float:
    """Standing leg height h (metres): mean rest height of shoulders and hips above their paws.

    Example:
        >>> from pets_usd.core.species.quad import quad_skeleton
        >>> round(leg_height(quad_skeleton()), 3)
        0.217
    """
    from pets_usd.core.kinematics.legs import leg_chains

    rest = skeleton.rest_positions
    return float(np.mean([rest[leg.upper, 1] - rest[leg.paw, 1] for leg in leg_chains(skeleton)]))


def _box(x: np.ndarray, frames: int) -> np.ndarray:
    """Centred moving average over ``frames`` (odd) with edge padding, along axis 0."""
    if frames <= 1 or len(x) < 2:
        return x
    r = frames // 2
    k = np.ones(2 * r + 1) / (2 * r + 1)
    pad = np.pad(x, [(r, r)] + [(0, 0)] * (x.ndim - 1), mode="edge")
    return np.apply_along_axis(lambda c: np.convolve(c, k, mode="valid"), 0, pad)


def _horizontal_speed(points: np.ndarray, fps: float) -> np.ndarray:
    """Horizontal (x, z) speed [F, ...] of points [F, ..., 3] by central differences (m/s)."""
    if len(points) < 2:
        return np.zeros(points.shape[:-1])
    v = np.gradient(points[..., [0, 2]], axis=0) * fps
    return np.linalg.norm(v, axis=-1)


def body_speed(root: np.ndarray, fps: float, smooth_s: float = SPEED_SMOOTH_S) -> np.ndarray:
    """Horizontal body speed [F] (m/s) of root poses [F, 4, 4], smoothed over ``smooth_s``.

    Example:
        >>> root = np.repeat(np.eye(4)[None], 5, 0); root[:, 2, 3] = np.arange(5) * 0.1
        >>> body_speed(root, 10.0).round(6).tolist()
        [1.0, 1.0, 1.0, 1.0, 1.0]
    """
    speed = _horizontal_speed(np.asarray(root)[:, :3, 3], fps)
    frames = int(round(smooth_s * fps)) | 1
    return _box(speed, frames)


def froude(speed: np.ndarray | float, h: float) -> np.ndarray:
    """Froude number v^2 / (g h) of speeds (m/s) for leg height ``h`` (m).

    Example:
        >>> float(froude(1.0, 1.0 / 9.81))
        1.0
    """
    return np.asarray(speed, dtype=np.float64) ** 2 / (G * h)


def stride_law(fr: np.ndarray | float) -> np.ndarray:
    """Relative stride lambda / h of quadrupeds at Froude number ``fr`` (Alexander & Jayes 1983).

    Example:
        >>> round(float(stride_law(1.0)), 2)
        2.3
    """
    return LAW_COEFFICIENT * np.asarray(fr, dtype=np.float64) ** LAW_EXPONENT


def moving_mask(root: np.ndarray, fps: float, h: float) -> np.ndarray:
    """bool [F]: frames whose body moves faster than a slow walk (Fr >= :data:`MOVING_FROUDE`).

    Example:
        >>> root = np.repeat(np.eye(4)[None], 4, 0); root[:, 0, 3] = [0, 0.1, 0.2, 0.3]
        >>> moving_mask(root, 10.0, 0.2).tolist()  # 1 m/s at h = 0.2: Fr = 0.51
        [True, True, True, True]
    """
    return froude(body_speed(root, fps), h) >= MOVING_FROUDE


def path_stats(root: np.ndarray, fps: float, seconds: float = WINDOW_S) -> tuple[float, float]:
    """(horizontal path length, net displacement) per ``seconds`` of motion, metres.

    Path length scales with time: the path over the whole motion times ``seconds / duration``.
    Net displacement is the mean over consecutive non-overlapping windows of ``seconds``;
    a motion shorter than one window gives its own net displacement times
    ``seconds / duration`` (a straight-line extrapolation).

    Example:
        >>> root = np.repeat(np.eye(4)[None], 11, 0); root[:, 0, 3] = np.arange(11) * 0.05
        >>> [round(v, 3) for v in path_stats(root, 2.0)]  # 0.5 m in 5 s
        [1.0, 1.0]
    """
    xz = np.asarray(root)[:, [0, 2], 3]
    duration = (len(xz) - 1) / fps
    if duration <= 0:
        return 0.0, 0.0
    path = float(np.linalg.norm(np.diff(xz, axis=0), axis=1).sum()) * seconds / duration
    n = int(round(seconds * fps))
    if len(xz) - 1 < n:
        return path, float(np.linalg.norm(xz[-1] - xz[0])) * seconds / duration
    starts = range(0, len(xz) - n, n)
    return path, float(np.mean([np.linalg.norm(xz[s + n] - xz[s]) for s in starts]))


def window_paths(root: np.ndarray, frames: int) -> np.ndarray:
    """[W, 2] (path length, net displacement) of consecutive non-overlapping windows of ``frames`` steps.

    Example:
        >>> root = np.repeat(np.eye(4)[None], 9, 0); root[:, 2, 3] = [0, 1, 0, 1, 2, 2, 2, 2, 2]
        >>> window_paths(root, 4).tolist()
        [[4.0, 2.0], [0.0, 0.0]]
    """
    xz = np.asarray(root)[:, [0, 2], 3]
    step = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(xz, axis=0), axis=1))]
    out = [[step[s + frames] - step[s], np.linalg.norm(xz[s + frames] - xz[s])] for s in range(0, len(xz) - frames, frames)]
    return np.array(out, dtype=np.float64).reshape(-1, 2)


def paw_positions(root: np.ndarray, so3: np.ndarray, skeleton) -> np.ndarray:
    """World paw joint positions [F, P, 3] (``skeleton.paw_joints`` order)."""
    from pets_usd.core.kinematics.skinning import joint_world_positions

    joints = joint_world_positions(skeleton, np.asarray(so3, dtype=np.float64), np.asarray(root, dtype=np.float64))
    return joints[:, list(skeleton.paw_joints)]


def debounce(mask: np.ndarray, min_frames: int) -> np.ndarray:
    """bool [F, ...]: ``mask`` with interior runs (of True or False) shorter than ``min_frames`` flipped.

    Example:
        >>> debounce(np.array([1, 1, 0, 1, 1, 0, 0, 0], bool), 2).astype(int).tolist()
        [1, 1, 1, 1, 1, 0, 0, 0]
    """
    out = np.array(mask, dtype=bool)
    if min_frames <= 1 or len(out) < 3:
        return out
    flat = out.reshape(len(out), -1)
    for c in range(flat.shape[1]):
        col = flat[:, c]
        edges = np.flatnonzero(np.diff(col.astype(np.int8))) + 1
        bounds = np.r_[0, edges, len(col)]
        for a, b in zip(bounds[1:-2], bounds[2:-1]):  # interior runs only
            if b - a < min_frames:
                col[a:b] = col[a - 1]
    return out


def stance_mask(paws: np.ndarray, speed: np.ndarray, fps: float, sole_heights: np.ndarray | None = None,
                min_phase_s: float = MIN_PHASE_S) -> np.ndarray:
    """bool [F, P]: paws in stance by this module's contact rule (see the module docstring).

    Stance and swing phases shorter than ``min_phase_s`` (flicker of a paw that slips for a
    frame or rests for a frame) take the state around them (:func:`debounce`).

    Args:
        paws: [F, P, 3] world paw positions.
        speed: [F] body speed (:func:`body_speed`).
        fps: frame rate.
        sole_heights: optional [F, P] height of each paw's sole above the surface beneath it
            (nan where there is none); None = the scene is unknown, speed rule only.

    Example:
        >>> paws = np.zeros((3, 1, 3)); paws[:, 0, 2] = [0, 0, 0.2]   # stands, then steps
        >>> stance_mask(paws, np.full(3, 1.0), 10.0).ravel().tolist()
        [True, False, False]
    """
    stance = _horizontal_speed(np.asarray(paws, dtype=np.float64), fps) < STANCE_SPEED_RATIO * np.asarray(speed)[:, None]
    if sole_heights is not None:
        hts = np.asarray(sole_heights, dtype=np.float64)
        stance &= np.where(np.isfinite(hts), np.abs(hts), np.inf) < CONTACT_HEIGHT_M
    return debounce(stance, int(np.ceil(min_phase_s * fps)))


def runs_of(mask: np.ndarray, min_frames: int = 1) -> list[tuple[int, int]]:
    """Maximal runs [start, stop) of True in a bool [F] mask lasting at least ``min_frames``.

    Example:
        >>> runs_of(np.array([0, 1, 1, 0, 1, 1, 1], bool), 2)
        [(1, 3), (4, 7)]
    """
    m = np.r_[False, np.asarray(mask, dtype=bool), False]
    edges = np.flatnonzero(np.diff(m.astype(np.int8)))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2]) if b - a >= min_frames]


@dataclass(frozen=True)
class RunStats:
    """One locomotion run.

    Attributes:
        start, stop: frames [start, stop).
        froude: Froude number of its mean stride speed (mean stride / mean period; the median
            over its frames when it has no complete stride).
        stride_rel: mean relative stride lambda / h of its strides (nan: no complete stride).
        law_ratio: (lambda / h) / (2.3 Fr^0.3) of the mean stride (nan: no stride).
        duty: stance share of its frames, mean over paws.
        strides: number of complete strides (all paws).
        glide: no complete stride in the run (no paw touches down twice).
    """

    start: int
    stop: int
    froude: float
    stride_rel: float
    law_ratio: float
    duty: float
    strides: int
    glide: bool

    @property
    def within_law(self) -> bool:
        """The run's stride is within :data:`LAW_BAND` of the law (False without a stride)."""
        return bool(LAW_BAND[0] <= self.law_ratio <= LAW_BAND[1])


def _run_stats(start: int, stop: int, stance: np.ndarray, step: np.ndarray, speed: np.ndarray, fps: float,
               h: float) -> RunStats:
    """Statistics of the run [start, stop) from stance [F, P], per-frame path steps [F] and body speed [F]."""
    st = stance[start:stop]
    cum = np.cumsum(step)  # cum[t]: path from frame 0 to frame t
    lams, periods = [], []
    for p in range(st.shape[1]):
        down = start + np.flatnonzero(st[1:, p] & ~st[:-1, p]) + 1  # touch-downs inside the run
        lams += [cum[b] - cum[a] for a, b in zip(down[:-1], down[1:])]
        periods += [(b - a) / fps for a, b in zip(down[:-1], down[1:])]
    glide = not lams
    duty = float(st.mean())
    if not lams:
        return RunStats(start, stop, float(np.median(froude(speed[start:stop], h))), float("nan"), float("nan"), duty, 0, glide)
    # means, not medians: touch-downs fall on whole frames, so single periods are quantised
    # (a 9.4-frame period reads as 9 or 10) and only their mean is unbiased
    lam, period = float(np.mean(lams)), float(np.mean(periods))
    fr = float(froude(lam / period, h))
    return RunStats(start, stop, fr, lam / h, float(lam / h / stride_law(max(fr, 1e-12))), duty, len(lams), glide)


def locomotion_runs(root: np.ndarray, so3: np.ndarray, fps: float, skeleton, sole_heights: np.ndarray | None = None,
                    h: float | None = None) -> list[RunStats]:
    """The locomotion runs of a motion (see :func:`analyse_motion` for the arguments)."""
    return analyse_motion(root, so3, fps, skeleton, sole_heights, h).runs


@dataclass
class LocomotionReport:
    """Locomotion metrics of one motion.

    Attributes:
        frames, fps, leg_height: the motion's length, frame rate and the skeleton's h (m).
        moving_fraction: share of frames with Fr >= :data:`MOVING_FROUDE`.
        path_m_per_10s, net_m_per_10s: :func:`path_stats`.
        moving_frames, planted_moving_frames: moving frames, and those with at least one paw in stance.
        runs: the locomotion runs.
    """

    frames: int
    fps: float
    leg_height: float
    moving_fraction: float
    path_m_per_10s: float
    net_m_per_10s: float
    moving_frames: int
    planted_moving_frames: int
    runs: list[RunStats] = field(default_factory=list)

    @property
    def planted_while_moving(self) -> float:
        """Share of moving frames with at least one paw in stance (nan: never moving)."""
        return self.planted_moving_frames / self.moving_frames if self.moving_frames else float("nan")

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["planted_while_moving"] = self.planted_while_moving
        d["runs"] = [{**asdict(r), "within_law": r.within_law} for r in self.runs]
        return d


def analyse_motion(root: np.ndarray, so3: np.ndarray, fps: float, skeleton, sole_heights: np.ndarray | None = None,
                   h: float | None = None) -> LocomotionReport:
    """Locomotion metrics of one motion.

    Args:
        root: [F, 4, 4] world root poses (canonical frame, metres).
        so3: [F, J, 3] joint axis-angles.
        fps: frame rate.
        skeleton: the pet's skeleton.
        sole_heights: optional [F, P] paw sole heights above the surface beneath (``paw_joints``
            order, nan where none); None: stance by the speed rule only.
        h: leg height (default :func:`leg_height` of the skeleton).

    Example:
        >>> from pets_usd.core.species.quad import quad_skeleton
        >>> sk = quad_skeleton(); root = np.repeat(np.eye(4)[None], 61, 0)
        >>> root[:, 2, 3] = np.arange(61) * 0.02  # 0.6 m/s for 2 s, legs frozen: a glide
        >>> r = analyse_motion(root, np.zeros((61, 25, 3)), 30.0, sk)
        >>> r.moving_fraction, round(r.path_m_per_10s, 2), len(r.runs), r.runs[0].glide, r.planted_while_moving
        (1.0, 6.0, 1, True, 0.0)
    """
    root = np.asarray(root, dtype=np.float64)
    h = leg_height(skeleton) if h is None else float(h)
    speed = body_speed(root, fps)
    moving = froude(speed, h) >= MOVING_FROUDE
    paws = paw_positions(root, so3, skeleton)
    stance = stance_mask(paws, speed, fps, sole_heights)
    step = np.r_[0.0, np.linalg.norm(np.diff(root[:, [0, 2], 3], axis=0), axis=1)]
    path, net = path_stats(root, fps)
    runs = [_run_stats(a, b, stance, step, speed, fps, h) for a, b in runs_of(moving, int(np.ceil(MIN_RUN_S * fps)))]
    return LocomotionReport(len(root), float(fps), h, float(moving.mean()) if len(root) else 0.0, path, net,
                            int(moving.sum()), int((moving & stance.any(1)).sum()), runs)


def seam_jumps(root: np.ndarray, fps: float, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Root velocity changes at chained-clip seams and inside clips.

    The velocity of step t is ``(x[t+1] - x[t]) * fps``; its change at frame t is
    ``|v[t] - v[t-1]|`` (m/s per frame). Seams are the frames ``period, 2 period, ...`` (rounded:
    a motion resampled to another frame rate has a fractional period) where one clip ends and
    the next begins.

    Returns:
        (changes at the seams [S], changes at every other frame [F - 2 - S]).

    Example:
        >>> root = np.repeat(np.eye(4)[None], 9, 0); root[:, 2, 3] = [0, 1, 2, 3, 4, 6, 8, 10, 12]
        >>> seam, inside = seam_jumps(root, 1.0, 4)
        >>> seam.tolist(), float(inside.max())
        ([1.0], 0.0)
    """
    n = len(root)
    return seam_jumps_at(root, fps, np.rint(np.arange(1, n / period + 1) * period).astype(int))  # a fractional period: resampled


def seam_jumps_at(root: np.ndarray, fps: float, seams: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`seam_jumps` at given seam frames ``seams`` [S] (ints): where the segments of a motion
    whose clips differ in length join (a generated shot's played jumps and lies,
    :attr:`pets_usd.generate.sampling.GenerateResult.seams`).

    Example:
        >>> root = np.repeat(np.eye(4)[None], 9, 0); root[:, 2, 3] = [0, 1, 2, 3, 4, 6, 8, 10, 12]
        >>> seam, inside = seam_jumps_at(root, 1.0, np.array([4]))
        >>> seam.tolist(), float(inside.max())
        ([1.0], 0.0)
    """
    x = np.asarray(root, dtype=np.float64)[:, :3, 3]
    v = np.diff(x, axis=0) * fps  # [F-1]
    change = np.linalg.norm(np.diff(v, axis=0), axis=-1)  # change[t-1]: at frame t, t = 1..F-2
    frames = np.arange(1, len(x) - 1)
    at_seam = np.isin(frames, np.asarray(seams, dtype=int))
    return change[at_seam], change[~at_seam]


def bootstrap_ci(items: Sequence[Any], statistic: Callable[[Sequence[Any]], float] | None = None,
                 n_boot: int = 2000, level: float = 0.95, seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of ``statistic`` over resampled ``items`` (clips).

    Args:
        items: one entry per clip (numbers, or anything ``statistic`` reads).
        statistic: maps a list of items to a number (default: the mean of finite numbers).
        n_boot: bootstrap resamples.
        level: coverage of the interval.
        seed: seed of the resampling (same seed, same interval).

    Example:
        >>> bootstrap_ci([1.0, 1.0, 1.0])
        (1.0, 1.0)
        >>> lo, hi = bootstrap_ci(list(range(10))); lo < 4.5 < hi
        True
    """
    if statistic is None:
        def statistic(xs):
            a = np.asarray(xs, dtype=np.float64)
            a = a[np.isfinite(a)]
            return float(a.mean()) if len(a) else float("nan")
    if len(items) == 0:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    stats = np.array([statistic([items[i] for i in rng.integers(0, len(items), len(items))]) for _ in range(n_boot)])
    stats = stats[np.isfinite(stats)]
    if not len(stats):
        return float("nan"), float("nan")
    tail = 100 * (1 - level) / 2
    return float(np.percentile(stats, tail)), float(np.percentile(stats, 100 - tail))


def _pooled_runs(reports: Sequence[LocomotionReport], key: Callable[[RunStats], float],
                 only: Callable[[RunStats], bool] | None = None) -> float:
    vals = [key(r) for rep in reports for r in rep.runs if only is None or only(r)]
    return float(np.mean(vals)) if vals else float("nan")


def _median(xs) -> float:
    a = np.asarray(xs, dtype=np.float64)
    return float(np.median(a)) if len(a) else float("nan")


# summary statistic name -> (description, function of a list of reports)
SUMMARY: dict[str, tuple[str, Callable[[Sequence[LocomotionReport]], float]]] = {
    "moving_fraction": ("share of frames with Fr >= 0.02 (mean over clips)",
                        lambda rs: float(np.mean([r.moving_fraction for r in rs])) if rs else float("nan")),
    "path_m_per_10s": ("horizontal path length per 10 s (median over clips)", lambda rs: _median([r.path_m_per_10s for r in rs])),
    "net_m_per_10s": ("net displacement per 10 s (median over clips)", lambda rs: _median([r.net_m_per_10s for r in rs])),
    "planted_while_moving": ("share of moving frames with a paw in stance (pooled frames)",
                             lambda rs: (sum(r.planted_moving_frames for r in rs) / m) if (m := sum(r.moving_frames for r in rs))
                             else float("nan")),
    "runs_per_clip": ("locomotion runs (>= 1 s) per clip", lambda rs: float(np.mean([len(r.runs) for r in rs])) if rs else float("nan")),
    "stride_law_share": ("share of runs whose stride is within 0.67-1.5x of 2.3 Fr^0.3 (glides count as outside)",
                         lambda rs: _pooled_runs(rs, lambda r: float(r.within_law))),
    "stride_law_ratio": ("median (lambda/h) / (2.3 Fr^0.3) over runs with strides",
                         lambda rs: _median([r.law_ratio for rep in rs for r in rep.runs if r.strides])),
    "glide_fraction": ("share of runs without a complete stride", lambda rs: _pooled_runs(rs, lambda r: float(r.glide))),
    "duty_factor": ("stance share per paw in runs that step (mean over runs)",
                    lambda rs: _pooled_runs(rs, lambda r: r.duty, lambda r: not r.glide)),
}


def summarise(reports: Sequence[LocomotionReport], n_boot: int = 2000, level: float = 0.95,
              seed: int = 0) -> dict[str, dict[str, Any]]:
    """Each :data:`SUMMARY` statistic over clips with its percentile bootstrap interval.

    Returns:
        {name: {"value": v, "ci": [lo, hi]}}.

    Example:
        >>> r = LocomotionReport(300, 30.0, 0.2, 0.5, 2.0, 1.0, 150, 120)
        >>> s = summarise([r, r]); s["moving_fraction"]["value"], s["planted_while_moving"]["ci"]
        (0.5, [0.8, 0.8])
    """
    reports = list(reports)
    out = {}
    for name, (_, fn) in SUMMARY.items():
        lo, hi = bootstrap_ci(reports, fn, n_boot, level, seed)
        out[name] = {"value": fn(reports), "ci": [lo, hi]}
    return out
