"""The flying-lap protocol: how every lap time pixelracer reports is measured.

The paper reports GT7 time-trial laps (best of several flying laps). Here:

1. Start: the car is placed `run_up_m` metres before the start/finish line, at lateral offset
   `start.offset` (the racing line's offset there, from `pixelracer.reference`), aligned with the
   racing line (`start.heading_offset`) and rolling at `start.speed` (the reference speed profile
   there), in the gear the simulator picks for that speed. Every driver gets the same start.
2. The run-up to the line is the out-lap: it is not timed. Timing starts at the first forward
   crossing of the line.
3. Laps: the simulator's timing. A lap counts when the car crosses the line forward after a whole
   lap of continuous progress since the previous crossing (cutting across the infield or
   reversing over the line never counts). `laps` laps are driven back to back without a reset.
4. Valid lap: no time with three or more tyres beyond the track limits (curbs count as inside),
   as the simulator judges it, and, with `wall_invalidates` (the default), no wall contact at
   any time during the lap. The simulator alone does not invalidate a lap for wall contact; GT7's
   time trial penalises it, and a clean lap is what a reference should be, so the protocol does.
   A control step in which the car touches a wall and crosses the line marks both laps.
5. Time limit: each lap must be completed within `max_lap_s` (default: the track length at
   10 m/s); a driver that stops or loses its way ends the run with fewer laps.
6. Result: lap times, validity, sector times, per-lap off-course and wall-contact times; the
   best lap is the fastest valid one.

A driver is any callable `driver(obs, info) -> action` (the env's action: delta steering in
units of 3 degrees, combined throttle/brake), or an obs-only policy wrapped with
`policy_driver`. The env must not truncate before the protocol ends: build it with
`flying_lap_config`.

`run_flying_laps` drives one `RacingEnv`; the rules themselves live in `FlyingLapTimer` (one car's
clock, lap book and stop rules), which `pixelracer.analysis.evaluate.batched_flying_laps` also uses,
one timer a car, to drive many cars of a `RacingVectorEnv` at once.
"""
from __future__ import annotations

import inspect
import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from .config import EnvConfig

Driver = Callable[[dict, dict], Any]
STEP_SECONDS = 0.1


@dataclass(frozen=True)
class FlyingStart:
    """Where the car starts: `run_up_m` before the line, offset (m, + left), speed (m/s), heading
    offset (rad) relative to the centre line."""

    run_up_m: float = 300.0
    offset: float = 0.0
    speed: float = 30.0
    heading_offset: float = 0.0


@dataclass(frozen=True)
class FlyingLapProtocol:
    """The protocol's settings (see the module docstring)."""

    laps: int = 4
    start: FlyingStart = field(default_factory=FlyingStart)
    wall_invalidates: bool = True
    max_lap_s: float | None = None

    def __post_init__(self):
        if int(self.laps) < 1:
            raise ValueError(f"laps must be >= 1, got {self.laps}")
        if not self.start.run_up_m >= 0.0:
            raise ValueError(f"run_up_m must be >= 0, got {self.start.run_up_m}")
        if not (math.isfinite(self.start.speed) and self.start.speed >= 0.0):
            raise ValueError(f"start speed must be finite and >= 0, got {self.start.speed}")
        if self.max_lap_s is not None and not self.max_lap_s > 0:
            raise ValueError(f"max_lap_s must be > 0, got {self.max_lap_s}")

    def lap_limit(self, track_length: float) -> float:
        """Seconds allowed per lap."""
        return float(self.max_lap_s) if self.max_lap_s is not None else track_length / 10.0

    def time_budget(self, track_length: float) -> float:
        """Seconds the whole run may take: the run-up plus every lap at the lap limit."""
        run_up = self.start.run_up_m / max(self.start.speed, 5.0) + 30.0
        return run_up + self.laps * self.lap_limit(track_length)

    def reset_options(self, track_length: float) -> dict:
        """The env's deterministic reset options for the start."""
        st = self.start
        return {"s": (track_length - st.run_up_m) % track_length, "offset": st.offset, "speed": st.speed,
                "heading_offset": st.heading_offset}


@dataclass
class FlyingLapResult:
    """Laps of one run: times (s), validity, sectors, off-course and wall-contact times per lap."""

    lap_times: list[float]
    valid: list[bool]
    sector_times: list[list[float]]
    off_course_s: list[float]
    wall_s: list[float]
    completed: bool
    elapsed_s: float
    trace: dict[str, np.ndarray] | None = None
    stop: dict = field(default_factory=dict)
    """how the run ended: reason ('laps done', 'lap time limit', 'episode time limit', 'terminated'),
    and for a run that ended early the lap it ended in (1-based timed lap, 0 the out-lap), the
    position (s_m), speed and that lap's off-course and wall-contact stretches"""
    off_course_at: list[list[list[float]]] = field(default_factory=list)
    """per lap, the stretches [s_from, s_to] (m from the line) where the car was off course"""
    wall_at: list[list[list[float]]] = field(default_factory=list)
    """per lap, the stretches [s_from, s_to] (m) with wall contact"""

    @property
    def valid_laps(self) -> list[float]:
        return [t for t, ok in zip(self.lap_times, self.valid) if ok]

    @property
    def best_lap(self) -> float | None:
        """The fastest valid lap (s), or None without one."""
        return min(self.valid_laps) if self.valid_laps else None

    def to_dict(self) -> dict:
        return {"lap_times_s": self.lap_times, "valid": self.valid, "sector_times_s": self.sector_times,
                "off_course_s": self.off_course_s, "wall_s": self.wall_s, "off_course_at": self.off_course_at,
                "wall_at": self.wall_at, "stop": self.stop, "completed": self.completed,
                "best_lap_s": self.best_lap, "elapsed_s": self.elapsed_s}


def flying_lap_config(config: EnvConfig, protocol: FlyingLapProtocol, track_length: float) -> EnvConfig:
    """`config` with an episode long enough for the protocol and no early termination."""
    return config.replace(episode_seconds=max(config.episode_seconds, protocol.time_budget(track_length)),
                          early_termination=False)


def policy_driver(policy: Callable[[dict], Any]) -> Driver:
    """Wrap an obs-only policy (obs -> action) as a protocol driver."""
    def drive(obs: dict, info: dict):
        return policy(obs)
    return drive


def as_driver(driver) -> Driver:
    """Accept driver(obs, info) or policy(obs)."""
    try:
        params = [p for p in inspect.signature(driver).parameters.values()
                  if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) and p.default is p.empty]
        varargs = any(p.kind == p.VAR_POSITIONAL for p in inspect.signature(driver).parameters.values())
    except (TypeError, ValueError):
        return driver
    if len(params) == 1 and not varargs:
        return policy_driver(driver)
    return driver


class _LapBook:
    """Per-lap off-course and wall-contact accounting from the env's cumulative counters.

    Besides the seconds, it keeps where they happened: per lap, the stretches [s_from, s_to] (metres
    from the line) of consecutive control steps with off-course (or wall-contact) time.
    """

    def __init__(self, info: dict):
        self.laps_seen = info["lap_count"]
        self.timing = info["current_lap_time"] is not None
        self.off = [0.0]
        self.wall = [0.0]
        self.off_at: list[list[list[float]]] = [[]]
        self.wall_at: list[list[list[float]]] = [[]]
        self._was_off = self._was_wall = False
        self.prev_off, self.prev_wall = info["off_course_time"], info["wall_time"]

    @staticmethod
    def _mark(stretches: list[list[float]], hit: bool, was: bool, s: float) -> bool:
        if hit:
            if was and stretches:
                stretches[-1][1] = s
            else:
                stretches.append([s, s])
        return hit

    def update(self, info: dict) -> None:
        d_off = info["off_course_time"] - self.prev_off
        d_wall = info["wall_time"] - self.prev_wall
        self.prev_off, self.prev_wall = info["off_course_time"], info["wall_time"]
        s = round(float(info["s"]), 1)
        self.off[-1] += d_off
        self.wall[-1] += d_wall
        self._was_off = self._mark(self.off_at[-1], d_off > 0.0, self._was_off, s)
        self._was_wall = self._mark(self.wall_at[-1], d_wall > 0.0, self._was_wall, s)
        new = info["lap_count"] - self.laps_seen
        started = not self.timing and info["current_lap_time"] is not None
        if started:  # the out-lap ended: its counts are not a lap's
            self.off[-1], self.wall[-1] = 0.0, d_wall
            self.off_at[-1], self.wall_at[-1] = [], ([[s, s]] if d_wall > 0.0 else [])
            self._was_off = False
            self.timing = True
            new = max(new, 0)
        for _ in range(new):
            self.off.append(0.0)
            self.wall.append(d_wall)  # a contact in the crossing step marks both laps
            self.off_at.append([])
            self.wall_at.append([[s, s]] if d_wall > 0.0 else [])
            self._was_off = False
        self.laps_seen = info["lap_count"]


class FlyingLapTimer:
    """One car's run under the protocol: fed the env's info after the reset and after every step.

    It keeps the clock, the per-lap off-course and wall-contact book and the stop rules (laps done,
    lap time limit, the episode's end), and turns them into a `FlyingLapResult`. `run_flying_laps`
    drives one env with it; `pixelracer.analysis.evaluate` drives the cars of a vector env with one
    timer a car, so every lap pixelracer reports is judged by this class.
    """

    def __init__(self, protocol: FlyingLapProtocol, track_length: float, info: dict, record: bool = False):
        self.protocol = protocol
        self.limit = protocol.lap_limit(track_length)
        self.book = _LapBook(info)
        self.info = info
        self.t = 0.0
        self.lap_clock = 0.0
        self.completed = False
        self.done = False
        self._terminated = False
        self.trace: dict[str, list] | None = (
            {k: [] for k in ("t", "s", "n", "speed", "x", "y", "lap", "tyres_off")} if record else None)

    def update(self, info: dict, terminated: bool = False, truncated: bool = False) -> bool:
        """Account one control step (its info and the env's flags); True once the run is over."""
        if self.done:
            raise RuntimeError("the run is over: a FlyingLapTimer takes no more steps")
        self.t += STEP_SECONDS
        self.lap_clock = info["current_lap_time"] if info["current_lap_time"] is not None else self.t
        self.book.update(info)
        self.info = info
        if self.trace is not None:
            for k, v in (("t", self.t), ("s", info["s"]), ("n", info["lateral_offset"]), ("speed", info["speed"]),
                         ("x", info["position"][0]), ("y", info["position"][1]), ("lap", info["lap_count"]),
                         ("tyres_off", info["tyres_off"])):
                self.trace[k].append(v)
        if info["lap_count"] >= self.protocol.laps:
            self.completed = self.done = True
        elif terminated or truncated or self.lap_clock > self.limit:
            self.done, self._terminated = True, bool(terminated)
        return self.done

    def _stop(self, n: int) -> dict:
        """How the run ended (see `FlyingLapResult.stop`)."""
        if self.completed:
            return {"reason": "laps done"}
        info, book = self.info, self.book
        over = self.lap_clock > self.limit
        reason = "lap time limit" if over else ("terminated" if self._terminated else "episode time limit")
        return {"reason": reason, "lap": n + 1 if book.timing else 0, "s_m": round(float(info["s"]), 1),
                "speed_kmh": round(float(info["speed"]) * 3.6, 1), "lap_limit_s": self.limit,
                "off_course_at": book.off_at[n] if book.timing and n < len(book.off_at) else [],
                "wall_at": book.wall_at[n] if book.timing and n < len(book.wall_at) else []}

    def result(self) -> FlyingLapResult:
        """The laps so far: times, validity (off course or, with `wall_invalidates`, wall contact), sectors."""
        info, book, protocol = self.info, self.book, self.protocol
        n = min(info["lap_count"], protocol.laps)
        walls = book.wall[:n]
        valid = [bool(v) and not (protocol.wall_invalidates and w > 0.0)
                 for v, w in zip(info["lap_valid"][:n], walls)]
        trace = {k: np.asarray(v) for k, v in self.trace.items()} if self.trace is not None else None
        return FlyingLapResult(lap_times=[float(x) for x in info["lap_times"][:n]], valid=valid,
                               sector_times=[[float(x) for x in s] for s in info["sector_times"][:n]],
                               off_course_s=[float(x) for x in book.off[:n]], wall_s=[float(x) for x in walls],
                               completed=self.completed, elapsed_s=self.t, trace=trace,
                               off_course_at=book.off_at[:n], wall_at=book.wall_at[:n], stop=self._stop(n))


def run_flying_laps(env, driver, protocol: FlyingLapProtocol | None = None, record: bool = False,
                    on_step: Callable[[dict, dict], None] | None = None) -> FlyingLapResult:
    """Drive `protocol.laps` flying laps with `driver` in `env` (a `RacingEnv`) and time them.

    driver: `driver(obs, info) -> action` (or `policy(obs) -> action`); when it has a `reset(obs,
    info)` method it is called after the env's reset. record: keep a per-step trace (time, s,
    lateral offset, speed, x, y, lap count, tyres beyond the curbs). on_step(obs, info): called after the reset and every step (for
    video). The env's episode must be long enough (see `flying_lap_config`).
    """
    protocol = protocol or FlyingLapProtocol()
    length = env.core.track.length
    obs, info = env.reset(options=protocol.reset_options(length))
    if hasattr(driver, "reset"):
        driver.reset(obs, info)
    drive = as_driver(driver)
    timer = FlyingLapTimer(protocol, length, info, record=record)
    if on_step:
        on_step(obs, info)
    while True:
        obs, _, term, trunc, info = env.step(np.asarray(drive(obs, info), dtype=np.float64))
        done = timer.update(info, term, trunc)
        if on_step:
            on_step(obs, info)
        if done:
            return timer.result()
