"""Practice runs: the built-in AI learns where along the line it must keep a wider margin.

A single speed factor on the whole profile is set by the hardest corner: on Spa the 4C needs 0.90
for clean laps because it steps out under braking into two or three fast corners, and drives every
other corner 10 % under the profile for it. Practice works like a driver learning a track: drive
flying laps, note every incident (off course, wall contact, the car leaving the line by more than
`max_error_m`), lower the target speed locally before each one (a taper over `practice_before_m`,
flat to `practice_after_m` past it, `practice_cut` each time) and drive again, until a run is
clean or `practice_runs` runs are used. The result is a local factor per racing-line point that
`BuiltinDriver` multiplies into its target speed. It is deterministic (the simulator is), so the
same reference and config always give the same margins.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..env.flying_lap import run_flying_laps
from .driver import BuiltinDriver, DriverConfig


@dataclass(frozen=True)
class PracticeResult:
    """The learned local factor, the incidents (line arc length, m) of each run and whether the last run was clean."""

    local_factor: np.ndarray
    incidents: list[list[float]]
    clean: bool

    @property
    def runs(self) -> int:
        return len(self.incidents)


def incident_starts(u: np.ndarray, bad: np.ndarray, min_gap_m: float = 100.0) -> list[float]:
    """Line positions where a run of `bad` steps begins (one per incident, at least min_gap_m apart)."""
    out: list[float] = []
    prev = False
    for ui, b in zip(u, bad):
        if b and not prev and (not out or abs(ui - out[-1]) > min_gap_m):
            out.append(float(ui))
        prev = bool(b)
    return out


def lower_before(factor: np.ndarray, u: np.ndarray, length: float, u0: float, cut: float,
                 before_m: float, after_m: float, floor: float) -> np.ndarray:
    """factor lowered by `cut` around u0: a cosine taper over before_m, flat until after_m past u0."""
    d = np.mod(u - u0 + before_m, length) - before_m  # signed distance from u0, in [-before_m, length - before_m)
    w = np.zeros_like(u)
    taper = (d >= -before_m) & (d < -0.5 * before_m)
    w[taper] = 0.5 - 0.5 * np.cos(math.pi * (d[taper] + before_m) / (0.5 * before_m))
    w[(d >= -0.5 * before_m) & (d <= after_m)] = 1.0
    return np.maximum(factor * (1.0 - cut * w), floor)


def practise(ref, config: DriverConfig, env=None, laps: int = 4, max_error_m: float = 3.0) -> PracticeResult:
    """Learn the built-in AI's local margins on `ref` (a `Reference`) with `config.practice_runs` runs.

    Each run is the flying-lap protocol with `laps` laps (its out-lap counts too: an incident there
    would happen on a lap as well).
    """
    from .reference import builtin_env
    if config.practice_runs < 1:
        raise ValueError(f"practice_runs must be >= 1, got {config.practice_runs}")
    protocol = ref.protocol(laps=laps)
    env = env or builtin_env(ref, protocol)
    line_u = ref.line.u
    factor = np.ones_like(ref.profile.v)
    history: list[list[float]] = []
    for _ in range(config.practice_runs):
        driver = BuiltinDriver(ref.line, ref.profile, ref.car, ref.tyre, config, env.proprio_names, factor)
        u_log, bad_log = [], []
        last = {"off": 0.0, "wall": 0.0}

        def watch(obs, info, driver=driver, last=last, u_log=u_log, bad_log=bad_log):
            off, wall = info["off_course_time"], info["wall_time"]
            _, err = driver._nearest(info["position"][0], info["position"][1])
            bad = off > last["off"] or wall > last["wall"] or abs(err) > max_error_m
            last["off"], last["wall"] = off, wall
            u_log.append(line_u[driver.idx])
            bad_log.append(bad)

        res = run_flying_laps(env, driver, protocol, on_step=watch)
        found = incident_starts(np.asarray(u_log), np.asarray(bad_log))
        if not res.completed and u_log:
            found.append(float(u_log[-1]))  # stopped (spun, stuck or too slow): slow down where it ended
        history.append(found)
        if res.completed and all(res.valid) and not found:
            return PracticeResult(factor, history, True)
        for u0 in found:
            factor = lower_before(factor, line_u, ref.line.length, u0, config.practice_cut,
                                  config.practice_before_m, config.practice_after_m, config.practice_floor)
    return PracticeResult(factor, history, False)
