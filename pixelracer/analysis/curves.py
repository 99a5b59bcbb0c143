"""Training curves over seeds, as the paper's training-curve figure: the best valid evaluation lap of
each epoch, the mean over runs with a 95 % confidence band (Student's t interval).

    >>> from pixelracer.analysis.curves import load_history, seed_curve, plot_seed_curve
    >>> histories = [load_history(r) for r in ("runs/s0", "runs/s1", "runs/s2")]
    >>> points = seed_curve(histories, x="grad")
    >>> plot_seed_curve(points, "curves.png", x="grad", builtin_ai_s=109.2, reference_s=104.1)

Runs are aligned by epoch. At each epoch, the runs that reached it count (`runs`); of those, the
ones whose evaluation drove a valid lap (`valid_runs`) give the mean and the band
(mean +- t(0.975, n - 1) s / sqrt(n), s the sample standard deviation; no band for one run, no
point for none). The horizontal position is the mean over those runs of their wall-clock time,
gradient steps or env steps at that epoch.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass
from typing import Sequence

import numpy as np

X_AXES = {
    "wall": ("wall_s", 1.0 / 60.0, "wall-clock time (min)"),
    "grad": ("grad_steps", 1e-3, "gradient steps (thousands)"),
    "env": ("env_steps", 1e-3, "env steps (thousands)"),
}
"""--x: (history field, scale for the plot, axis label)."""


@dataclass(frozen=True)
class CurvePoint:
    """One epoch of the curve: x (the history field's mean, s or steps), runs, and the lap statistics."""

    epoch: int
    x: float
    runs: int
    valid_runs: int
    mean_s: float | None
    std_s: float | None
    ci_low_s: float | None
    ci_high_s: float | None
    laps_s: list[float]

    def to_dict(self) -> dict:
        return asdict(self)


def history_path(run: str | os.PathLike) -> str:
    """A run folder's history.json, or a history file given directly."""
    run = os.fspath(run)
    path = run if os.path.isfile(run) else os.path.join(run, "history.json")
    if not os.path.isfile(path):
        raise FileNotFoundError(f"no training history at {path!r} (a run folder of `pixelracer train` has one)")
    return path


def load_history(run: str | os.PathLike) -> list[dict]:
    """The epoch entries of a run's history.json (a run folder or the file itself)."""
    path = history_path(run)
    try:
        with open(path) as f:
            data = json.load(f)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path!r} is not a JSON file: {exc}") from None
    hist = data.get("history") if isinstance(data, dict) else data
    if not isinstance(hist, list) or not all(isinstance(e, dict) and "epoch" in e for e in hist):
        raise ValueError(f"{path!r} is not a training history (a list of epoch entries under 'history')")
    return hist


def t_interval(values: Sequence[float], confidence: float = 0.95) -> tuple[float, float] | None:
    """The two-sided Student's t confidence interval of the mean (None for fewer than two values)."""
    from scipy.stats import t as student_t
    v = np.asarray(values, dtype=np.float64)
    if v.size < 2:
        return None
    half = float(student_t.ppf(0.5 + confidence / 2.0, v.size - 1) * np.std(v, ddof=1) / math.sqrt(v.size))
    m = float(v.mean())
    return m - half, m + half


def seed_curve(histories: Sequence[list[dict]], x: str = "wall", confidence: float = 0.95) -> list[CurvePoint]:
    """Per epoch (1, 2, ... up to the longest run): the mean best valid lap over runs and its t interval."""
    if x not in X_AXES:
        raise ValueError(f"x must be one of {', '.join(X_AXES)}, got {x!r}")
    if not histories:
        raise ValueError("no runs to draw a curve from")
    field = X_AXES[x][0]
    by_epoch: dict[int, list[dict]] = {}
    for hist in histories:
        for entry in hist:
            by_epoch.setdefault(int(entry["epoch"]), []).append(entry)
    points = []
    for epoch in sorted(by_epoch):
        entries = by_epoch[epoch]
        laps = [float(e["eval_best_valid_lap_s"]) for e in entries if e.get("eval_best_valid_lap_s") is not None]
        xs = [float(e[field]) for e in entries if e.get(field) is not None]
        ci = t_interval(laps, confidence)
        points.append(CurvePoint(epoch=epoch, x=float(np.mean(xs)) if xs else float("nan"), runs=len(entries),
                                 valid_runs=len(laps), mean_s=float(np.mean(laps)) if laps else None,
                                 std_s=float(np.std(laps, ddof=1)) if len(laps) > 1 else None,
                                 ci_low_s=ci[0] if ci else None, ci_high_s=ci[1] if ci else None, laps_s=laps))
    return points


def plot_seed_curve(points: Sequence[CurvePoint], path: str | os.PathLike, x: str = "wall",
                    builtin_ai_s: float | None = None, reference_s: float | None = None,
                    runs: int | None = None, confidence: float = 0.95) -> str:
    """The mean curve, its confidence band and each run's points, with the built-in AI and reference
    lines; written to `path` through a temporary file. Returns path."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .lapstats import save_figure
    _, scale, label = X_AXES[x]
    fig, ax = plt.subplots(figsize=(8, 4.5))
    pts = [p for p in points if p.mean_s is not None and math.isfinite(p.x)]
    xs = np.array([p.x * scale for p in pts])
    ax.plot(xs, [p.mean_s for p in pts], "o-", color="C0", label=f"mean over {runs or '?'} runs")
    if any(p.ci_low_s is not None for p in pts):  # NaN leaves a gap where an epoch has no interval
        nan = float("nan")
        ax.fill_between(xs, [nan if p.ci_low_s is None else p.ci_low_s for p in pts],
                        [nan if p.ci_high_s is None else p.ci_high_s for p in pts],
                        color="C0", alpha=0.25, label=f"{100 * confidence:.0f} % confidence (t)")
    for p in pts:
        ax.plot([p.x * scale] * len(p.laps_s), p.laps_s, ".", color="C0", alpha=0.35)
    for value, name, style in ((builtin_ai_s, "built-in AI", "--"), (reference_s, "reference lap", ":")):
        if value is not None:
            ax.axhline(value, color="k", linestyle=style, linewidth=1.2, label=f"{name} {value:.3f} s")
    ax.set_xlabel(label)
    ax.set_ylabel("best valid evaluation lap (s)")
    ax.set_title("training curve over seeds")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return os.fspath(path)
