"""A driving session, without any window: the env, the flying-lap timing, the laps stored, the HUD.

`DriveSession` drives one `RacingEnv` (no observation image: the window renders its own, larger
camera) at the env's 10 Hz with the env's action, so a person's laps are timed and judged by the
very code that times every other driver: the flying-lap protocol's `FlyingLapTimer`
(`pixelracer.env.flying_lap`), from the rolling start the policies' evaluations use (300 m before
the line at 30 m/s on the centre line; `pixelracer eval`, the training evaluations), laps back to
back. Each completed lap is stored in the lap store at once, with its trajectory
(`LapTrajectoryRecorder`), as driver kind `human` (or the built-in AI's, for the autopilot).

For a smoother picture than 10 Hz, `frames_per_view` splits each env step's 6 physics frames into
chunks (1, 2, 3 or 6 frames: 60, 30, 20 or 10 pictures a second) and calls `on_frame` after each:
the world is stepped in the same pieces `World.step` itself uses (the steering angle moves on the
same straight line), so the car drives as it would in one call and the timing does not change.

`DriveLoop` runs a session with an input source, a display (or none) and a `Pacer` (real time,
faster, or unthrottled for tests).
"""
from __future__ import annotations

import math
import time
import uuid
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ..env import EnvConfig, RacingEnv
from ..env.core import FRAMES
from ..env.flying_lap import FlyingLapProtocol, FlyingLapTimer, flying_lap_config
from ..sim import state as S
from .inputs import ActionMapper, CarView, Controls

FRAME_S = 1.0 / 60.0
FRAMES_PER_VIEW = {60: 1, 30: 2, 20: 3, 10: 6}
"""--fps: pictures a second -> physics frames between pictures."""
MESSAGE_S = 5.0
"""seconds of driving a HUD message stays"""
SESSION_LAPS = 10_000
"""laps a run may hold: a session drives until quit; a run ends early only by the lap time limit"""


@dataclass(frozen=True)
class DriveTask:
    """What is driven: a scenario (or None) and the track, car, tyre and condition."""

    scenario: str | None
    track: str
    car: str
    tyre: str
    condition: str

    @classmethod
    def resolve(cls, scenario: str | None, track: str | None = None, car: str | None = None,
                tyre: str | None = None, condition: str | None = None) -> "DriveTask":
        """A scenario with overrides, or (scenario None) a track, car and tyre (condition default day_clear).

        A scenario whose track, car, tyre or condition is overridden is no longer that scenario:
        its laps are stored without a scenario name (ranked with that combination's)."""
        if scenario:
            from ..scenarios import get_scenario
            sc = get_scenario(scenario)
            names = {k: v or getattr(sc, k) for k, v in
                     (("track", track), ("car", car), ("tyre", tyre), ("condition", condition))}
            same = all(names[k] == getattr(sc, k) for k in names)
            return cls(scenario if same else None, **names)
        missing = [k for k, v in (("track", track), ("car", car), ("tyre", tyre)) if not v]
        if missing:
            raise ValueError(f"without a scenario, give --track, --car and --tyre (missing: {', '.join(missing)})")
        return cls(None, track, car, tyre, condition or "day_clear")

    def env_config(self) -> EnvConfig:
        return EnvConfig(scenario=self.scenario, track=self.track, car=self.car, tyre=self.tyre,
                         condition=self.condition, image=False)

    def as_dict(self) -> dict[str, Any]:
        return {"scenario": self.scenario, "track": self.track, "car": self.car, "tyre": self.tyre,
                "condition": self.condition}

    @property
    def title(self) -> str:
        return f"{self.scenario or self.track}: {self.car}, {self.tyre}, {self.condition}"


@dataclass(frozen=True)
class LapSummary:
    """A completed lap as the session saw it."""

    number: int
    time_s: float
    valid: bool
    sectors_s: list[float]
    off_course_s: float
    wall_s: float
    best: bool
    """the fastest valid lap of the session so far (or of the stored laps of this driver)"""
    stored_id: int | None
    note: str = ""


@dataclass
class HudState:
    """What the HUD shows (plain numbers; None where there is nothing yet)."""

    speed_kmh: float
    gear: int
    lap: int
    lap_time_s: float | None
    sectors_s: list[float | None]
    best_sectors_s: list[float] | None
    last_lap_s: float | None
    last_valid: bool | None
    best_lap_s: float | None
    delta_s: float | None
    lap_valid: bool
    message: str
    paused: bool
    title: str


def _lap_delta_curve(traj: dict[str, np.ndarray] | None) -> tuple[np.ndarray, np.ndarray] | None:
    """(s, t) of a lap's trajectory, s made non-decreasing, for the delta to that lap (None without)."""
    if not traj or "s" not in traj or "t" not in traj or len(traj["s"]) < 2:
        return None
    s = np.maximum.accumulate(np.asarray(traj["s"], dtype=np.float64))
    return s, np.asarray(traj["t"], dtype=np.float64)


class _SubstepHook:
    """Replaces `world.step` on one World instance: the env's step runs in chunks of `frames` frames,
    `callback()` after each, with the steering interpolated as `World.step` does it itself."""

    def __init__(self, world: Any, frames: int, callback: Callable[[], None]):
        if FRAMES % frames:
            raise ValueError(f"frames between pictures must divide {FRAMES}, got {frames}")
        self.world, self.frames, self.callback = world, int(frames), callback
        self._step = world.step          # the bound method of the class
        world.step = self                # an instance attribute shadows it

    def __call__(self, steer, throttle, brake, frames: int = FRAMES, cars=None) -> None:
        frames = int(frames)
        if cars is not None or frames % self.frames:
            self._step(steer, throttle, brake, frames=frames, cars=cars)
            self.callback()
            return
        steer = np.asarray(steer, dtype=np.float64)
        done = 0
        while done < frames:
            left = frames - done
            start = self.world.state[:, S.ST_STEER].copy()
            target = steer if left == self.frames else start + (steer - start) * (self.frames / left)
            self._step(target, throttle, brake, frames=self.frames)
            done += self.frames
            self.callback()

    def remove(self) -> None:
        del self.world.step


class DriveSession:
    """One driver on one course: steps the env, times the laps, stores them, and says what the HUD shows.

    driver: a `pixelracer.analysis.recording.DriverInfo` (a person: `DriverInfo.human(name)`).
    db: the lap store's file (None: the default); store=False keeps the laps in memory only.
    protocol: the flying-lap protocol (default: the evaluations' rolling start, laps without end, the
    lap time limit of the track length at 10 m/s). frames_per_view: physics
    frames between pictures (see the module docstring); on_frame() is called after each picture's
    frames. meta: stored with every lap (the input source, for instance).
    """

    def __init__(self, task: DriveTask, driver: Any, *, db: Any = None, store: bool = True,
                 protocol: FlyingLapProtocol | None = None, reference: Any = None, frames_per_view: int = FRAMES,
                 meta: dict | None = None, best_from_store: bool = True):
        self.task = task
        self.driver = driver
        self.db = db
        self.store = store
        self.meta = dict(meta or {})
        if reference is None:
            from ..reference.summary import task_reference
            reference = task_reference(task.scenario, task.track, task.car, task.tyre)
        self.reference = reference
        length = reference.track.length
        self.protocol = protocol or FlyingLapProtocol(laps=SESSION_LAPS)   # the policies' evaluation start
        self.env = RacingEnv(flying_lap_config(task.env_config(), self.protocol, length))
        self.world = self.env.core.world
        self.on_frame: Callable[[], None] | None = None
        self._hook = _SubstepHook(self.world, frames_per_view, self._frame)
        self.frames_per_view = int(frames_per_view)
        self.laps: list[LapSummary] = []
        self.best_lap_s: float | None = None
        self.best_sectors: list[float] | None = None
        self._best_curve: tuple[np.ndarray, np.ndarray] | None = None
        self.message = ""
        self._message_until = 0.0
        self.runs = 0
        self.unsaved: list[Any] = []
        if best_from_store and store:
            self._load_best_from_store()
        self.restart()

    # ---- runs ----
    def restart(self, note: str = "") -> None:
        """Back to the flying start: a new run (the laps already driven stay stored)."""
        from ..analysis.recording import LapTrajectoryRecorder
        self.obs, self.info = self.env.reset(options=self.protocol.reset_options(self.reference.track.length))
        self.timer = FlyingLapTimer(self.protocol, self.reference.track.length, self.info)
        self.recorder = LapTrajectoryRecorder(self.env)
        self.recorder.on_step(self.obs, self.info)
        self.run_id = uuid.uuid4().hex
        self.runs += 1
        self.run_over: str | None = None
        self.say(note)

    def view(self) -> CarView:
        """What an input source sees now."""
        st = self.world.state[0]
        return CarView(obs=self.obs, info=self.info, steer_rad=float(st[S.ST_STEER]),
                       lock_rad=float(self.world.car.lock_rad), speed=float(math.hypot(st[S.ST_VX], st[S.ST_VY])))

    def step(self, action: np.ndarray) -> LapSummary | None:
        """One 10 Hz env step; returns the lap completed in it (stored), or None. When the run is over
        (`run_over` says why: laps done, lap time limit) call `restart()` to drive on."""
        if self.run_over:
            raise RuntimeError(f"the run is over ({self.run_over}): restart() first")
        laps_before = self.info["lap_count"]
        self.obs, _, term, trunc, self.info = self.env.step(np.asarray(action, dtype=np.float64))
        done = self.timer.update(self.info, term, trunc)
        self.recorder.on_step(self.obs, self.info)
        lap = self._lap_done() if self.info["lap_count"] > laps_before else None
        if done:
            self.run_over = self.timer.result().stop.get("reason", "over")
        return lap

    def _lap_done(self) -> LapSummary:
        """Account and store the lap just completed."""
        from ..analysis.recording import records_from_flying_laps
        res = self.timer.result()
        i = len(res.lap_times) - 1
        record = records_from_flying_laps(res, self.driver, self.task.as_dict(), trajectories=self.recorder.laps,
                                          run_id=self.run_id, meta={**self.meta, "protocol": "flying lap"})[i]
        stored_id, note = self._store(record)
        t, valid = res.lap_times[i], res.valid[i]
        best = valid and (self.best_lap_s is None or t < self.best_lap_s)
        if best:
            self.best_lap_s, self.best_sectors = t, list(res.sector_times[i])
            self._best_curve = _lap_delta_curve(record.trajectory)
        lap = LapSummary(number=i + 1, time_s=t, valid=valid, sectors_s=list(res.sector_times[i]),
                         off_course_s=res.off_course_s[i], wall_s=res.wall_s[i], best=best, stored_id=stored_id,
                         note=note)
        self.laps.append(lap)
        verdict = "best lap" if best else ("valid" if valid else _why_invalid(lap))
        self.say(f"lap {lap.number}: {lap_text(t)} ({verdict}){note}")
        return lap

    def say(self, text: str, seconds: float = MESSAGE_S) -> None:
        """Show `text` on the HUD for `seconds` of driving."""
        self.message = text
        self._message_until = float(self.world.state[0, S.ST_TIME]) + seconds

    def current_message(self) -> str:
        """The HUD's message now: the latest one while it lasts, else what the out-lap is."""
        st = self.world.state[0]
        if self.message and st[S.ST_TIME] <= self._message_until:
            return self.message
        return "" if st[S.ST_TIMING] > 0.5 else "out-lap: the clock starts at the line"

    def _store(self, record: Any) -> tuple[int | None, str]:
        """Store one lap; on failure keep it in `unsaved` and say so (the drive goes on)."""
        if not self.store:
            return None, ""
        from ..analysis.lapstore import LapStore
        try:
            with LapStore(self.db) as store:
                return store.add_laps([record])[0], ""
        except Exception as exc:  # noqa: BLE001 - OSError, sqlite3.Error, ...: never end a drive over the store
            self.unsaved.append(record)
            return None, f"; NOT stored: {exc}"

    def _load_best_from_store(self) -> None:
        """This driver's best stored valid lap of the course (for the delta), if any."""
        from ..analysis.lapstore import LapStore, default_db_path
        path = self.db or default_db_path()
        try:
            with LapStore(path, create=False) as store:
                t = self.task
                laps = [lap for lap in store.query(driver_kind=self.driver.kind, driver_name=self.driver.name,
                                                   track=t.track, car=t.car, tyre=t.tyre, valid=True)
                        if lap.scenario == t.scenario]
                if not laps:
                    return
                best = min(laps, key=lambda lap: lap.lap_time_s)
                self.best_lap_s, self.best_sectors = best.lap_time_s, list(best.sector_times_s)
                self._best_curve = _lap_delta_curve(store.trajectory(best.id))
        except (FileNotFoundError, ValueError, KeyError):
            return

    # ---- what the HUD shows ----
    def _frame(self) -> None:
        if self.on_frame is not None:
            self.on_frame()

    def hud(self, paused: bool = False) -> HudState:
        """The HUD's numbers from the car's state now (between env steps too)."""
        st = self.world.state[0]
        timing = st[S.ST_TIMING] > 0.5
        lap_t = float(st[S.ST_TIME] - st[S.ST_LAP_START]) if timing else None
        k = int(st[S.ST_NEXT_SECTOR]) if timing else 0
        s1 = float(st[S.ST_SPLIT1]) if k >= 1 else None
        s2 = float(st[S.ST_SPLIT2] - st[S.ST_SPLIT1]) if k >= 2 else None
        last = self.laps[-1] if self.laps else None
        book = self.timer.book
        walled = (book.timing and book.wall[-1] > 0.0) or st[S.ST_IN_WALL] > 0.5
        valid = bool(st[S.ST_LAP_VALID] > 0.5) and not (self.protocol.wall_invalidates and walled)
        return HudState(speed_kmh=float(math.hypot(st[S.ST_VX], st[S.ST_VY])) * 3.6, gear=int(st[S.ST_GEAR]) + 1,
                        lap=len(self.world.laps[0]) + 1 if timing else 0, lap_time_s=lap_t, sectors_s=[s1, s2, None],
                        best_sectors_s=self.best_sectors, last_lap_s=last.time_s if last else None,
                        last_valid=last.valid if last else None, best_lap_s=self.best_lap_s,
                        delta_s=self._delta(lap_t, float(st[S.ST_S])), lap_valid=valid, message=self.current_message(),
                        paused=paused, title=self.task.title)

    def _delta(self, lap_t: float | None, s: float) -> float | None:
        """Seconds behind (+) or ahead (-) of the best lap at this point of the lap."""
        if lap_t is None or self._best_curve is None:
            return None
        bs, bt = self._best_curve
        if s > bs[-1] + 50.0 or lap_t < 0.5:
            return None
        return lap_t - float(np.interp(s, bs, bt))

    def close(self) -> None:
        self._hook.remove()


def _why_invalid(lap: LapSummary) -> str:
    parts = []
    if lap.off_course_s > 0:
        parts.append(f"{lap.off_course_s:.1f} s off course")
    if lap.wall_s > 0:
        parts.append(f"{lap.wall_s:.1f} s in the wall")
    return "invalid: " + ", ".join(parts) if parts else "invalid"


def lap_text(seconds: float | None) -> str:
    """'1:49.202' (or '49.202', '-' for None)."""
    if seconds is None:
        return "-"
    minutes, rest = divmod(float(seconds), 60.0)
    return f"{int(minutes)}:{rest:06.3f}" if minutes else f"{rest:.3f}"


# ---------------------------------------------------------------------------------------------
# pacing and the loop

class Pacer:
    """Keeps simulated time in step with the wall clock times `speedup` (0: as fast as it goes).

    When the machine falls behind by more than `max_lag_s` the clock is reset rather than raced to
    catch up (a person would see the car jump)."""

    def __init__(self, speedup: float = 1.0, clock: Callable[[], float] = time.perf_counter,
                 sleep: Callable[[float], None] = time.sleep, max_lag_s: float = 0.25):
        if not (speedup >= 0 and math.isfinite(speedup)):
            raise ValueError(f"speedup must be a finite number >= 0, got {speedup}")
        self.speedup, self.clock, self.sleep, self.max_lag_s = float(speedup), clock, sleep, max_lag_s
        self.late_frames = 0
        self.reset()

    def reset(self) -> None:
        self._t0 = self.clock()
        self._sim = 0.0

    def advance(self, sim_s: float) -> None:
        """Account `sim_s` simulated seconds, sleeping until the wall clock has caught up."""
        self._sim += sim_s
        if self.speedup <= 0:
            return
        wait = self._t0 + self._sim / self.speedup - self.clock()
        if wait > 0:
            self.sleep(wait)
        elif -wait > self.max_lag_s:
            self.late_frames += 1
            self._t0 = self.clock() - self._sim / self.speedup


@dataclass
class DriveResult:
    """How a drive ended and what it drove."""

    laps: list[LapSummary]
    reason: str
    sim_s: float
    wall_s: float
    runs: int
    unsaved: int = 0
    screenshot: str | None = None
    late_frames: int = 0


class DriveLoop:
    """Runs a session: input -> action at each 10 Hz step, pictures between, commands, pacing.

    display: an object with `poll() -> list[event]`, `commands(events) -> set[str]`, `show(session,
    hud)` and `screenshot(path) -> path` (`pixelracer.drive.window.PygameDisplay`), or None (no picture).
    laps: stop after this many completed laps; max_s: after this many simulated seconds.
    start_paused: wait for 'pause' (P / Start) before the car moves (a person's drive)."""

    def __init__(self, session: DriveSession, source: Any, *, display: Any = None, pacer: Pacer | None = None,
                 mapper: ActionMapper | None = None, laps: int | None = None, max_s: float | None = None,
                 start_paused: bool = False, screenshot: str | None = None, screenshot_at_s: float | None = None,
                 on_lap: Callable[[LapSummary], None] | None = None):
        self.session, self.source, self.display = session, source, display
        self.pacer = pacer or Pacer(1.0)
        self.mapper = mapper or ActionMapper()
        self.laps, self.max_s = laps, max_s
        self.paused = start_paused
        self.screenshot, self.screenshot_at_s = screenshot, screenshot_at_s
        self.on_lap = on_lap
        self.controls = Controls()
        self.commands: set[str] = set()
        self.sim_s = 0.0
        self._shot_taken: str | None = None
        self._frame_dt = session.frames_per_view * FRAME_S
        session.on_frame = self._on_frame

    # one picture: poll the window, draw, pace (the input is read once a step, at the step's start)
    def _on_frame(self) -> None:
        self.sim_s += self._frame_dt
        self._poll()
        self._show()
        if self.screenshot and self.screenshot_at_s is not None and self._shot_taken is None \
                and self.sim_s >= self.screenshot_at_s:
            self._take_screenshot(self.screenshot)
        self.pacer.advance(self._frame_dt)

    def _poll(self) -> None:
        if self.display is None:
            return
        events = self.display.poll()
        self.commands |= self.display.commands(events)
        for e in events:
            self.commands |= self.source.handle_event(e)

    def _show(self) -> None:
        if self.display is not None:
            self.display.show(self.session, self.session.hud(self.paused))

    def _take_screenshot(self, path: str) -> None:
        if self.display is not None:
            self._shot_taken = self.display.screenshot(path)

    def run(self) -> DriveResult:
        s = self.session
        self.source.reset(s.view())
        wall0 = time.perf_counter()
        reason = "quit"
        while True:
            reason = self._handle_commands()
            if reason:
                break
            if self.paused:
                self._idle()
                continue
            if s.run_over:
                s.restart(f"{s.run_over}: back to the start")
                self.source.reset(s.view())
            view = s.view()
            self.controls = self.source.controls(view, FRAMES * FRAME_S)
            lap = s.step(self.mapper(self.controls, view))
            if lap is not None and self.on_lap is not None:
                self.on_lap(lap)
            if self.laps is not None and len(s.laps) >= self.laps:
                reason = "laps done"
                break
            if self.max_s is not None and self.sim_s >= self.max_s:
                reason = "time up"
                break
        if self.screenshot and self._shot_taken is None:
            self._take_screenshot(self.screenshot)
        return DriveResult(laps=list(s.laps), reason=reason, sim_s=self.sim_s, wall_s=time.perf_counter() - wall0,
                           runs=s.runs, unsaved=len(s.unsaved), screenshot=self._shot_taken,
                           late_frames=self.pacer.late_frames)

    def _handle_commands(self) -> str | None:
        cmds, self.commands = self.commands, set()
        if "quit" in cmds:
            return "quit"
        if "screenshot" in cmds:
            self._shot_taken = None
            self._take_screenshot(self.screenshot or time.strftime("pixelracer_%Y%m%d_%H%M%S.png"))
        if "restart" in cmds:
            self.session.restart("restarted: back to the start")
            self.source.reset(self.session.view())
            self.paused = False
            self.pacer.reset()
        if "pause" in cmds:
            self.paused = not self.paused
            self.pacer.reset()
        return None

    def _idle(self) -> None:
        """Paused: keep the window alive and drawn, about 30 times a second."""
        self._poll()
        self._show()
        if self.display is None and not self.commands:
            raise RuntimeError("paused without a display: nothing can resume the drive")
        time.sleep(1.0 / 30.0 if self.pacer.speedup > 0 else 0.0)
