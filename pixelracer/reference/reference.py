"""The optimal-lap reference of a car, tyre and track, and the built-in AI that drives it.

    >>> from pixelracer.reference import compute_reference, run_builtin_ai
    >>> ref = compute_reference("monza", "ferrari_330_p4", "racing_soft")
    >>> ref.lap_time                       # s: the reference lap (time trial, flying lap)
    >>> result = run_builtin_ai(ref, laps=4)
    >>> result.best_lap, result.lap_times, result.valid
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..env import EnvConfig, RacingEnv
from ..env.flying_lap import FlyingLapProtocol, FlyingLapResult, FlyingStart, flying_lap_config, run_flying_laps
from ..scenarios import get_scenario
from ..sim import Car, Track, Tyre, load_car, load_track, load_tyre
from .driver import BuiltinDriver, DriverConfig
from .racing_line import DEFAULT_MARGIN_M, DEFAULT_STEP_M, RacingLine, min_curvature_line
from .speed_profile import SpeedProfile, speed_profile

DEFAULT_RUN_UP_M = 300.0

# the built-in AI's tuning per scenario: its margin on the profile speed, and practice runs that
# widen the margin locally where it has incidents (pixelracer.reference.practice)
SCENARIO_DRIVERS: dict[str, DriverConfig] = {
    "monza": DriverConfig(speed_factor=0.98, practice_runs=12),
    "tokyo": DriverConfig(speed_factor=0.97, practice_runs=12),
    # the 4C on sport mediums turns under braking in fast corners (Blanchimont, Stavelot): the AI
    # brakes less while cornering and looks further ahead; practice slows it before those corners
    "spa": DriverConfig(speed_factor=0.99, trail_brake=0.5, preview_s=0.6, practice_runs=12),
}
_PRACTICE_CACHE: dict[tuple, object] = {}


@dataclass(frozen=True)
class Reference:
    """A car/tyre/track's racing line, speed profile and reference lap time."""

    track: Track
    car: Car
    tyre: Tyre
    line: RacingLine
    profile: SpeedProfile

    @property
    def lap_time(self) -> float:
        """The reference lap (s): the speed profile's flying lap along the racing line."""
        return self.profile.lap_time

    def u_at(self, s) -> np.ndarray:
        """Arc length along the racing line at centre-line stations s."""
        st = self.line.s
        return np.interp(np.mod(s, self.track.length), np.r_[st, self.track.length], np.r_[self.line.u, self.line.length])

    def flying_start(self, run_up_m: float = DEFAULT_RUN_UP_M) -> FlyingStart:
        """The protocol's start: run_up_m before the line, on the racing line, at the profile's speed."""
        s = (self.track.length - run_up_m) % self.track.length
        offset = float(self.line.offset_at(s))
        u = float(self.u_at(s))
        speed = float(self.profile.speed_at(u))
        dpsi = line_heading_offset(self, s, u)
        return FlyingStart(run_up_m=run_up_m, offset=offset, speed=speed, heading_offset=dpsi)

    def protocol(self, laps: int = 4, run_up_m: float = DEFAULT_RUN_UP_M, wall_invalidates: bool = True) -> FlyingLapProtocol:
        """The flying-lap protocol for this car and track (see `pixelracer.env.flying_lap`)."""
        return FlyingLapProtocol(laps=laps, start=self.flying_start(run_up_m), wall_invalidates=wall_invalidates)

    def summary(self) -> dict:
        return {"track": self.track.name, "car": self.car.name, "tyre": self.tyre.name,
                "track_length_m": round(self.track.length, 1), "line_length_m": round(self.line.length, 1),
                "reference_lap_s": round(self.lap_time, 3), "max_speed_kmh": round(float(self.profile.v.max()) * 3.6, 1),
                "min_speed_kmh": round(float(self.profile.v.min()) * 3.6, 1),
                "mean_speed_kmh": round(self.line.length / self.lap_time * 3.6, 1)}


def line_heading_offset(ref: Reference, s: float, u: float) -> float:
    """The racing line's heading at arc length u relative to the centre line's at station s (rad)."""
    h = _line_heading_at(ref.line, u)
    return float(np.angle(np.exp(1j * (h - float(ref.track.heading(np.array([s]))[0])))))


def _line_heading_at(line: RacingLine, u: float) -> float:
    k = int(np.clip(np.searchsorted(line.u, u % line.length, side="right") - 1, 0, len(line.u) - 1))
    d = line.xy[(k + 1) % len(line.xy)] - line.xy[k]
    return math.atan2(d[1], d[0])


def _resolve(track, car, tyre) -> tuple[Track, Car, Tyre]:
    return (load_track(track) if isinstance(track, str) else track, load_car(car) if isinstance(car, str) else car,
            load_tyre(tyre) if isinstance(tyre, str) else tyre)


def compute_reference(track: str | Track, car: str | Car, tyre: str | Tyre, margin: float = DEFAULT_MARGIN_M,
                      step_m: float = DEFAULT_STEP_M) -> Reference:
    """Racing line (minimum curvature, limits less half the car's width and `margin`) and speed profile."""
    track, car, tyre = _resolve(track, car, tyre)
    line = min_curvature_line(track, car_width=float(car.params[8]), margin=margin, step_m=step_m)
    return Reference(track=track, car=car, tyre=tyre, line=line, profile=speed_profile(line, car, tyre))


def scenario_reference(scenario: str, **overrides) -> Reference:
    """The reference of a named scenario; overrides: track=, car=, tyre= names."""
    sc = get_scenario(scenario)
    names = {k: overrides.get(k) or getattr(sc, k) for k in ("track", "car", "tyre")}
    return compute_reference(names["track"], names["car"], names["tyre"])


def builtin_driver(ref: Reference, config: DriverConfig | None = None, proprio: list[str] | None = None) -> BuiltinDriver:
    """The built-in AI for a reference (tuning `config`, default DriverConfig()).

    With `config.practice_runs` > 0 it first learns its local margins in practice runs (a few
    seconds; cached per reference and config for the process)."""
    config = config or DriverConfig()
    return BuiltinDriver(ref.line, ref.profile, ref.car, ref.tyre, config, proprio, practice_margins(ref, config))


def practice_margins(ref: Reference, config: DriverConfig) -> np.ndarray | None:
    """The local speed factors learnt in practice (None without practice runs); cached."""
    res = practice_result(ref, config)
    return None if res is None else res.local_factor


def practice_result(ref: Reference, config: DriverConfig):
    """The `PracticeResult` of config's practice runs on ref (None without practice runs); cached."""
    if config.practice_runs < 1:
        return None
    key = (_track_key(ref.track), ref.track.length, ref.car.name, ref.tyre.name, ref.lap_time, config)
    if key not in _PRACTICE_CACHE:
        from .practice import practise
        _PRACTICE_CACHE[key] = practise(ref, config)
    return _PRACTICE_CACHE[key]


def builtin_env(ref: Reference, protocol: FlyingLapProtocol, image: bool = False, condition: str = "day_clear",
                **env_fields) -> RacingEnv:
    """A `RacingEnv` on the reference's track, car and tyre, long enough for the protocol."""
    cfg = EnvConfig(scenario=None, track=ref.track, car=ref.car.name, tyre=ref.tyre.name,
                    condition=condition, image=image, **env_fields)
    return RacingEnv(flying_lap_config(cfg, protocol, ref.track.length))


def _track_key(track: Track) -> str | int:
    """A track's identity for caches: its origin (shipped name or absolute file path), else the object's id."""
    return track.origin or id(track)


def run_builtin_ai(ref: Reference, laps: int = 4, config: DriverConfig | None = None, record: bool = False,
                   run_up_m: float = DEFAULT_RUN_UP_M, env: RacingEnv | None = None) -> FlyingLapResult:
    """The built-in AI's flying laps on the reference's car and track (best of `laps`)."""
    protocol = ref.protocol(laps=laps, run_up_m=run_up_m)
    env = env or builtin_env(ref, protocol)
    driver = builtin_driver(ref, config, env.proprio_names)
    return run_flying_laps(env, driver, protocol, record=record)


def driver_config_for(scenario: str | None, speed_factor: float | None = None) -> DriverConfig:
    """The scenario's tuned DriverConfig (default DriverConfig()), optionally with another speed factor."""
    cfg = SCENARIO_DRIVERS.get(scenario or "", DriverConfig())
    return replace(cfg, speed_factor=speed_factor) if speed_factor is not None else cfg
