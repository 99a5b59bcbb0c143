"""Evaluation with flying laps, and the comparison with the built-in AI and the reference lap.

`flying_laps(env_cfg, driver, laps)` runs a driver (a callable obs -> action) from a standing start
on the line: the out-lap ends at the first crossing of the line, where timing starts, and the next
`laps` laps are timed (flying laps). It uses the project's protocol `pixelracer.env.flying_lap`
(its rolling start before the line, its lap and validity rules) when that module exists, and
otherwise the small implementation below with the same role; the result says which (`protocol`). A run also stops when the car makes no progress for
`stuck_seconds` or a lap takes longer than `max_lap_s` (a DNF: fewer laps than asked).
"""
from __future__ import annotations

import contextlib
import importlib
import io
import json
import math

import numpy as np


def _project_protocol():
    try:
        return importlib.import_module("pixelracer.env.flying_lap")
    except ImportError:
        return None


def flying_laps(env_cfg, driver, laps: int = 2, max_lap_s: float = 300.0, stuck_seconds: float = 20.0,
                seed: int = 0) -> dict:
    """Lap times, validity, sector times, progress and return of `laps` flying laps of `driver`."""
    proto = _project_protocol()
    if proto is not None and hasattr(proto, "run_flying_laps") and hasattr(proto, "FlyingLapProtocol"):
        return _from_project(proto, env_cfg, driver, laps, max_lap_s)
    return _own_flying_laps(env_cfg, driver, laps, max_lap_s, stuck_seconds, seed)


class _Counting:
    """A RacingEnv wrapper that adds up the reward (the protocol reports laps only)."""

    def __init__(self, env):
        self.env, self.core, self.total = env, env.core, 0.0

    def reset(self, **kw):
        self.total = 0.0
        return self.env.reset(**kw)

    def step(self, action):
        out = self.env.step(action)
        self.total += float(out[1])
        return out


def _from_project(proto, env_cfg, driver, laps, max_lap_s) -> dict:
    """The project's protocol (pixelracer.env.flying_lap): its start, lap rules and validity."""
    from ..env import RacingEnv
    protocol = proto.FlyingLapProtocol(laps=laps, max_lap_s=max_lap_s)
    probe = RacingEnv(env_cfg.replace(image=False))
    length = probe.core.track.length
    env = _Counting(RacingEnv(proto.flying_lap_config(env_cfg, protocol, length)))
    seen = {"first": None, "last": 0.0}

    def on_step(obs, info):
        if seen["first"] is None:
            seen["first"] = info["progress"]
        seen["last"] = info["progress"]

    res = proto.run_flying_laps(env, proto.policy_driver(driver), protocol, on_step=on_step)
    out = {"lap_times": list(res.lap_times), "valid": list(res.valid), "sector_times": list(res.sector_times),
           "off_course_s": [float(x) for x in res.off_course_s], "wall_s": [float(x) for x in res.wall_s],
           "off_course_at": res.off_course_at, "wall_at": res.wall_at,
           "progress_m": float(seen["last"] - (seen["first"] or 0.0)), "return": env.total,
           "steps": int(round(res.elapsed_s * 10)), "sim_seconds": float(res.elapsed_s),
           "stop_reason": res.stop["reason"],
           "stop": res.stop,
           "protocol": "pixelracer.env.flying_lap"}
    return _summarise(out)


def _own_flying_laps(env_cfg, driver, laps, max_lap_s, stuck_seconds, seed) -> dict:
    from ..env import RacingEnv
    horizon_s = (laps + 1) * max_lap_s + 10.0
    env = RacingEnv(env_cfg.replace(episode_seconds=horizon_s, early_termination=False))
    obs, info = env.reset(seed=seed, options={"s": 1.0, "offset": 0.0, "speed": 0.0, "heading_offset": 0.0})
    total, steps = 0.0, 0
    best_progress, since_progress = info["progress"], 0.0
    lap_started_at = 0.0
    reason = "laps done"
    while True:
        obs, r, term, trunc, info = env.step(driver(obs))
        total += r
        steps += 1
        t = steps * 0.1
        if info["progress"] > best_progress + 1.0:
            best_progress, since_progress = info["progress"], 0.0
        else:
            since_progress += 0.1
        if info["lap_count"] >= laps:
            break
        # before timing starts (the out-lap) count from the start
        lap_time_now = t - lap_started_at if info["current_lap_time"] is None else info["current_lap_time"]
        if since_progress >= stuck_seconds:
            reason = "stuck"
            break
        if lap_time_now > max_lap_s:
            reason = "lap too long"
            break
        if term or trunc:
            reason = "episode ended"
            break
    res = {"lap_times": list(info["lap_times"]), "valid": list(info["lap_valid"]),
           "sector_times": list(info["sector_times"]), "progress_m": float(info["progress"]),
           "return": float(total), "steps": steps, "sim_seconds": steps * 0.1, "stop_reason": reason,
           "protocol": "pixelracer.train.evaluate (own; pixelracer.env.flying_lap not available)"}
    return _summarise(res)


def _summarise(res: dict) -> dict:
    times = [float(x) for x in res.get("lap_times", [])]
    valid = [bool(v) for v in res.get("valid", res.get("lap_valid", [True] * len(times)))]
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
    """{'reference_lap_s', 'builtin_ai_best_lap_s'} from `pixelracer reference`, or a note why not.

    With track/car/tyre (overriding the scenario's) the reference is that combination's, and the
    built-in AI drives with its default tuning (`DriverConfig()`, no per-scenario practice)."""
    overrides = [x for k, v in (("--track", track), ("--car", car), ("--tyre", tyre)) if v for x in (k, v)]
    if not scenario and not overrides:
        return {"available": False, "note": "no scenario and no track/car/tyre: no reference times"}
    from .. import cli
    if "reference" not in cli.COMMANDS:
        return {"available": False, "note": "`pixelracer reference` is not available yet (built-in AI and "
                                             "reference lap not in this installation)"}
    buf = io.StringIO()
    try:
        with contextlib.redirect_stdout(buf):
            rc = cli.main(["reference", "--scenario", scenario or "monza", *overrides, "--json"])
        data = json.loads(buf.getvalue())
    except (SystemExit, json.JSONDecodeError, Exception) as exc:  # noqa: BLE001 - report, never crash an eval
        return {"available": False, "note": f"`pixelracer reference` failed: {exc}"}
    if rc != 0:
        return {"available": False, "note": f"`pixelracer reference` exited with {rc}"}
    out = {"available": True}
    for k in ("track", "car", "tyre", "reference_lap_s", "builtin_ai_best_lap_s"):
        if k in data:
            out[k] = data[k]
    return out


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
