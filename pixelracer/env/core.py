"""`RaceCore`: N cars of one task in one batched world, shared by the single and the vector env.

It turns actions into simulator controls, steps the world, renders, builds observations, computes
the reward components and keeps each car's episode bookkeeping. Each car has its own random
generator, so car i of a vector env seeded with `seed` behaves exactly like a single env seeded
with `seed + i`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..sim import World
from ..sim import state as S
from ..sim.car import P_A, P_B, P_LEN, P_TF, P_TR, P_WID
from .config import EnvConfig
from .observation import COURSE_POINTS, build_proprio, course_points
from .reward import RewardConfig, priced_tyre_count, reward_components, total_reward, wall_time_with_margin

STEER_STEP_RAD = math.radians(3.0)  # a[0] = +-1 changes the steering angle by +-3 degrees a step
FRAMES = 6


ACTION_MEANING = ("delta steering (in units of 3 degrees a step, + left) and throttle/brake (throttle if > 0, "
                  "brake if < 0), each in [-1, 1] (values outside are clipped)")


def _describe(value) -> str:
    """A short description of what was passed as an action, for error messages."""
    if isinstance(value, np.ndarray):
        return f"an array of shape {value.shape} and dtype {value.dtype}"
    text = repr(value)
    text = text if len(text) <= 60 else text[:57] + "..."
    shape = ""
    if isinstance(value, (list, tuple)):
        try:
            shape = f", shape {np.shape(value)}"
        except ValueError:  # ragged nesting
            pass
    return f"{text} (a {type(value).__name__}{shape})"


def as_actions(actions, shape: tuple[int, ...]) -> np.ndarray:
    """`actions` as a float64 array of `shape` ((2,) for one car, (n, 2) for n cars), clipped to [-1, 1].

    Anything else (not numbers, another shape, NaN or infinity) is a ValueError that says what an
    action is: a float array of shape (2,) per car, delta steering and throttle/brake in [-1, 1].
    """
    if shape == (2,):
        want = f"an action must be a float array of shape (2,): {ACTION_MEANING}"
    else:
        cars = f"{shape[0]} car{'s' if shape[0] != 1 else ''}"
        want = f"the actions of {cars} must be a float array of shape {shape}, one action per car: {ACTION_MEANING}"
    try:
        a = np.asarray(actions, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{want}; got {_describe(actions)}") from None
    if a.shape != shape:
        raise ValueError(f"{want}; got {_describe(actions)}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{want}; got NaN or infinite values in {_describe(actions)}")
    return np.clip(a, -1.0, 1.0)


# a line's braking zone (`LineStarts.braking_zones`, EnvConfig.line_start_braking_share): its speed
# falls by more than this within the next BRAKING_AHEAD_M (m/s, m)
BRAKING_DROP_MPS = 2.0
BRAKING_AHEAD_M = 100.0


@dataclass(frozen=True)
class LineStarts:
    """A line to start cars on (`EnvConfig.line_start_share`): at centre-line stations `s` (m,
    increasing, within one lap), the line's lateral offset (m, + left), its speed (m/s) and its
    heading relative to the centre line (rad). The trainer gives the reference lap's
    (`pixelracer.train.starts.reference_line_starts`); any line with a speed profile will do."""

    s: np.ndarray
    offset: np.ndarray
    speed: np.ndarray
    heading_offset: np.ndarray

    def __post_init__(self):
        arrays = [np.asarray(getattr(self, k), dtype=np.float64) for k in ("s", "offset", "speed", "heading_offset")]
        if len({a.shape for a in arrays}) != 1 or arrays[0].ndim != 1 or len(arrays[0]) < 2:
            raise ValueError("LineStarts: s, offset, speed and heading_offset must be 1-D arrays of one length >= 2")
        if not all(np.all(np.isfinite(a)) for a in arrays):
            raise ValueError("LineStarts: every value must be finite")
        if np.any(np.diff(arrays[0]) <= 0):
            raise ValueError("LineStarts: stations s must increase")
        if np.any(arrays[2] < 0):
            raise ValueError("LineStarts: speeds must be >= 0")
        for k, a in zip(("s", "offset", "speed", "heading_offset"), arrays):
            object.__setattr__(self, k, a)

    def braking_zones(self, drop_mps: float = BRAKING_DROP_MPS, ahead_m: float = BRAKING_AHEAD_M) -> np.ndarray:
        """Indices of the stations in a braking zone: the line's speed falls by more than `drop_mps`
        within the next `ahead_m` (so a zone begins before its braking point, on the approach)."""
        ahead = np.searchsorted(self.s, self.s + ahead_m, side="right")     # the window ends at the last station
        lowest = np.array([self.speed[i:j].min() for i, j in enumerate(ahead)])
        return np.flatnonzero(lowest < self.speed - drop_mps)

    def at(self, s: float) -> tuple[float, float, float]:
        """(offset, speed, heading_offset) at station s (linear interpolation; s within the stations' span)."""
        return tuple(float(np.interp(s, self.s, a)) for a in (self.offset, self.speed, self.heading_offset))


class RaceCore:
    def __init__(self, cfg: EnvConfig, num_cars: int):
        self.cfg = cfg
        names = cfg.resolved()
        self.names = names
        self.n = int(num_cars)
        self.world = World(names["track"], names["car"], names["tyre"], num_cars=self.n)
        self.track = self.world.track
        self.renderer = None
        if cfg.image:
            from ..render import Renderer
            self.renderer = Renderer(self.track, condition=names["condition"], size=cfg.image_size,
                                     mirror=cfg.mirror)
        self.rngs = [np.random.default_rng() for _ in range(self.n)]
        self.steps = np.zeros(self.n, dtype=np.int64)
        self.max_steps = np.full(self.n, cfg.max_steps, dtype=np.int64)   # per car: line starts run shorter
        self.line_starts: LineStarts | None = None
        self.braking_stations = np.zeros(0, dtype=np.int64)
        self.steer_hist = np.zeros((self.n, 3))
        self.prev = {"progress": np.zeros(self.n), "off": np.zeros(self.n), "wall": np.zeros(self.n),
                     "z": np.zeros(self.n)}
        self.vz = np.zeros(self.n)
        self.stuck_time = np.zeros(self.n)
        self.pending = np.zeros((self.n, 2))   # realtime mode: the action still in effect
        self.pixel_mask: np.ndarray | None = None

    # ---- resets ----
    def seed(self, i: int, seed: int | None) -> None:
        self.rngs[i] = np.random.default_rng(seed)

    def set_reward(self, reward: RewardConfig) -> None:
        """Use these reward weights from the next step on (a training schedule's later weights)."""
        if not isinstance(reward, RewardConfig):
            raise TypeError(f"set_reward takes a RewardConfig, got {type(reward).__name__}")
        self.cfg = self.cfg.replace(reward=reward)

    def set_line_starts(self, starts: LineStarts | None) -> None:
        """The line that `EnvConfig.line_start_share` of the random resets start on (None: none)."""
        if starts is not None and not isinstance(starts, LineStarts):
            raise TypeError(f"set_line_starts takes a LineStarts or None, got {type(starts).__name__}")
        self.line_starts = starts
        self.braking_stations = starts.braking_zones() if starts is not None else np.zeros(0, dtype=np.int64)

    def _line_start(self, rng: np.random.Generator) -> tuple[float, float, float, float]:
        """(s, offset, speed, heading_offset) of a random start on the line, at U(speed_min, 1) of its speed."""
        cfg, ls = self.cfg, self.line_starts
        if ls is None:
            raise ValueError(f"line_start_share is {cfg.line_start_share} but no line was given to start on: call "
                             "set_line_starts(LineStarts(...)) on the env first (the trainer passes the reference "
                             "lap's, pixelracer.train.starts.reference_line_starts)")
        s = self._line_start_station(rng)
        offset, speed, dpsi = ls.at(s)
        speed *= rng.uniform(cfg.line_start_speed_min, 1.0)
        wl, wr = (float(a[0]) for a in self.track.width(np.array([s])))
        offset = float(np.clip(offset + rng.uniform(-0.5, 0.5), -wr + 1.0, wl - 1.0))
        return s, offset, speed, dpsi

    def _line_start_station(self, rng: np.random.Generator) -> float:
        """A station for a line start: with `line_start_braking_share`, that share in the line's braking
        zones (uniform over their stations' intervals), the rest uniform along the line."""
        ls, share = self.line_starts, self.cfg.line_start_braking_share
        if share > 0 and len(self.braking_stations) and rng.random() < share:
            i = int(self.braking_stations[rng.integers(len(self.braking_stations))])
            return float(rng.uniform(ls.s[i], ls.s[min(i + 1, len(ls.s) - 1)]))
        return float(rng.uniform(ls.s[0], ls.s[-1]))

    def reset_car(self, i: int, options: dict | None = None) -> None:
        """Place car i: the paper's random start (or, with `line_start_share`, at times a start on the
        line of `set_line_starts` at its speed, for a `line_start_seconds` episode), or a deterministic
        one from options.

        options: {"s": m, "offset": m (+ left), "speed": m/s, "heading_offset": rad}; missing keys
        take s=0, offset=0, speed=0, heading_offset=0 when any key is given.
        """
        cfg, rng, track = self.cfg, self.rngs[i], self.track
        if options:
            allowed = {"s", "offset", "speed", "heading_offset"}
            unknown = set(options) - allowed
            if unknown:
                raise ValueError(f"reset options: unknown keys {sorted(unknown)}; allowed: {sorted(allowed)}")
            vals = {k: float(options.get(k, 0.0)) for k in allowed}
            bad = [k for k, v in vals.items() if not math.isfinite(v)]
            if bad:
                raise ValueError(f"reset options: {bad} must be finite numbers")
            s, n, v, dpsi = vals["s"], vals["offset"], vals["speed"], vals["heading_offset"]
            self.max_steps[i] = cfg.max_steps
        elif cfg.line_start_share > 0 and rng.random() < cfg.line_start_share:
            s, n, v, dpsi = self._line_start(rng)
            self.max_steps[i] = min(cfg.max_steps, int(round(cfg.line_start_seconds * 10)))
        else:
            self.max_steps[i] = cfg.max_steps
            s = rng.uniform(0.0, track.length)
            wl, wr = (float(a[0]) for a in track.width(np.array([s])))
            margin = cfg.reset_width_margin * (wl + wr)
            n = rng.uniform(-wr - margin, wl + margin)
            v = rng.uniform(0.0, cfg.max_launch_speed_kmh / 3.6)
            here = track.to_world(np.array([s]), np.array([n]))[0]
            ahead = track.sample(np.array([s + cfg.reset_heading_lookahead_m]))[0]
            yaw = math.atan2(ahead[1] - here[1], ahead[0] - here[0])
            dpsi = float(np.angle(np.exp(1j * (yaw - track.heading(np.array([s]))[0]))))
        self.world.reset(cars=[i], s=s, n=n, speed=v, heading_offset=dpsi)
        st = self.world.state[i]
        self.steps[i] = 0
        self.steer_hist[i] = st[S.ST_STEER]
        self.prev["progress"][i] = st[S.ST_PROGRESS]
        self.prev["off"][i] = st[S.ST_OFF_TIME]
        self.prev["wall"][i] = st[S.ST_WALL_TIME]
        self.prev["z"][i] = st[S.ST_Z]
        self.vz[i] = 0.0
        self.stuck_time[i] = 0.0
        self.pending[i] = 0.0

    # ---- stepping ----
    @staticmethod
    def check_actions(actions: np.ndarray, n: int) -> np.ndarray:
        """Validate (n, 2) actions (not numbers, wrong shape or NaN: ValueError) and clip them to [-1, 1]."""
        return as_actions(actions, (n, 2))

    def _controls(self, a: np.ndarray, steer_from: np.ndarray):
        lock = self.world.car.lock_rad
        target = np.clip(steer_from + a[:, 0] * STEER_STEP_RAD, -lock, lock)
        return target, np.maximum(a[:, 1], 0.0), np.maximum(-a[:, 1], 0.0)

    def step(self, actions: np.ndarray):
        """Advance all cars one 10 Hz step; returns (reward, components, terminated, truncated)."""
        a = self.check_actions(actions, self.n)
        st = self.world.state
        steer_now = st[:, S.ST_STEER].copy()
        if self.cfg.timing == "sync":
            self.world.step(*self._controls(a, steer_now), frames=FRAMES)
        else:
            self._step_with_latency(a, steer_now)
        self.steps += 1
        self.steer_hist[:, 1:] = self.steer_hist[:, :2].copy()
        self.steer_hist[:, 0] = st[:, S.ST_STEER]
        speed = self.world.speed
        progress, off, wall = st[:, S.ST_PROGRESS].copy(), st[:, S.ST_OFF_TIME].copy(), st[:, S.ST_WALL_TIME].copy()
        wall_delta = wall - self.prev["wall"]
        if self.cfg.reward.wall_margin_m > 0.0:
            wall_delta = wall_time_with_margin(wall_delta, self.wall_clearance() < self.cfg.reward.wall_margin_m,
                                               FRAMES / 60.0)
        tyres_priced = st[:, S.ST_TYRES_OFF]
        if self.cfg.reward.edge_margin_m > 0.0:
            tyres_priced = priced_tyre_count(tyres_priced, self.tyres_near_edge(self.cfg.reward.edge_margin_m),
                                             self.cfg.reward.edge_price)
        comps = reward_components(progress - self.prev["progress"], off - self.prev["off"], wall_delta,
                                  speed, self.steer_hist[:, 0], self.steer_hist[:, 1], self.steer_hist[:, 2],
                                  self.cfg.reward, tyres_off=tyres_priced, step_s=FRAMES / 60.0)
        self.vz = (st[:, S.ST_Z] - self.prev["z"]) / (FRAMES / 60.0)
        self.prev["progress"], self.prev["off"], self.prev["wall"] = progress, off, wall
        self.prev["z"] = st[:, S.ST_Z].copy()
        reward = total_reward(comps, self.cfg.reward)
        truncated = self.steps >= self.max_steps
        terminated = np.zeros(self.n, dtype=bool)
        if self.cfg.early_termination:
            terminated = self._stuck_or_wrong_way(speed, comps["progress"])
        return reward, comps, terminated, truncated & ~terminated

    def wall_clearance(self) -> np.ndarray:
        """Per car, the smallest distance (m) from its body's corners to a wall (negative: in it)."""
        st = self.world.state
        s = st[:, S.ST_S]
        dpsi = st[:, S.ST_YAW] - self.track.heading(s)
        p = self.world.car.params
        return self.track.body_wall_clearance(s, st[:, S.ST_N], dpsi, float(p[P_LEN]), float(p[P_WID]))

    def tyre_edge_clearance(self) -> np.ndarray:
        """Per car and tyre (cars, 4: front left, front right, rear left, rear right), the distance (m)
        from the tyre to the outer edge of the curb on its side (negative: off the track)."""
        st = self.world.state
        s = st[:, S.ST_S]
        p = self.world.car.params
        a, b, tf, tr = (float(p[k]) for k in (P_A, P_B, P_TF, P_TR))
        return self.track.tyre_edge_clearance(s, st[:, S.ST_N], st[:, S.ST_YAW] - self.track.heading(s),
                                              (a, a, -b, -b), (0.5 * tf, -0.5 * tf, 0.5 * tr, -0.5 * tr))

    def tyres_near_edge(self, margin_m: float) -> np.ndarray:
        """Per car, the tyres (0-4) closer than `margin_m` to the outer edge of the curbs or beyond it."""
        return np.count_nonzero(self.tyre_edge_clearance() < margin_m, axis=1).astype(np.float64)

    def _step_with_latency(self, a: np.ndarray, steer_now: np.ndarray) -> None:
        """Realtime mode: the previous action keeps acting for a sampled delay, then the new one.

        The previous action's steering had already reached its target, so during the delay the
        wheel angle holds and the previous pedals act; the new steering change then happens over
        the frames left in the step.
        """
        lo, hi = self.cfg.latency_frames
        delay = np.array([rng.integers(lo, hi + 1) for rng in self.rngs])
        _, old_thr, old_brk = self._controls(self.pending, steer_now)
        for d in np.unique(delay):
            cars = np.nonzero(delay == d)[0]
            if d > 0:
                self.world.step(steer_now[cars], old_thr[cars], old_brk[cars], frames=int(d), cars=cars)
            if d < FRAMES:
                steer_mid = self.world.state[cars, S.ST_STEER]
                target, thr, brk = self._controls(a[cars], steer_mid)
                self.world.step(target, thr, brk, frames=FRAMES - int(d), cars=cars)
        self.pending = a

    def _stuck_or_wrong_way(self, speed: np.ndarray, progress: np.ndarray) -> np.ndarray:
        slow = (speed < 1.0) | (progress < 0.0)
        self.stuck_time = np.where(slow, self.stuck_time + FRAMES / 60.0, 0.0)
        return self.stuck_time >= self.cfg.stuck_seconds - 1e-9

    # ---- observations ----
    def observe(self) -> dict[str, np.ndarray]:
        """The batch of observations (dict of arrays with the car index first)."""
        cfg, st = self.cfg, self.world.state
        obs = {}
        if self.renderer is not None:
            obs["image"] = self._image()
        proprio = build_proprio(st, self.vz, self.steer_hist, cfg.include_velocity, cfg.include_acceleration)
        if cfg.proprio_noise_pct > 0:
            noise = np.stack([rng.normal(0.0, cfg.proprio_noise_pct / 100.0, proprio.shape[1]) for rng in self.rngs])
            proprio = (proprio * (1.0 + noise)).astype(np.float32)
        obs["proprio"] = proprio
        course = np.empty((self.n, 3 * COURSE_POINTS * 3), dtype=np.float32)
        course_points(st, self.track.geom, self.track.ds, self.track.length, cfg.course_horizon_s,
                      cfg.course_min_speed, course)
        obs["course"] = course
        return obs

    def _image(self) -> np.ndarray:
        cfg = self.cfg
        img = self.renderer.render(*self.world.pose())
        if cfg.pixel_dropout_pct > 0:
            h, w = img.shape[1:3]
            for i, rng in enumerate(self.rngs):
                drop = rng.random((h, w)) < cfg.pixel_dropout_pct / 100.0
                img[i][drop] = 0
        if self.pixel_mask is not None:
            img[:, self.pixel_mask] = 0
        if cfg.grayscale:
            gray = img.astype(np.float32) @ np.array([0.299, 0.587, 0.114], dtype=np.float32)
            img = np.clip(gray + 0.5, 0, 255).astype(np.uint8)[..., None]
        return img

    def set_pixel_mask(self, mask: np.ndarray | None) -> None:
        """Black out these pixels (bool (H, W)) in every following image; None removes the mask."""
        if mask is None:
            self.pixel_mask = None
            return
        mask = np.asarray(mask, dtype=bool)
        want = (self.cfg.image_size, self.cfg.image_size)
        if mask.shape != want:
            raise ValueError(f"pixel mask must have shape {want}, got {mask.shape}")
        self.pixel_mask = mask

    # ---- info ----
    def info(self, i: int, comps: dict[str, np.ndarray] | None = None) -> dict:
        """Everything about car i a user plots or logs (see docs/env.md)."""
        st = self.world.state[i]
        laps = self.world.laps[i]
        out = {
            "step": int(self.steps[i]), "time_s": float(self.steps[i] * FRAMES / 60.0),
            "lap_count": len(laps), "lap_times": [lap.time for lap in laps],
            "sector_times": [list(lap.sectors) for lap in laps], "lap_valid": [lap.valid for lap in laps],
            "current_lap_valid": bool(st[S.ST_LAP_VALID] > 0.5),
            "current_lap_time": float(st[S.ST_TIME] - st[S.ST_LAP_START]) if st[S.ST_TIMING] > 0.5 else None,
            "progress": float(st[S.ST_PROGRESS]), "s": float(st[S.ST_S]), "lateral_offset": float(st[S.ST_N]),
            "speed": float(math.hypot(st[S.ST_VX], st[S.ST_VY])),
            "position": [float(st[S.ST_X]), float(st[S.ST_Y]), float(st[S.ST_Z])], "heading": float(st[S.ST_YAW]),
            "off_course_time": float(st[S.ST_OFF_TIME]), "wall_time": float(st[S.ST_WALL_TIME]),
            "tyres_off": int(st[S.ST_TYRES_OFF]), "gear": int(st[S.ST_GEAR]) + 1,
        }
        if comps is not None:
            out["reward_components"] = {k: float(v[i]) for k, v in comps.items()}
        return out
