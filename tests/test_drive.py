"""`pixelracer drive`: the loop headless (SDL's dummy video driver) with scripted input, the input
sources and their mapping onto the env's action, commands, pacing, and the errors."""
from __future__ import annotations

import importlib.util
import math
import sys

import numpy as np
import pytest

from pixelracer.analysis.lapstore import LapStore
from pixelracer.analysis.recording import DriverInfo
from pixelracer.cli import main
from pixelracer.drive import inputs as I
from pixelracer.drive.inputs import (ActionMapper, CarView, Controls, InputContext, KeyboardInput, ScriptedInput,
                                     SteeringConfig, make_input)
from pixelracer.drive.session import DriveLoop, DriveSession, DriveTask, Pacer
from pixelracer.env.core import STEER_STEP_RAD
from pixelracer.env.flying_lap import FlyingLapProtocol
from pixelracer.env.observation import proprio_names
from pixelracer.reference.summary import task_reference

needs_pygame = pytest.mark.skipif(importlib.util.find_spec("pygame") is None,
                                  reason="pygame-ce is not installed (pip install 'pixelracer[drive]')")

OVAL = ("--scenario", "none", "--track", "oval", "--car", "alfa_romeo_4c", "--tyre", "sport_medium",
        "--condition", "day_clear")


@pytest.fixture(scope="module")
def oval_ref():
    return task_reference(None, "oval", "alfa_romeo_4c", "sport_medium")


@pytest.fixture(scope="module")
def oval_task():
    return DriveTask.resolve(None, "oval", "alfa_romeo_4c", "sport_medium", "day_clear")


def line_follower(track, target_speed: float = 22.0):
    """A 'person' who follows the centre line at a steady speed, through the human controls
    (steering position and pedals, mapped by ActionMapper like a keyboard's or a gamepad's)."""
    steering = SteeringConfig()

    def drive(view: CarView) -> Controls:
        info = view.info
        s = np.array([info["s"]])
        err = float(np.angle(np.exp(1j * (info["heading"] - track.heading(s)[0]))))
        delta = math.atan(2.4 * float(track.curvature(s)[0])) - 0.05 * info["lateral_offset"] - 0.6 * err
        steer = float(np.clip(delta / steering.range_rad(view.speed, view.lock_rad), -1.0, 1.0))
        gap = target_speed - view.speed
        return Controls(steer=steer, throttle=float(np.clip(0.5 * gap, 0.0, 1.0)),
                        brake=float(np.clip(-0.3 * gap, 0.0, 1.0)))
    return drive


@pytest.fixture
def headless(monkeypatch):
    import pygame
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.setenv("SDL_AUDIODRIVER", "dummy")
    yield pygame
    pygame.display.quit()


@needs_pygame
def test_a_scripted_driver_completes_a_lap_of_the_oval_headless_and_it_lands_in_the_store(tmp_path, headless, monkeypatch):
    """The whole command, in SDL's dummy window: a line follower registered as an input drives a
    lap faster than real time; the lap is stored as a human's, with its trajectory."""
    monkeypatch.setattr(I, "INPUT_SOURCES", dict(I.INPUT_SOURCES))          # the registration ends with the test
    I.register_input("line", lambda ctx: ScriptedInput(line_follower(ctx.reference.track), name="line"))
    db, shot = tmp_path / "laps.sqlite", tmp_path / "drive.png"
    rc = main(["drive", *OVAL, "--input", "line", "--name", "tester", "--db", str(db), "--laps", "1",
               "--speedup", "0", "--max-seconds", "120", "--view", "128", "--fps", "30", "--headless",
               "--screenshot", str(shot), "--screenshot-at", "30"])
    assert rc == 0
    with LapStore(db, create=False) as store:
        laps = store.query()
        assert len(laps) == 1
        lap = laps[0]
        assert (lap.driver_kind, lap.driver_name, lap.scenario, lap.track, lap.car, lap.tyre, lap.condition) == \
            ("human", "tester", None, "oval", "alfa_romeo_4c", "sport_medium", "day_clear")
        assert lap.valid and 24.0 < lap.lap_time_s < 40.0 and len(lap.sector_times_s) == 3
        assert abs(sum(lap.sector_times_s) - lap.lap_time_s) < 1e-6
        assert lap.meta["input"] == "line"
        traj = store.trajectory(lap.id)
    assert set(traj) >= {"t", "s", "x", "y", "speed", "steering", "throttle", "brake"}
    assert abs(len(traj["t"]) - 10 * lap.lap_time_s) <= 2
    assert traj["s"][-1] > 600.0 and float(traj["speed"].max()) < 30.0
    img = headless.image.load(str(shot))
    assert img.get_width() == 256 and img.get_height() > 256          # the view at scale 2 and the HUD bar
    assert store_board_has(db, "tester")


def store_board_has(db, name: str) -> bool:
    with LapStore(db, create=False) as store:
        return any(e.driver_name == name and e.rank == 1 for b in store.leaderboards() for e in b.entries)


def test_autopilot_drives_the_built_in_ais_laps_whatever_the_picture_rate(oval_ref, oval_task):
    """The built-in AI through the drive loop (from the built-in AI's start) laps exactly as
    `run_builtin_ai` does, with the env's step cut into 6 or 1 frames between pictures."""
    from pixelracer.reference import driver_config_for, run_builtin_ai
    expect = run_builtin_ai(oval_ref, laps=1, config=driver_config_for(None)).lap_times
    ctx = InputContext(reference=oval_ref, scenario=None, proprio_names=proprio_names())
    for frames in (6, 1):
        session = DriveSession(oval_task, DriverInfo.builtin(), store=False, reference=oval_ref, frames_per_view=frames,
                               protocol=oval_ref.protocol(laps=1))
        pictures = []
        session_loop = DriveLoop(session, make_input("autopilot", ctx), pacer=Pacer(0), laps=1)
        session.on_frame = lambda: (pictures.append(1), session_loop._on_frame())
        result = session_loop.run()
        session.close()
        assert [lap.time_s for lap in result.laps] == pytest.approx(expect, abs=1e-6)
        assert result.laps[0].valid and result.laps[0].best
        assert len(pictures) == pytest.approx(round(result.sim_s * 60 / frames), abs=1)


def test_the_hud_shows_speed_gear_lap_sectors_and_the_delta_to_the_best_lap(oval_ref, oval_task, tmp_path):
    db = tmp_path / "laps.sqlite"
    ctx = InputContext(reference=oval_ref, scenario=None, proprio_names=proprio_names())
    session = DriveSession(oval_task, DriverInfo.human("ann"), db=db, reference=oval_ref)
    first = DriveLoop(session, make_input("autopilot", ctx), pacer=Pacer(0), laps=1).run().laps[0]
    session.close()
    # a second session of the same driver takes its best lap from the store, for the delta
    session = DriveSession(oval_task, DriverInfo.human("ann"), db=db, reference=oval_ref)
    best = session.best_lap_s
    assert best == first.time_s and session.best_sectors == pytest.approx(first.sectors_s)
    source = make_input("autopilot", ctx)
    source.reset(session.view())
    huds = [session.hud()]
    while huds[-1].lap_time_s is None or huds[-1].lap_time_s < 9.0:   # the run-up, then 9 s of the lap
        session.step(ActionMapper()(source.controls(session.view(), 0.1), session.view()))
        huds.append(session.hud())
    session.close()
    hud = huds[-1]
    assert hud.lap == 1 and 8.0 < hud.lap_time_s < 10.0 and hud.lap_valid
    assert 50.0 < hud.speed_kmh < 200.0 and hud.gear >= 2
    assert hud.sectors_s[0] == pytest.approx(session.best_sectors[0], abs=0.05) and hud.sectors_s[2] is None
    assert hud.best_lap_s == best and abs(hud.delta_s) < 0.05             # the same driver, the same line
    assert huds[0].lap_time_s is None and huds[0].lap == 0 and "out-lap" in huds[0].message


def test_keyboard_controls_ramp_and_return_and_the_mapper_speaks_the_envs_action():
    held: set[str] = set()
    kb = KeyboardInput(pressed=lambda: held)
    view = CarView(obs={}, info={}, steer_rad=0.0, lock_rad=math.radians(24), speed=0.0)
    held |= {"left", "w"}
    c = kb.controls(view, 0.1)
    assert c.steer == pytest.approx(0.3) and c.throttle == pytest.approx(0.6) and c.brake == 0.0
    for _ in range(5):
        c = kb.controls(view, 0.1)
    assert c.steer == 1.0 and c.throttle == 1.0
    held.clear()
    held.add("d")                                                # from full left toward right: return rate first
    c = kb.controls(view, 0.1)
    assert c.steer == pytest.approx(0.5) and c.throttle == pytest.approx(0.0)
    mapper = ActionMapper()
    # parked: full steering asks for the whole lock, the env moves 3 degrees a step toward it
    assert mapper(Controls(steer=1.0, throttle=0.7), view) == pytest.approx([1.0, 0.7])
    at_speed = CarView(obs={}, info={}, steer_rad=0.0, lock_rad=math.radians(24), speed=30.0)
    rng = SteeringConfig().range_rad(30.0, math.radians(24))
    assert math.degrees(rng) == pytest.approx(24 / 5)
    assert mapper(Controls(steer=0.25), at_speed)[0] == pytest.approx(0.25 * rng / STEER_STEP_RAD)
    assert mapper(Controls(throttle=1.0, brake=0.5), at_speed)[1] == -0.5         # the brake wins
    assert mapper(Controls(action=(2.0, -0.3)), at_speed) == pytest.approx([1.0, -0.3])


class FakeJoystick:
    def __init__(self):
        self.axes = [0.0] * 6

    def get_numaxes(self):
        return 6

    def get_axis(self, i):
        return self.axes[i]


def test_gamepad_dead_zone_triggers_and_buttons():
    js = FakeJoystick()
    pad = I.GamepadInput(I.GamepadConfig(smoothing_s=0.0), joystick=js)
    view = CarView(obs={}, info={}, steer_rad=0.0, lock_rad=0.4, speed=10.0)
    js.axes[0] = 0.05                                            # inside the dead zone; triggers untouched read 0
    assert pad.controls(view, 0.1) == Controls(0.0, 0.0, 0.0)
    js.axes[0], js.axes[5], js.axes[2] = 1.0, 1.0, -1.0          # stick right, throttle floored, brake at rest
    c = pad.controls(view, 0.1)
    assert c.steer == -1.0 and c.throttle == 1.0 and c.brake == 0.0
    smooth = I.GamepadInput(I.GamepadConfig(smoothing_s=0.1), joystick=js)
    assert 0.5 < smooth.controls(view, 0.1).throttle < 0.7       # 1 - e^-1 of the way
    button = type("E", (), {"type_name": "JOYBUTTONDOWN", "button": 7})()
    assert pad.handle_event(button) == {"pause"}


class ScriptedDisplay:
    """A display that draws nothing and issues commands at given picture numbers."""

    def __init__(self, script: dict[int, str]):
        self.script, self.n, self.shown = script, 0, 0

    def poll(self):
        self.n += 1
        return [self.script[self.n]] if self.n in self.script else []

    def commands(self, events):
        return set(events)

    def show(self, session, hud):
        self.shown += 1

    def screenshot(self, path):
        return path


def test_pause_restart_and_quit(oval_ref, oval_task):
    session = DriveSession(oval_task, DriverInfo.human("bob"), store=False, reference=oval_ref, frames_per_view=6)
    display = ScriptedDisplay({3: "pause", 6: "pause", 20: "restart", 40: "quit"})
    source = ScriptedInput(lambda view: Controls(throttle=1.0))
    result = DriveLoop(session, source, display=display, pacer=Pacer(0)).run()
    session.close()
    assert result.reason == "quit" and result.runs == 2
    # pictures 4-6 were drawn while paused (the car did not move): 37 of the 40 pictures are steps
    assert display.shown == 40 and result.sim_s == pytest.approx(0.1 * (40 - 3))


def test_a_run_over_the_lap_time_limit_goes_back_to_the_start(oval_ref, oval_task):
    proto = FlyingLapProtocol(laps=10, start=oval_ref.flying_start(), max_lap_s=3.0)
    session = DriveSession(oval_task, DriverInfo.human("cat"), store=False, reference=oval_ref, protocol=proto)
    result = DriveLoop(session, ScriptedInput(lambda view: Controls(brake=1.0)), pacer=Pacer(0), max_s=7.0).run()
    session.close()
    assert result.reason == "time up" and result.runs == 3 and not result.laps


def test_the_pacer_holds_real_time_and_speedup_zero_does_not_wait():
    now = [0.0]
    slept = []
    pacer = Pacer(2.0, clock=lambda: now[0], sleep=lambda s: (slept.append(s), now.__setitem__(0, now[0] + s)))
    for _ in range(10):
        pacer.advance(0.1)
    assert now[0] == pytest.approx(0.5) and len(slept) == 10
    now[0] += 1.0                                                # the machine stalled a second
    pacer.advance(0.1)
    assert pacer.late_frames == 1
    pacer.advance(0.1)
    assert now[0] == pytest.approx(1.55)                         # no catching up: 0.05 s after the stall
    fast = Pacer(0.0, clock=lambda: 0.0, sleep=lambda s: pytest.fail("slept"))
    fast.advance(10.0)
    with pytest.raises(ValueError, match="speedup"):
        Pacer(-1.0)


def test_missing_pygame_says_what_to_install(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "pygame", None)             # import pygame now fails
    assert main(["drive", *OVAL]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "pip install 'pixelracer[drive]'" in err and "pygame-ce" in err


@needs_pygame
def test_no_display_and_headless_keyboard_say_what_to_do(monkeypatch, capsys):
    for var in ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    assert main(["drive", *OVAL]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "no display" in err and "xvfb" in err and "--headless" in err
    assert main(["drive", *OVAL, "--headless", "--input", "keyboard"]) == 2
    assert "scripted input" in capsys.readouterr().err


def test_task_resolution():
    assert DriveTask.resolve("monza").scenario == "monza"
    changed = DriveTask.resolve("monza", car="porsche_959")
    assert changed.scenario is None and changed.track == "monza" and changed.car == "porsche_959"
    with pytest.raises(ValueError, match="--track, --car and --tyre"):
        DriveTask.resolve(None, track="oval")


@needs_pygame
def test_the_window_turns_keys_and_its_close_button_into_commands(headless, oval_ref):
    from pixelracer.drive.window import PygameDisplay
    pg = headless
    display = PygameDisplay(oval_ref.track, "day_clear", view=64, scale=2)
    for key in (pg.K_p, pg.K_r, pg.K_ESCAPE, pg.K_F12, pg.K_x):
        pg.event.post(pg.event.Event(pg.KEYDOWN, key=key, mod=0, unicode="", scancode=0))
    pg.event.post(pg.event.Event(pg.QUIT))
    assert display.commands(display.poll()) == {"pause", "restart", "quit", "screenshot"}
    assert I._pygame_pressed_keys() == set()                      # nothing held in the dummy window
    assert display.screen.get_size()[0] == 128
    display.close()
