"""Lap statistics as the paper reports them: spread, the share of laps beating a reference time, a
one-sided Wilcoxon signed-rank test against it, and the lap-time distribution plot.

    >>> from pixelracer.analysis.lapstats import describe, compare_to_reference, plot_lap_distributions
    >>> describe(times).to_dict()              # n, min, mean, median, std (sample), q1, q3, IQR, max
    >>> compare_to_reference(times, 104.101).p_value   # H1: the laps are faster than 104.101 s
    >>> plot_lap_distributions({"seed 0": t0, "seed 1": t1}, "laps.png", reference_s=104.1, builtin_ai_s=109.2)

The test is `scipy.stats.wilcoxon(times - reference, alternative="less")` (differences of zero are
dropped, scipy's default); `significant` is the paper's threshold, p < 0.001.
"""
from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass
from typing import Mapping, Sequence

import numpy as np

ALPHA = 0.001
"""The paper's significance threshold for 'faster than the fastest human'."""


@dataclass(frozen=True)
class LapSummary:
    """The spread of a set of lap times (s); every field None for no laps, std 0 for one lap."""

    n: int
    min_s: float | None
    mean_s: float | None
    median_s: float | None
    std_s: float | None
    q1_s: float | None
    q3_s: float | None
    iqr_s: float | None
    max_s: float | None

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class ReferenceTest:
    """Laps against a reference time: how many are faster, and the one-sided Wilcoxon signed-rank test.

    statistic and p_value are scipy's (`p_value` None without laps); significant: p < alpha.
    """

    reference_s: float
    n: int
    faster: int
    share_faster: float | None
    statistic: float | None
    p_value: float | None
    significant: bool
    alpha: float = ALPHA
    alternative: str = "less"
    note: str | None = None

    def to_dict(self) -> dict:
        return asdict(self)


def _times(times: Sequence[float] | np.ndarray) -> np.ndarray:
    """Lap times as a 1-D float array; NaN, infinity or a time <= 0 is a ValueError."""
    t = np.asarray(list(times), dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(t)) or np.any(t <= 0.0):
        raise ValueError(f"lap times must be finite and > 0 s, got {t[~np.isfinite(t) | (t <= 0.0)][:3].tolist()}")
    return t


def _reference(reference_s: float) -> float:
    if not (isinstance(reference_s, (int, float, np.number)) and math.isfinite(reference_s) and reference_s > 0):
        raise ValueError(f"the reference time must be a finite number of seconds > 0, got {reference_s!r}")
    return float(reference_s)


def describe(times: Sequence[float] | np.ndarray) -> LapSummary:
    """n, min, mean, median, sample standard deviation (ddof 1), quartiles, IQR and max of lap times."""
    t = _times(times)
    if t.size == 0:
        return LapSummary(0, *([None] * 8))
    q1, median, q3 = (float(x) for x in np.percentile(t, [25.0, 50.0, 75.0]))
    std = float(np.std(t, ddof=1)) if t.size > 1 else 0.0
    return LapSummary(n=int(t.size), min_s=float(t.min()), mean_s=float(t.mean()), median_s=median, std_s=std,
                      q1_s=q1, q3_s=q3, iqr_s=q3 - q1, max_s=float(t.max()))


def share_faster(times: Sequence[float] | np.ndarray, reference_s: float) -> float | None:
    """The share of laps strictly faster than `reference_s` (None without laps)."""
    t, ref = _times(times), _reference(reference_s)
    return float(np.mean(t < ref)) if t.size else None


def wilcoxon_less(times: Sequence[float] | np.ndarray, reference_s: float) -> tuple[float | None, float | None]:
    """(statistic, p) of scipy's one-sided signed-rank test that the laps are faster than `reference_s`.

    (None, None) without laps; (0, 1) when every lap equals the reference (no evidence either way:
    scipy drops zero differences and would divide by zero)."""
    from scipy.stats import wilcoxon
    d = _times(times) - _reference(reference_s)
    if d.size == 0:
        return None, None
    if not np.any(d != 0.0):
        return 0.0, 1.0
    res = wilcoxon(d, alternative="less")
    return float(res.statistic), float(res.pvalue)


def compare_to_reference(times: Sequence[float] | np.ndarray, reference_s: float,
                         alpha: float = ALPHA) -> ReferenceTest:
    """How lap times compare with a reference time: faster laps, their share, the Wilcoxon test at `alpha`."""
    t, ref = _times(times), _reference(reference_s)
    statistic, p = wilcoxon_less(t, ref)
    note = None
    if t.size == 0:
        note = "no laps"
    elif not np.any(t != ref):
        note = "every lap equals the reference"
    return ReferenceTest(reference_s=ref, n=int(t.size), faster=int(np.sum(t < ref)),
                         share_faster=share_faster(t, ref), statistic=statistic, p_value=p,
                         significant=p is not None and p < alpha, alpha=alpha, note=note)


def lap_statistics(times: Sequence[float] | np.ndarray, references: Mapping[str, float | None] | None = None,
                   alpha: float = ALPHA) -> dict:
    """{"summary": describe(times), "vs": {name: compare_to_reference(times, ref)}}, one per reference not None."""
    refs = {k: v for k, v in (references or {}).items() if v is not None}
    return {"summary": describe(times).to_dict(),
            "vs": {name: compare_to_reference(times, ref, alpha).to_dict() for name, ref in refs.items()}}


# ---------------------------------------------------------------------------------------------
# the plot

def plot_lap_distributions(groups: Mapping[str, Sequence[float]], path: str | os.PathLike,
                           reference_s: float | None = None, builtin_ai_s: float | None = None,
                           title: str | None = None) -> str:
    """A violin (where a group's laps differ), box and points of each group's lap times, next to
    horizontal lines for the built-in AI and the reference lap; written to `path` (any format
    matplotlib writes, from its suffix) through a temporary file renamed into place. Returns path."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = list(groups)
    data = [_times(groups[k]) for k in names]
    fig, ax = plt.subplots(figsize=(max(4.0, 1.4 * len(names) + 2.5), 4.5))
    pos = np.arange(1, len(names) + 1)
    _draw_groups(ax, pos, data)
    for value, label, style in ((builtin_ai_s, "built-in AI", "--"), (reference_s, "reference lap", ":")):
        if value is not None:
            ax.axhline(value, color="k", linestyle=style, linewidth=1.2, label=f"{label} {value:.3f} s")
    ax.set_xticks(pos, [f"{k}\n({d.size} lap{'s' if d.size != 1 else ''})" for k, d in zip(names, data)],
                  fontsize=8)
    ax.set_xlim(0.4, len(names) + 0.6)
    ax.set_ylabel("lap time (s)")
    ax.set_title(title or "lap times")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return os.fspath(path)


def _draw_groups(ax, pos: np.ndarray, data: list[np.ndarray]) -> None:
    """Violins for the groups with spread (a KDE needs two different values), boxes and jittered points."""
    spread = [i for i, d in enumerate(data) if d.size >= 2 and np.ptp(d) > 1e-9]
    if spread:
        parts = ax.violinplot([data[i] for i in spread], positions=pos[spread], widths=0.8, showextrema=False)
        for body in parts["bodies"]:
            body.set_alpha(0.3)
    filled = [i for i, d in enumerate(data) if d.size]
    if filled:
        ax.boxplot([data[i] for i in filled], positions=pos[filled], widths=0.25, showfliers=False)
    rng = np.random.default_rng(0)
    for p, d in zip(pos, data):
        ax.plot(p + rng.uniform(-0.08, 0.08, d.size), d, "o", color="C0", markersize=3, alpha=0.6)


def save_figure(fig, path: str | os.PathLike) -> None:
    """Save to a temporary file beside `path`, then rename (a reader never sees half a file)."""
    path = os.fspath(path)
    fmt = os.path.splitext(path)[1].lstrip(".").lower() or "png"
    tmp = f"{path}.tmp.{os.getpid()}"
    try:
        fig.savefig(tmp, format=fmt, dpi=120)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
