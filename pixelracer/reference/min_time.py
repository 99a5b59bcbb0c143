"""Refining the minimum-curvature line toward minimum lap time (optional; `pixelracer reference --min-time`).

Minimum curvature is close to minimum time in corners but ignores where the car is slow: a line
that sacrifices a little entry speed for an earlier, straighter exit can gain on the straight
after. The refinement is a pattern search on the line's lateral offsets: for each station in turn
(every `stride` stations), push the line toward either side by a smooth Gaussian bump (width
`width_m`, height `step_m`), clipped to the same limits as the minimum-curvature line, and keep the
first push that lowers the speed profile's lap time. Sweeps repeat with smaller bumps. Every
candidate is scored by the full quasi-steady-state profile of the car model, so the result is
the lap time of our own physics, not a proxy. It is deterministic and only ever accepts
improvements; it finds a local optimum near the minimum-curvature line.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, replace

import numpy as np

from .racing_line import RacingLine, path_from_points
from .speed_profile import speed_profile

# (bump width m, bump height m, station stride, sweeps): coarse to fine
DEFAULT_SCHEDULE: tuple[tuple[float, float, int, int], ...] = ((60.0, 1.0, 20, 2), (30.0, 0.5, 10, 2), (30.0, 0.25, 10, 1))


@dataclass(frozen=True)
class MinTimeResult:
    """The refined line, its lap time, the minimum-curvature lap time and the profile evaluations made."""

    line: RacingLine
    lap_time: float
    start_lap_time: float
    evaluations: int


def line_with_offsets(track, base: RacingLine, n: np.ndarray) -> RacingLine:
    """A `RacingLine` through the same stations as `base` at lateral offsets n."""
    c = track.sample(base.s)[:, :2]
    xy = c + n[:, None] * track.normal(base.s)
    return RacingLine(**path_from_points(track, base.s, xy), n=n, n_min=base.n_min, n_max=base.n_max, margin=base.margin)


def refine_min_time(track, line: RacingLine, car, tyre,
                    schedule: tuple[tuple[float, float, int, int], ...] = DEFAULT_SCHEDULE,
                    progress: bool = False) -> MinTimeResult:
    """Refine `line` (a minimum-curvature `RacingLine` with offsets and limits) toward minimum lap time."""
    if line.n is None or line.n_min is None or line.n_max is None:
        raise ValueError("refine_min_time needs a line with offsets and limits (from min_curvature_line)")
    n = np.asarray(line.n, dtype=np.float64).copy()
    lo, hi = line.n_min, line.n_max
    m = len(n)
    ds = track.length / m
    idx = np.arange(m)
    evals = 0

    def lap(offsets: np.ndarray) -> float:
        nonlocal evals
        evals += 1
        return speed_profile(line_with_offsets(track, line, offsets), car, tyre).lap_time

    start = best = lap(n)
    t0 = time.perf_counter()
    for width_m, height_m, stride, sweeps in schedule:
        for sweep in range(sweeps):
            accepted = 0
            for k in range(0, m, max(1, int(stride))):
                d = np.minimum(np.abs(idx - k), m - np.abs(idx - k)) * ds
                bump = height_m * np.exp(-0.5 * (d / width_m) ** 2)
                for sign in (1.0, -1.0):
                    cand = np.clip(n + sign * bump, lo, hi)
                    t = lap(cand)
                    if t < best - 1e-4:
                        best, n = t, cand
                        accepted += 1
                        break
            if progress:
                print(f"min-time: bumps {width_m:.0f} m x {height_m:.2f} m, sweep {sweep + 1}/{sweeps}: "
                      f"{best:.3f} s ({accepted} accepted, {time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
            if accepted == 0:
                break
    return MinTimeResult(line=line_with_offsets(track, line, n), lap_time=best, start_lap_time=start, evaluations=evals)


def refine_reference(ref, schedule=DEFAULT_SCHEDULE, progress: bool = False):
    """A `Reference` on the minimum-time-refined line (its profile and lap time recomputed)."""
    res = refine_min_time(ref.track, ref.line, ref.car, ref.tyre, schedule, progress)
    return replace(ref, line=res.line, profile=speed_profile(res.line, ref.car, ref.tyre)), res
