"""`World`: one track, one car model, N independent cars advanced together in numba kernels.

    >>> from pixelracer.sim import World
    >>> world = World("monza", "ferrari_330_p4", "racing_soft", num_cars=4)
    >>> world.reset(s=[0, 100, 200, 300], speed=30.0)
    >>> world.step(steer=[0.0] * 4, throttle=[1.0] * 4, brake=[0.0] * 4)   # 0.1 s: 6 frames at 60 Hz
    >>> world.speed            # m/s, one per car

The world is deterministic: the same placements and controls give the same trajectories.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import state as S
from .car import P_DOWN, P_FINAL, P_NGEARS, P_RF, P_RR, P_UP, Car, Tyre, load_car, load_tyre, surface_table
from .dynamics import FRAME_HZ, step_cars
from .track import Track, load_track
from .track_kernels import locate_global

DEFAULT_SUBSTEPS = 5
FRAMES_PER_STEP = 6   # a 10 Hz control step
MAX_FRAMES_PER_CALL = 60  # laps are collected between kernel calls; no lap is shorter than 1 s


@dataclass
class LapRecord:
    """A completed timed lap of one car."""

    time: float
    sectors: tuple[float, float, float]
    valid: bool


def _as_batch(name: str, value, n: int, lo: float | None = None, hi: float | None = None) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{name}: expected a scalar or shape ({n},) for {n} cars, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.argwhere(~np.isfinite(arr))[0, 0])
        raise ValueError(f"{name}: car {bad} got {arr[bad]!r}; values must be finite")
    if lo is not None or hi is not None:
        arr = np.clip(arr, lo, hi)
    return np.ascontiguousarray(arr)


class World:
    """A batch of cars on one track.

    Args:
        track, car, tyre: names of shipped data (see `pixelracer info`) or loaded objects.
        num_cars: batch size N.
        substeps: physics substeps per 60 Hz frame (5 = 300 Hz integration).
    """

    def __init__(self, track: str | Track, car: str | Car, tyre: str | Tyre, num_cars: int = 1,
                 substeps: int = DEFAULT_SUBSTEPS):
        if int(num_cars) < 1:
            raise ValueError(f"num_cars must be >= 1, got {num_cars}")
        if int(substeps) < 1:
            raise ValueError(f"substeps must be >= 1, got {substeps}")
        self.track = load_track(track) if isinstance(track, str) else track
        self.car = load_car(car) if isinstance(car, str) else car
        self.tyre = load_tyre(tyre) if isinstance(tyre, str) else tyre
        self.num_cars = int(num_cars)
        self.substeps = int(substeps)
        self._tyre_packed = self.tyre.pack()
        self._surf, self.surface_names = surface_table()
        self._sectors = np.asarray(self.track.sectors, dtype=np.float64)
        self.state = np.zeros((self.num_cars, S.NSTATE))
        self.laps: list[list[LapRecord]] = [[] for _ in range(self.num_cars)]
        self._laps_seen = np.zeros(self.num_cars, dtype=np.int64)
        self.reset()

    # ---- placement ----
    def reset(self, cars=None, s=0.0, n=0.0, speed=0.0, heading_offset=0.0) -> None:
        """Place cars (all, or the indices in `cars`) at track coordinates, rolling straight ahead.

        s: arc length (m); n: lateral offset (m, + left); speed (m/s) along the car's heading;
        heading_offset: yaw relative to the centre line's heading (rad). Timing, lap lists and the
        off-course and wall counters of these cars start afresh.
        """
        idx = np.arange(self.num_cars) if cars is None else np.atleast_1d(np.asarray(cars, dtype=np.int64))
        if idx.size and (idx.min() < 0 or idx.max() >= self.num_cars):
            raise ValueError(f"cars: indices must lie in [0, {self.num_cars}), got {idx.tolist()}")
        k = len(idx)
        s = np.mod(_as_batch("s", s, k), self.track.length)
        n = _as_batch("n", n, k)
        speed = _as_batch("speed", speed, k)
        heading_offset = _as_batch("heading_offset", heading_offset, k)
        pts = self.track.to_world(s, n)
        yaw = self.track.heading(s) + heading_offset
        cp = self.car.params
        for j, i in enumerate(idx):
            row = np.zeros(S.NSTATE)
            row[S.ST_X], row[S.ST_Y], row[S.ST_Z] = pts[j]
            row[S.ST_YAW] = yaw[j]
            row[S.ST_VX] = speed[j]
            row[S.ST_W_FL:S.ST_W_FR + 1] = speed[j] / cp[P_RF]
            row[S.ST_W_RL:S.ST_W_RR + 1] = speed[j] / cp[P_RR]
            row[S.ST_GEAR] = self._gear_for_speed(speed[j])
            row[S.ST_S], row[S.ST_N] = s[j], n[j]
            row[S.ST_LAP_VALID] = 1.0
            self.state[i] = row
            self.laps[i] = []
            self._laps_seen[i] = 0
        # settle elevation, pitch and roll without moving anyone
        self._refresh_pose(idx)

    def _gear_for_speed(self, speed: float) -> int:
        cp = self.car.params
        gears = self.car.gears
        for g in range(int(cp[P_NGEARS])):
            rpm = speed / cp[P_RR] * gears[g] * cp[P_FINAL] * 60 / (2 * math.pi)
            if rpm < 0.5 * (cp[P_UP] + cp[P_DOWN]) or g == int(cp[P_NGEARS]) - 1:
                return g
        return 0

    def _refresh_pose(self, idx) -> None:
        from .dynamics import _update_pose
        g, ds, length = self.track.geom, self.track.ds, self.track.length
        for i in idx:
            row = self.state[i]
            _update_pose(row, g, ds, length, 1.0 / FRAME_HZ)
            row[S.ST_PITCH_RATE] = row[S.ST_ROLL_RATE] = 0.0

    # ---- stepping ----
    def step(self, steer, throttle, brake, frames: int = FRAMES_PER_STEP, cars=None) -> None:
        """Advance the cars by `frames` 60 Hz frames (all cars, or only the indices in `cars`).

        steer: road-wheel steering angle (rad) to reach by the end of the step (linear in between),
        clipped to the car's lock; throttle and brake: in [0, 1] (clipped). Scalars broadcast; arrays
        have one value per stepped car. NaN or infinite inputs raise ValueError and change nothing.
        """
        idx = None if cars is None else np.atleast_1d(np.asarray(cars, dtype=np.int64))
        n = self.num_cars if idx is None else len(idx)
        steer = _as_batch("steer", steer, n)
        throttle = _as_batch("throttle", throttle, n, 0.0, 1.0)
        brake = _as_batch("brake", brake, n, 0.0, 1.0)
        frames = int(frames)
        if frames < 1:
            raise ValueError(f"frames must be >= 1, got {frames}")
        if idx is not None and idx.size and (idx.min() < 0 or idx.max() >= self.num_cars):
            raise ValueError(f"cars: indices must lie in [0, {self.num_cars}), got {idx.tolist()}")
        state = self.state if idx is None else np.ascontiguousarray(self.state[idx])
        t = self.track
        done = 0
        while done < frames:
            chunk = min(MAX_FRAMES_PER_CALL, frames - done)
            start = state[:, S.ST_STEER].copy()
            # each chunk ends on the straight line between the start angle and the target
            target = start + (steer - start) * (chunk / (frames - done)) if chunk < frames - done else steer
            step_cars(state, target, throttle, brake, chunk, self.substeps, self.car.params,
                      self.car.curve_rpm, self.car.curve_nm, self.car.gears, self._tyre_packed,
                      self._tyre_packed, t.geom, t.ds, t.length, self._surf, self._sectors)
            if idx is not None:
                self.state[idx] = state
            self._collect_laps()
            done += chunk

    def _collect_laps(self) -> None:
        counts = self.state[:, S.ST_LAPS].astype(np.int64)
        for i in np.nonzero(counts > self._laps_seen)[0]:
            row = self.state[i]
            self.laps[i].append(LapRecord(float(row[S.ST_LAST_LAP]),
                                          (float(row[S.ST_LAST_S1]), float(row[S.ST_LAST_S2]), float(row[S.ST_LAST_S3])),
                                          bool(row[S.ST_LAST_VALID] > 0.5)))
            self._laps_seen[i] = counts[i]

    # ---- read-outs ----
    def column(self, col: int) -> np.ndarray:
        return self.state[:, col].copy()

    @property
    def speed(self) -> np.ndarray:
        """Speed (m/s) of each car."""
        return np.hypot(self.state[:, S.ST_VX], self.state[:, S.ST_VY])

    @property
    def position(self) -> np.ndarray:
        """(N, 3) world positions of the cars' reference points (at ground level)."""
        return self.state[:, [S.ST_X, S.ST_Y, S.ST_Z]].copy()

    def pose(self) -> tuple[np.ndarray, ...]:
        """(x, y, z, yaw, pitch, roll) arrays, as the renderer takes them."""
        st = self.state
        return tuple(st[:, c].copy() for c in (S.ST_X, S.ST_Y, S.ST_Z, S.ST_YAW, S.ST_PITCH, S.ST_ROLL))

    @property
    def time(self) -> np.ndarray:
        return self.state[:, S.ST_TIME].copy()

    def lap_times(self, car: int = 0, valid_only: bool = False) -> list[float]:
        return [lap.time for lap in self.laps[car] if lap.valid or not valid_only]

    def car_info(self, i: int) -> dict:
        """A readable summary of car i's state and accounting."""
        st = self.state[i]
        return {
            "time_s": st[S.ST_TIME], "s_m": st[S.ST_S], "lateral_m": st[S.ST_N],
            "speed_mps": float(math.hypot(st[S.ST_VX], st[S.ST_VY])), "gear": int(st[S.ST_GEAR]) + 1,
            "rpm": st[S.ST_RPM], "progress_m": st[S.ST_PROGRESS], "lap_count": len(self.laps[i]),
            "lap_times_s": [lap.time for lap in self.laps[i]],
            "sector_times_s": [lap.sectors for lap in self.laps[i]],
            "lap_valid": [lap.valid for lap in self.laps[i]],
            "current_lap_s": st[S.ST_TIME] - st[S.ST_LAP_START] if st[S.ST_TIMING] > 0.5 else None,
            "current_lap_valid": bool(st[S.ST_LAP_VALID] > 0.5),
            "off_course_time_s": st[S.ST_OFF_TIME], "wall_time_s": st[S.ST_WALL_TIME],
            "tyres_off": int(st[S.ST_TYRES_OFF]), "in_wall": bool(st[S.ST_IN_WALL] > 0.5),
        }

    def relocate(self) -> None:
        """Recompute every car's track position by a global search (after editing positions by hand)."""
        t = self.track
        for i in range(self.num_cars):
            s, n, _ = locate_global(t.geom, t.ds, t.length, self.state[i, S.ST_X], self.state[i, S.ST_Y])
            self.state[i, S.ST_S], self.state[i, S.ST_N] = s, n
