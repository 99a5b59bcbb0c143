"""Evaluation with flying laps, and the comparison with the built-in AI and the reference lap.

`flying_laps(env_cfg, driver, laps)` drives `laps` flying laps of a driver (a callable obs -> action,
or obs, info -> action) under the project's one protocol, `pixelracer.env.flying_lap`: a rolling
start 300 m before the line (the out-lap, not timed), then `laps` timed laps back to back; a lap is
invalid with time off the course (3 or more tyres beyond the limits) or in wall contact; a lap
longer than `max_lap_s` ends the run (fewer laps than asked). The training loop's epoch
evaluations use it; `pixelracer eval` drives the same protocol for many cars at once
(`pixelracer.analysis.evaluate`). `reference_times` asks the reference layer for the task's
reference lap and built-in AI (`pixelracer.reference.reference_times`).
"""
from __future__ import annotations

import math

import numpy as np

from ..env.flying_lap import FlyingLapProtocol, FlyingLapResult, as_driver, flying_lap_config, run_flying_laps

PROTOCOL = "pixelracer.env.flying_lap"


def eval_protocol(laps: int, max_lap_s: float) -> FlyingLapProtocol:
    """The evaluations' protocol: `laps` flying laps from the default rolling start, `max_lap_s` a lap."""
    return FlyingLapProtocol(laps=laps, max_lap_s=max_lap_s)


def track_length(env_cfg) -> float:
    """The length (m) of the track an env config drives."""
    from ..sim import load_track
    return float(load_track(env_cfg.resolved()["track"]).length)


class _Counting:
    """A RacingEnv wrapper that adds up the reward and the progress (the protocol reports laps only)."""

    def __init__(self, env):
        self.env, self.core, self.total = env, env.core, 0.0
        self.first_progress: float | None = None
        self.last_progress = 0.0

    def reset(self, **kw):
        self.total = 0.0
        obs, info = self.env.reset(**kw)
        self.first_progress = self.last_progress = float(info["progress"])
        return obs, info

    def step(self, action):
        out = self.env.step(action)
        self.total += float(out[1])
        self.last_progress = float(out[4]["progress"])
        return out


def flying_laps(env_cfg, driver, laps: int = 2, max_lap_s: float = 300.0, seed: int = 0) -> dict:
    """Lap times, validity, sector times, progress and return of `laps` flying laps of `driver`.

    seed seeds the env's random generator (it matters only for noise, dropout or realtime latency;
    the start is the protocol's, always the same)."""
    from ..env import RacingEnv
    protocol = eval_protocol(laps, max_lap_s)
    env = _Counting(RacingEnv(flying_lap_config(env_cfg, protocol, track_length(env_cfg))))
    env.core.seed(0, seed)
    res = run_flying_laps(env, as_driver(driver), protocol)
    return result_dict(res, progress_m=env.last_progress - (env.first_progress or 0.0), total_return=env.total)


def result_dict(res: FlyingLapResult, progress_m: float, total_return: float) -> dict:
    """A protocol result as the evaluations' dict (lap times, validity, where laps went off, summary)."""
    out = {"lap_times": list(res.lap_times), "valid": list(res.valid), "sector_times": list(res.sector_times),
           "off_course_s": [float(x) for x in res.off_course_s], "wall_s": [float(x) for x in res.wall_s],
           "off_course_at": res.off_course_at, "wall_at": res.wall_at,
           "progress_m": float(progress_m), "return": float(total_return),
           "steps": int(round(res.elapsed_s * 10)), "sim_seconds": float(res.elapsed_s),
           "stop_reason": res.stop["reason"], "stop": res.stop, "protocol": PROTOCOL}
    return summarise(out)


def summarise(res: dict) -> dict:
    """Add laps_completed, valid_laps and the best, mean and (population) std of the valid laps."""
    times = [float(x) for x in res.get("lap_times", [])]
    valid = [bool(v) for v in res.get("valid", [True] * len(times))]
    vt = [t for t, v in zip(times, valid) if v]
    res["lap_times"], res["valid"] = times, valid
    res["laps_completed"] = len(times)
    res["valid_laps"] = len(vt)
    res["best_valid_lap_s"] = min(vt) if vt else None
    res["mean_valid_lap_s"] = float(np.mean(vt)) if vt else None
    res["std_valid_lap_s"] = float(np.std(vt)) if len(vt) > 1 else (0.0 if vt else None)
    return res


def reference_times(scenario: str | None, track: str | None = None, car: str | None = None,
                    tyre: str | None = None) -> dict:
    """{'available', 'track', 'car', 'tyre', 'reference_lap_s', 'builtin_ai_best_lap_s'}, or
    {'available': False, 'note'} when the task has none (no scenario and no track/car/tyre, a
    track file that is gone): an evaluation reports its laps either way.

    From `pixelracer.reference.reference_times`, the function `pixelracer reference` reports too.
    With track/car/tyre (overriding the scenario's) the reference is that combination's, and the
    built-in AI drives with its default tuning (`DriverConfig()`, no per-scenario practice)."""
    from ..reference import reference_times as task_times
    if not scenario and not any((track, car, tyre)):
        return {"available": False, "note": "no scenario and no track/car/tyre: no reference times"}
    try:
        return {"available": True, **task_times(scenario, track, car, tyre)}
    except (ValueError, KeyError, FileNotFoundError) as exc:
        return {"available": False, "note": f"no reference times: {exc}"}


def compare(result: dict, ref: dict) -> dict:
    """Gaps of the best valid lap to the references (s; negative = faster)."""
    best = result.get("best_valid_lap_s")
    out = {}
    for k, name in (("reference_lap_s", "gap_to_reference_s"), ("builtin_ai_best_lap_s", "gap_to_builtin_ai_s")):
        v = ref.get(k)
        if best is not None and isinstance(v, (int, float)) and math.isfinite(v):
            out[name] = best - v
    return out


def fixed_horizon_return(env_cfg, driver, steps: int = 300, starts: tuple[float, ...] = (0.0,), seed: int = 0,
                         speed: float = 0.0) -> dict:
    """Mean return and progress of `driver` over `steps` steps from starts at arc lengths `starts`
    (on the centre line, at `speed` m/s: 0 is a standing start).

    A simple, protocol-free yardstick (used by the learning smoke test to compare with a random policy).
    """
    from ..env import RacingEnv
    env = RacingEnv(env_cfg.replace(episode_seconds=steps / 10.0 + 1.0, early_termination=False))
    rets, progs = [], []
    for i, s in enumerate(starts):
        obs, info = env.reset(seed=seed + i, options={"s": float(s), "offset": 0.0, "speed": float(speed)})
        p0, total = info["progress"], 0.0
        for _ in range(steps):
            obs, r, term, trunc, info = env.step(driver(obs))
            total += r
            if term or trunc:
                break
        rets.append(total)
        progs.append(info["progress"] - p0)
    return {"return": float(np.mean(rets)), "progress_m": float(np.mean(progs)), "returns": rets, "progress": progs}
