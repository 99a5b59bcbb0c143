"""Batched flying laps: K cars of one driver at once in a `RacingVectorEnv` (one batched world).

`pixelracer eval` asks for many laps of a policy (the paper: 100 a policy); driven one after the
other they take 100 sequential runs. Here K cars drive together, the policy acting on the batch
of their observations, and each car runs the flying-lap protocol of `pixelracer.env.flying_lap`
with its own `FlyingLapTimer` (the class `run_flying_laps` uses): an out-lap from its start to
the line, then its share of the laps back to back; a lap with time off the course (3 or more
tyres beyond the limits) or in wall contact is invalid; a lap over the time limit, or the end of
the car's episode, ends that car's run. Cars never touch (the simulator's cars are independent).

What differs between the cars (all deterministic for a seed):

- car 0 starts exactly at the protocol's start, so that K = 1 is the sequential protocol
  (`pixelracer.train.evaluate.flying_laps`) lap for lap;
- car i > 0 starts up to 50 m further before the line (never more than 90 % of a lap), up to
  0.5 m to either side of the protocol's lateral offset (kept 1.5 m inside the track limits, or
  no wider than the protocol's own start) and at 95-105 % of its speed, with the protocol's
  heading offset, drawn from `numpy.random.default_rng((seed, i))`. The spread is small on
  purpose: the protocol's start is on a straight, and a start much further back could put a car
  into a corner at the run-up speed (an out-lap harder than the protocol's);
- car i's random generator (sensor noise, pixel dropout, realtime latency, where the env config
  has them) is seeded with seed + i (`RacingVectorEnv.reset(seed=seed)`).

A deterministic policy on a deterministic simulator drives nearly the same lap from the same
state; the different starts give each car its own state at the line, so the laps sample the
policy's lap-time spread instead of repeating one lap. Laps are shared out as evenly as possible
(car i drives laps // K laps, the first laps % K cars one more); no more cars than laps are used.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from ..env import EnvConfig, RacingVectorEnv
from ..env.flying_lap import (Driver, FlyingLapProtocol, FlyingLapResult, FlyingLapTimer, FlyingStart, as_driver,
                              flying_lap_config)
from ..sim import load_track
from ..train.evaluate import PROTOCOL, eval_protocol, result_dict, summarise

BatchDriver = Callable[[dict, list], np.ndarray]
"""driver(obs, infos) -> (K, 2) actions: obs a dict of (K, ...) arrays, infos one info dict a car."""

RUN_UP_SPREAD_M = 50.0   # small: every car starts where the protocol's start was chosen (on a straight)
OFFSET_SPREAD_M = 0.5
SPEED_SPREAD = 0.05
EDGE_MARGIN_M = 1.5


class PolicyDriver:
    """A policy (anything with `act(obs_batch, deterministic) -> (K, 2)`, e.g. `pixelracer.agent.Policy`)
    as a batch driver."""

    def __init__(self, policy: Any, deterministic: bool = True):
        self.policy, self.deterministic = policy, deterministic

    def __call__(self, obs: dict, infos: list) -> np.ndarray:
        return np.asarray(self.policy.act(obs, self.deterministic), dtype=np.float64)


class PerCarDrivers:
    """K single-car drivers (`driver(obs, info)` or `policy(obs)`, e.g. one `BuiltinDriver` a car) as
    one batch driver; each driver's `reset(obs, info)`, if it has one, is called after the reset."""

    def __init__(self, drivers: Sequence[Any]):
        self.raw = list(drivers)
        self.drivers: list[Driver] = [as_driver(d) for d in self.raw]

    def reset(self, obs: dict, infos: list) -> None:
        for i, d in enumerate(self.raw):
            if hasattr(d, "reset"):
                d.reset(_car_obs(obs, i), infos[i])

    def __call__(self, obs: dict, infos: list) -> np.ndarray:
        return np.stack([np.asarray(d(_car_obs(obs, i), infos[i]), dtype=np.float64)
                         for i, d in enumerate(self.drivers)])


def _car_obs(obs: dict, i: int) -> dict:
    return {k: v[i] for k, v in obs.items()}


def as_batch_driver(driver: Any, cars: int) -> Any:
    """A policy (has `act`), a `PerCarDrivers`/batch callable, or a list of K single-car drivers."""
    if isinstance(driver, (list, tuple)):
        if len(driver) != cars:
            raise ValueError(f"{len(driver)} drivers for {cars} cars: give one driver a car")
        return PerCarDrivers(driver)
    if hasattr(driver, "act"):
        return PolicyDriver(driver)
    if not callable(driver):
        raise ValueError(f"a driver must be a policy (with act), a batch callable or a list of drivers, "
                         f"got {type(driver).__name__}")
    return driver


def laps_per_car(laps: int, cars: int) -> list[int]:
    """`laps` shared out over min(cars, laps) cars as evenly as possible (the first cars one more)."""
    if int(laps) < 1 or int(cars) < 1:
        raise ValueError(f"laps and cars must be >= 1, got laps={laps}, cars={cars}")
    k = min(int(cars), int(laps))
    return [laps // k + (1 if i < laps % k else 0) for i in range(k)]


def car_starts(start: FlyingStart, cars: int, track, seed: int = 0) -> list[FlyingStart]:
    """The start of each car: car 0 the protocol's own, the others varied (see the module docstring)."""
    starts = [start]
    for i in range(1, cars):
        rng = np.random.default_rng((int(seed) & 0xFFFFFFFF, i))
        room = max(0.0, 0.9 * track.length - start.run_up_m)
        run_up = start.run_up_m + rng.uniform(0.0, min(RUN_UP_SPREAD_M, room))
        s = (track.length - run_up) % track.length
        wl, wr = (float(a[0]) for a in track.width(np.array([s])))
        lo, hi = -wr + EDGE_MARGIN_M, wl - EDGE_MARGIN_M
        lo, hi = min(lo, start.offset), max(hi, start.offset)  # never push a start that is already wide
        offset = float(np.clip(start.offset + rng.uniform(-OFFSET_SPREAD_M, OFFSET_SPREAD_M), lo, hi))
        speed = start.speed * rng.uniform(1.0 - SPEED_SPREAD, 1.0 + SPEED_SPREAD)
        starts.append(dataclasses.replace(start, run_up_m=float(run_up), offset=offset, speed=float(speed)))
    return starts


@dataclass
class BatchedLaps:
    """The laps of K cars: each car's protocol result, start, seed, progress (m) and return."""

    results: list[FlyingLapResult]
    starts: list[FlyingStart]
    seeds: list[int]
    progress_m: list[float]
    returns: list[float]
    laps_requested: list[int]
    wall_s: float
    trajectories: list[list[dict]] | None = None
    protocol: str = PROTOCOL

    def car_result(self, i: int) -> dict:
        """Car i's result as an evaluation dict (`pixelracer.train.evaluate.flying_laps`'s format)."""
        return result_dict(self.results[i], self.progress_m[i], self.returns[i])

    def summary(self) -> dict:
        """The pooled laps in the evaluations' format (car 0's laps first), with per-car details.

        `lap_car` names the car of each lap; `stop_reason` is 'laps done' when every car drove
        its laps, else the first car's that did not, whose `stop` (with its `car`) is given;
        `progress_m` and `return` are the cars' means."""
        cars = [self.car_result(i) for i in range(len(self.results))]
        pooled: dict[str, Any] = {k: [x for c in cars for x in c[k]] for k in
                                  ("lap_times", "valid", "sector_times", "off_course_s", "wall_s", "off_course_at",
                                   "wall_at")}
        pooled["lap_car"] = [i for i, c in enumerate(cars) for _ in c["lap_times"]]
        early = [i for i, c in enumerate(cars) if c["stop_reason"] != "laps done"]
        pooled["stop_reason"] = cars[early[0]]["stop_reason"] if early else "laps done"
        pooled["stop"] = {**cars[early[0]]["stop"], "car": early[0]} if early else {"reason": "laps done"}
        pooled["progress_m"] = float(np.mean([c["progress_m"] for c in cars]))
        pooled["return"] = float(np.mean([c["return"] for c in cars]))
        pooled["sim_seconds"] = float(max(c["sim_seconds"] for c in cars))
        pooled["protocol"] = self.protocol
        pooled["eval_wall_s"] = round(self.wall_s, 3)
        pooled["cars"] = [{"car": i, "seed": self.seeds[i], "start": dataclasses.asdict(self.starts[i]),
                           "laps_requested": self.laps_requested[i], "laps_completed": c["laps_completed"],
                           "valid_laps": c["valid_laps"], "best_valid_lap_s": c["best_valid_lap_s"],
                           "progress_m": c["progress_m"], "stop_reason": c["stop_reason"]}
                          for i, c in enumerate(cars)]
        return summarise(pooled)


def batched_flying_laps(env_cfg: EnvConfig, driver: Any, laps: int, cars: int, max_lap_s: float | None = 300.0,
                        seed: int = 0, protocol: FlyingLapProtocol | None = None,
                        trajectories: bool = False) -> BatchedLaps:
    """Drive `laps` flying laps in all with up to `cars` cars of `driver` at once (see the module docstring).

    driver: a policy (with `act(obs, deterministic)`: its deterministic actions), a batch callable
    `driver(obs, infos) -> (K, 2)`, or a list of K single-car drivers (`driver(obs, info)`).
    protocol: the start, wall rule and time limit (default: `pixelracer.train.evaluate.eval_protocol`,
    the evaluations' rolling start, with `max_lap_s`); its `laps` is replaced by each car's share.
    trajectories: also record each timed lap's trajectory (`LapTrajectoryRecorder`, for the lap store).
    """
    shares = laps_per_car(laps, cars)
    k = len(shares)
    base = protocol or eval_protocol(max(shares), max_lap_s)
    track = load_track(env_cfg.resolved()["track"])
    length = float(track.length)
    starts = car_starts(base.start, k, track, seed)
    protocols = [dataclasses.replace(base, laps=n, start=st) for n, st in zip(shares, starts)]
    longest = max(protocols, key=lambda p: p.time_budget(length))
    venv = RacingVectorEnv(k, flying_lap_config(env_cfg, longest, length))
    drive = as_batch_driver(driver, k)
    t0 = time.perf_counter()
    runs = _drive(venv, drive, protocols, length, seed, trajectories)
    return BatchedLaps(results=[r.timer.result() for r in runs], starts=starts, seeds=[seed + i for i in range(k)],
                       progress_m=[r.last_progress - r.first_progress for r in runs],
                       returns=[r.total_return for r in runs], laps_requested=shares,
                       wall_s=time.perf_counter() - t0,
                       trajectories=[r.recorder.laps for r in runs] if trajectories else None)


@dataclass
class _CarRun:
    """One car's bookkeeping while the batch drives."""

    timer: FlyingLapTimer
    first_progress: float
    last_progress: float
    total_return: float = 0.0
    recorder: Any = None


def _drive(venv: RacingVectorEnv, drive: Any, protocols: list[FlyingLapProtocol], length: float, seed: int,
           trajectories: bool) -> list[_CarRun]:
    """Step the batch until every car's timer says its run is over."""
    obs, infos = venv.reset(seed=seed, options=[p.reset_options(length) for p in protocols])
    car_infos = [_car_info(infos, i) for i in range(venv.num_envs)]
    if hasattr(drive, "reset"):
        drive.reset(obs, car_infos)
    runs = [_CarRun(FlyingLapTimer(p, length, info), float(info["progress"]), float(info["progress"]))
            for p, info in zip(protocols, car_infos)]
    if trajectories:
        from .recording import LapTrajectoryRecorder
        for i, (run, info) in enumerate(zip(runs, car_infos)):
            run.recorder = LapTrajectoryRecorder(venv, car=i)
            run.recorder.on_step(_car_obs(obs, i), info)
    while not all(r.timer.done for r in runs):
        obs, reward, term, trunc, infos = venv.step(drive(obs, car_infos))
        car_infos = [_car_info(infos, i) for i in range(venv.num_envs)]
        for i, run in enumerate(runs):
            if run.timer.done:
                continue
            info = _final_info(infos, i) or car_infos[i]
            run.total_return += float(reward[i])
            run.last_progress = float(info["progress"])
            run.timer.update(info, bool(term[i]), bool(trunc[i]))
            if run.recorder is not None:
                run.recorder.on_step(None, info)
    return runs


def _car_info(infos: dict, i: int) -> dict:
    """Car i's info dict out of the vector env's batched infos."""
    out = {}
    for key, value in infos.items():
        if key.startswith("_") or key in ("final_obs", "final_info"):
            continue
        out[key] = {c: v[i] for c, v in value.items()} if isinstance(value, dict) else value[i]
    return out


def _final_info(infos: dict, i: int) -> dict | None:
    """Car i's last info of an episode that ended this step (the vector env has already reset it)."""
    ended = infos.get("_final_info")
    return infos["final_info"][i] if ended is not None and ended[i] else None
