"""The reference lap and the built-in AI's laps of a task as plain data: the one function behind
`pixelracer reference`, the training evaluations' and `pixelracer eval`'s comparisons.

    >>> from pixelracer.reference.summary import reference_times
    >>> reference_times("monza")                     # {'reference_lap_s': 104.101, 'builtin_ai_best_lap_s': ...}
    >>> reference_times(None, track="oval", car="alfa_romeo_4c", tyre="sport_medium")
"""
from __future__ import annotations

import functools
from dataclasses import replace
from typing import Any

from .reference import Reference, compute_reference, driver_config_for, practice_result, run_builtin_ai, \
    scenario_reference

TIME_KEYS = ("track", "car", "tyre", "reference_lap_s", "builtin_ai_best_lap_s")


def task_reference(scenario: str | None, track: str | None = None, car: str | None = None,
                   tyre: str | None = None) -> Reference:
    """The reference of a scenario (track/car/tyre overriding its own), or of a track, car and tyre."""
    if scenario:
        return scenario_reference(scenario, track=track, car=car, tyre=tyre)
    missing = [k for k, v in (("track", track), ("car", car), ("tyre", tyre)) if not v]
    if missing:
        raise ValueError(f"no scenario and no {', '.join(missing)}: nothing to compute a reference for")
    return compute_reference(track, car, tyre)


def reference_summary(scenario: str | None, track: str | None = None, car: str | None = None,
                      tyre: str | None = None, laps: int = 4, speed_factor: float | None = None,
                      builtin_ai: bool = True, min_time: bool = False, progress: bool = False,
                      practice_runs: int | None = None) -> tuple[dict[str, Any], Reference]:
    """(summary, Reference): the reference lap and, with `builtin_ai`, the built-in AI's `laps` flying laps.

    The built-in AI drives with the scenario's tuning (`SCENARIO_DRIVERS`) unless track, car or tyre
    override the scenario's (then `DriverConfig()`, no practice); `speed_factor` replaces its margin
    and `practice_runs` its number of practice runs (0: none).
    `min_time` first refines the racing line toward minimum lap time (slow; progress on stderr).
    The summary is what `pixelracer reference --json` prints.
    """
    if laps < 1:
        raise ValueError(f"--laps must be >= 1, got {laps}")
    if practice_runs is not None and practice_runs < 0:
        raise ValueError(f"--practice-runs must be >= 0, got {practice_runs}")
    ref = task_reference(scenario, track, car, tyre)
    refined = None
    if min_time:
        from .min_time import refine_reference
        ref, refined = refine_reference(ref, progress=progress)
    out: dict[str, Any] = {"scenario": scenario, **ref.summary()}
    if refined is not None:
        out["min_time"] = {"min_curvature_lap_s": round(refined.start_lap_time, 3),
                           "gain_s": round(refined.start_lap_time - refined.lap_time, 3),
                           "profile_evaluations": refined.evaluations}
    if builtin_ai:
        overridden = scenario is None or any((track, car, tyre))
        cfg = driver_config_for(None if overridden else scenario, speed_factor)
        if practice_runs is not None:
            cfg = replace(cfg, practice_runs=practice_runs)
        out.update(_builtin_ai_laps(ref, laps, cfg))
    return out, ref


def _builtin_ai_laps(ref: Reference, laps: int, cfg) -> dict[str, Any]:
    """The built-in AI's laps, best lap, gap and practice, as summary fields."""
    res = run_builtin_ai(ref, laps=laps, config=cfg)
    best = res.best_lap
    out: dict[str, Any] = {
        "builtin_ai_speed_factor": cfg.speed_factor,
        "builtin_ai_laps_s": [round(t, 3) for t in res.lap_times], "builtin_ai_valid_laps": res.valid,
        "builtin_ai_best_lap_s": None if best is None else round(best, 3),
        "builtin_ai_gap_s": None if best is None else round(best - ref.lap_time, 3),
        "builtin_ai_gap_pct": None if best is None else round(100 * (best / ref.lap_time - 1), 2),
        "builtin_ai_completed": res.completed}
    practice = practice_result(ref, cfg)
    if practice is not None:
        out["builtin_ai_practice"] = {"runs": practice.runs, "clean": practice.clean,
                                      "incidents_per_run": [len(x) for x in practice.incidents],
                                      "min_local_factor": round(float(practice.local_factor.min()), 3),
                                      "slowed_share": round(float((practice.local_factor < 1.0).mean()), 3)}
    return out


def reference_times(scenario: str | None, track: str | None = None, car: str | None = None,
                    tyre: str | None = None, laps: int = 4) -> dict[str, Any]:
    """{'track', 'car', 'tyre', 'reference_lap_s', 'builtin_ai_best_lap_s'} of a task (cached per process).

    The built-in AI's best is None when none of its `laps` laps was valid. Raises ValueError for a
    task that names no track, car and tyre, and the loaders' errors for unknown names."""
    return dict(_cached_times(scenario or None, track or None, car or None, tyre or None, int(laps)))


@functools.lru_cache(maxsize=32)
def _cached_times(scenario, track, car, tyre, laps) -> tuple[tuple[str, Any], ...]:
    summary, _ = reference_summary(scenario, track, car, tyre, laps=laps)
    return tuple((k, summary[k]) for k in TIME_KEYS if k in summary)
