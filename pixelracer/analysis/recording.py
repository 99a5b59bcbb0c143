"""From a driven run to stored laps: who drove, the flying-lap result, and its trajectories.

One call stores the laps of an evaluation (what `pixelracer eval` needs):

    from pixelracer.analysis.recording import DriverInfo, record_flying_laps
    res = flying_laps(env_cfg, driver, laps)                       # pixelracer.train.evaluate
    task = {"scenario": env_cfg.scenario, **env_cfg.resolved()}    # scenario, track, car, tyre, condition
    lap_ids = record_flying_laps(db_path, res, DriverInfo.policy(checkpoint_path), task)

`records_from_flying_laps` makes the `LapRecord`s without storing them. Both take either a
`pixelracer.env.flying_lap.FlyingLapResult` or the dict of `pixelracer.train.evaluate.flying_laps`
(or `pixelracer eval --json`'s output). `LapTrajectoryRecorder` records each timed lap's path,
speed, steering and pedals during `run_flying_laps` (as its `on_step`), to store with the laps.
"""
from __future__ import annotations

import os
import uuid
from dataclasses import dataclass
from datetime import datetime
from typing import Any, Mapping, Sequence

import numpy as np

from .lapstore import DRIVER_KINDS, LapRecord, LapStore, file_sha256


@dataclass(frozen=True)
class DriverInfo:
    """Who drove: a kind (DRIVER_KINDS), a name and, for a policy, its checkpoint file and SHA-256."""

    kind: str
    name: str
    checkpoint_path: str | None = None
    checkpoint_sha256: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in DRIVER_KINDS:
            raise ValueError(f"driver kind must be one of {', '.join(DRIVER_KINDS)}, got {self.kind!r}")

    @classmethod
    def policy(cls, checkpoint_path: str | os.PathLike, name: str | None = None) -> "DriverInfo":
        """A trained policy: its checkpoint's path and hash (name: default the path as given)."""
        path = os.fspath(checkpoint_path)
        return cls("policy", name or path, checkpoint_path=os.path.abspath(path), checkpoint_sha256=file_sha256(path))

    @classmethod
    def builtin(cls, name: str = "built-in AI") -> "DriverInfo":
        """The built-in AI (`pixelracer.reference`'s tracking driver)."""
        return cls("builtin", name)

    @classmethod
    def reference(cls, name: str = "reference lap") -> "DriverInfo":
        """The physics-based reference lap."""
        return cls("reference", name)

    @classmethod
    def human(cls, name: str) -> "DriverInfo":
        """A person (`pixelracer drive --name`)."""
        return cls("human", name)


def records_from_flying_laps(result: Any, driver: DriverInfo, task: Mapping[str, Any], *,
                             trajectories: Sequence[Mapping[str, np.ndarray] | None] | None = None,
                             run_id: str | None = None, meta: Mapping[str, Any] | None = None,
                             recorded_at: str | datetime | None = None) -> list[LapRecord]:
    """One `LapRecord` per timed lap of a flying-lap result.

    result: a `FlyingLapResult`, or a dict with `lap_times` (or `lap_times_s`), `valid` and, when
    known, `sector_times`, `off_course_s` and `wall_s` (or `wall_contact_s`). task: `scenario`
    (optional), `track`, `car`, `tyre`, `condition` (what `EnvConfig.resolved()` gives; a missing
    one is the scenario's). trajectories: one per lap (None for a lap without), e.g.
    `LapTrajectoryRecorder.laps`. run_id groups the laps (default: a new random id).
    """
    times = _field(result, "lap_times", "lap_times_s")
    if times is None:
        raise ValueError("the result has no lap times (lap_times / lap_times_s)")
    valid = _field(result, "valid")
    if valid is None or len(valid) != len(times):
        raise ValueError(f"the result has {len(times)} lap times but validity for {len(valid or [])} laps")
    sectors = _field(result, "sector_times", "sector_times_s") or []
    off = _field(result, "off_course_s") or []
    wall = _field(result, "wall_s", "wall_contact_s") or []
    trajectories = list(trajectories or [])
    names = _resolved_task(task)
    run_id = run_id or uuid.uuid4().hex
    return [LapRecord(driver_kind=driver.kind, driver_name=driver.name, checkpoint_path=driver.checkpoint_path,
                      checkpoint_sha256=driver.checkpoint_sha256, **names, lap_number=i + 1,
                      lap_time_s=float(t), valid=bool(valid[i]), sector_times_s=_at(sectors, i, ()),
                      off_course_s=_at(off, i, None), wall_s=_at(wall, i, None), run_id=run_id,
                      recorded_at=recorded_at, meta=dict(meta or {}), trajectory=_at(trajectories, i, None))
            for i, t in enumerate(times)]


def record_flying_laps(db: str | os.PathLike | None, result: Any, driver: DriverInfo, task: Mapping[str, Any],
                       **kwargs: Any) -> list[int]:
    """Store the laps of a flying-lap result in the lap store at `db` (None: the default file), in
    one transaction; returns their ids. Arguments: those of `records_from_flying_laps`."""
    records = records_from_flying_laps(result, driver, task, **kwargs)
    with LapStore(db) as store:
        return store.add_laps(records)


class LapTrajectoryRecorder:
    """Records every timed lap's trajectory while `run_flying_laps` drives.

        recorder = LapTrajectoryRecorder(env)
        res = run_flying_laps(env, driver, protocol, on_step=recorder.on_step)
        records = records_from_flying_laps(res, driver_info, task, trajectories=recorder.laps)

    Columns: t (the lap's clock, s), s (m from the line), x, y (m), speed (m/s) from the env's info
    and, with `env` given, the car's road-wheel steering angle (rad), throttle and brake (0-1) from
    its simulator state. The out-lap is not recorded; `laps` holds the completed laps only.
    """

    def __init__(self, env: Any = None, car: int = 0):
        self.env = env
        self.car = car
        self.laps: list[dict[str, np.ndarray]] = []
        self._current: dict[str, list[float]] | None = None
        self._laps_seen: int | None = None

    def on_step(self, obs: Any, info: Mapping[str, Any]) -> None:
        """Call after the reset and after every step (the protocol's `on_step`)."""
        lap_count = int(info["lap_count"])
        if self._laps_seen is None:
            self._laps_seen = lap_count
        if lap_count > self._laps_seen:  # crossed the line: the lap in progress is complete
            if self._current is not None:
                self.laps.append({k: np.asarray(v, dtype=np.float32) for k, v in self._current.items()})
            self._current = None
            self._laps_seen = lap_count
        if info.get("current_lap_time") is None:  # the out-lap: not timed, not recorded
            return
        sample = self._sample(info)
        if self._current is None:
            self._current = {k: [] for k in sample}
        for k, v in sample.items():
            self._current[k].append(v)

    def _sample(self, info: Mapping[str, Any]) -> dict[str, float]:
        sample = {"t": float(info["current_lap_time"]), "s": float(info["s"]), "x": float(info["position"][0]),
                  "y": float(info["position"][1]), "speed": float(info["speed"])}
        sample.update(self._controls())
        return sample

    def _controls(self) -> dict[str, float]:
        """The car's steering angle and pedals from the simulator state (empty without an env)."""
        if self.env is None:
            return {}
        from ..sim import state as S
        st = self.env.core.world.state[self.car]
        return {"steering": float(st[S.ST_STEER]), "throttle": float(st[S.ST_THROTTLE]),
                "brake": float(st[S.ST_BRAKE])}


def _field(result: Any, *names: str) -> Any:
    """The first of `names` the result has, as an attribute (FlyingLapResult) or a key (dict)."""
    for name in names:
        value = result.get(name) if isinstance(result, Mapping) else getattr(result, name, None)
        if value is not None:
            return list(value)
    return None


def _at(values: Sequence[Any], i: int, default: Any) -> Any:
    """values[i], or `default` when the list is shorter (a protocol that did not report it)."""
    return values[i] if i < len(values) and values[i] is not None else default


def _resolved_task(task: Mapping[str, Any]) -> dict[str, Any]:
    """scenario, track, car, tyre, condition of a task, the missing ones taken from its scenario."""
    names = {k: task.get(k) for k in ("scenario", "track", "car", "tyre", "condition")}
    if names["scenario"] and not all(names[k] for k in ("track", "car", "tyre", "condition")):
        from ..scenarios import get_scenario
        base = get_scenario(names["scenario"])
        names.update({k: names[k] or getattr(base, k) for k in ("track", "car", "tyre", "condition")})
    missing = [k for k in ("track", "car", "tyre") if not names[k]]
    if missing:
        raise ValueError(f"the task names no {', '.join(missing)} (and no scenario to take them from)")
    return names
