"""Input sources for `pixelracer drive`: keyboard, gamepad, scripted drivers, and the mapping of a
person's controls onto the env's action.

An input source turns what a person (or a script) does into `Controls`: a steering position in
[-1, 1] (+ left, a share of the speed-dependent steering range), throttle and brake in [0, 1], and
commands (pause, restart, quit). `ActionMapper` turns controls into the env's action exactly as a
policy acts: a delta steering of at most 3 degrees a 10 Hz step toward the steering angle asked
for, and one combined pedal. A scripted source may return the env's action itself
(`Controls(action=...)`, the built-in AI does).

Sources are pluggable: anything with `reset(view)`, `handle_event(event) -> set[str]` and
`controls(view, dt) -> Controls` drives. `INPUT_SOURCES` maps the names `--input` accepts to
factories; `register_input(name, factory)` adds one (the tests add a line follower).

The keyboard and gamepad sources read pygame (pygame-ce); nothing here imports it at module level.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol

import numpy as np

from ..env.core import STEER_STEP_RAD

COMMANDS = ("pause", "restart", "quit", "screenshot")


@dataclass(frozen=True)
class Controls:
    """What a driver asks for: steering in [-1, 1] (+ left, a share of the steering range), pedals in
    [0, 1]; or, for a scripted driver, the env's action itself (`action`, 2 floats in [-1, 1])."""

    steer: float = 0.0
    throttle: float = 0.0
    brake: float = 0.0
    action: tuple[float, float] | None = None


@dataclass
class CarView:
    """What an input source may look at: the env's last observation and info, and the car's steering
    angle (rad), steering lock (rad) and speed (m/s)."""

    obs: dict
    info: dict
    steer_rad: float
    lock_rad: float
    speed: float


class InputSource(Protocol):
    """The interface of an input source (see the module docstring)."""

    name: str
    human: bool

    def reset(self, view: CarView) -> None: ...

    def handle_event(self, event: Any) -> set[str]: ...

    def controls(self, view: CarView, dt: float) -> Controls: ...


# ---------------------------------------------------------------------------------------------
# from controls to the env's action

@dataclass(frozen=True)
class SteeringConfig:
    """The speed-dependent steering range and the pedal coupling.

    Full steering (`Controls.steer` = +-1) asks for `lock / (1 + (v / speed_ref)^2)` of road-wheel
    angle (at least `min_deg`): the whole lock when parked, 1/5 of it at 2 x speed_ref. A keyboard's
    full press then never asks for more than the tyres can use, as racing games do; a gamepad's
    stick gets the same range. The env still limits the change to 3 degrees a step.
    """

    speed_ref_mps: float = 15.0
    min_deg: float = 1.0
    brake_wins: float = 0.05   # brake above this overrides the throttle (one combined pedal)

    def range_rad(self, speed: float, lock_rad: float) -> float:
        """The road-wheel angle (rad) that full steering asks for at `speed` (m/s)."""
        r = lock_rad / (1.0 + (max(speed, 0.0) / self.speed_ref_mps) ** 2)
        return float(min(lock_rad, max(r, math.radians(self.min_deg))))


class ActionMapper:
    """Controls -> the env's action (delta steering in units of 3 degrees, combined pedal)."""

    def __init__(self, config: SteeringConfig | None = None):
        self.config = config or SteeringConfig()

    def __call__(self, controls: Controls, view: CarView) -> np.ndarray:
        if controls.action is not None:
            return np.clip(np.asarray(controls.action, dtype=np.float64), -1.0, 1.0)
        cfg = self.config
        target = float(np.clip(controls.steer, -1.0, 1.0)) * cfg.range_rad(view.speed, view.lock_rad)
        delta = float(np.clip((target - view.steer_rad) / STEER_STEP_RAD, -1.0, 1.0))
        brake = float(np.clip(controls.brake, 0.0, 1.0))
        pedal = -brake if brake > cfg.brake_wins else float(np.clip(controls.throttle, 0.0, 1.0))
        return np.array([delta, pedal], dtype=np.float64)


# ---------------------------------------------------------------------------------------------
# smoothing

def ramp(value: float, target: float, rate_up: float, rate_down: float, dt: float) -> float:
    """Move `value` toward `target` by at most rate_up * dt (away from 0) or rate_down * dt (toward 0)."""
    away = abs(target) > abs(value) and (target * value >= 0.0)
    step = (rate_up if away else rate_down) * dt
    if abs(target - value) <= step:
        return target
    return value + math.copysign(step, target - value)


def deadzone(x: float, zone: float, exponent: float = 1.0) -> float:
    """A stick value with its dead zone removed and rescaled to [-1, 1], then shaped by `exponent`."""
    a = abs(x)
    if a <= zone:
        return 0.0
    y = min(1.0, (a - zone) / (1.0 - zone)) ** exponent
    return math.copysign(y, x)


# ---------------------------------------------------------------------------------------------
# keyboard

@dataclass(frozen=True)
class KeyboardConfig:
    """Rates (per second) at which held keys move the controls: a key press steers to full in
    1 / steer_rate s and back to straight in 1 / return_rate s; pedals likewise."""

    steer_rate: float = 3.0
    return_rate: float = 5.0
    pedal_rate: float = 6.0
    release_rate: float = 10.0


KEY_NAMES = {"left": ("left", "a"), "right": ("right", "d"), "throttle": ("up", "w"), "brake": ("down", "s")}
COMMAND_KEYS = {"p": "pause", "pause": "pause", "r": "restart", "escape": "quit", "q": "quit", "f12": "screenshot"}


def command_for_key(name: str) -> str | None:
    """The command of a key by its pygame name ('p' -> pause, 'escape' -> quit), or None."""
    return COMMAND_KEYS.get(name.lower())


class KeyboardInput:
    """Arrows or WASD, ramped (`KeyboardConfig`); P pause, R restart, Esc/Q quit, F12 screenshot.

    pressed: a callable returning the set of held key names (default: pygame's key state)."""

    name = "keyboard"
    human = True

    def __init__(self, config: KeyboardConfig | None = None, pressed: Callable[[], set[str]] | None = None):
        self.config = config or KeyboardConfig()
        self._pressed = pressed or _pygame_pressed_keys
        self.steer = self.throttle = self.brake = 0.0

    def reset(self, view: CarView) -> None:
        self.steer = self.throttle = self.brake = 0.0

    def handle_event(self, event: Any) -> set[str]:
        return set()   # the window turns key presses into commands (command_for_key)

    def controls(self, view: CarView, dt: float) -> Controls:
        keys = self._pressed()
        held = {k: any(name in keys for name in names) for k, names in KEY_NAMES.items()}
        c = self.config
        want = float(held["left"]) - float(held["right"])
        self.steer = ramp(self.steer, want, c.steer_rate, c.return_rate, dt)
        self.throttle = ramp(self.throttle, float(held["throttle"]), c.pedal_rate, c.release_rate, dt)
        self.brake = ramp(self.brake, float(held["brake"]), c.pedal_rate, c.release_rate, dt)
        return Controls(self.steer, self.throttle, self.brake)


def _pygame_pressed_keys() -> set[str]:
    """The names of the keys held now ('left', 'a', ...), from pygame."""
    import pygame
    state = pygame.key.get_pressed()
    return {name for names in KEY_NAMES.values() for name in names if state[pygame.key.key_code(name)]}


# ---------------------------------------------------------------------------------------------
# gamepad

@dataclass(frozen=True)
class GamepadConfig:
    """Axes and buttons (SDL's numbering of an Xbox-style pad on Linux: left stick x = 0, left
    trigger = 2, right trigger = 5, Back = 6, Start = 7); triggers rest at -1. The stick has a dead
    zone and a response curve; every control is smoothed with time constant `smoothing_s`."""

    steer_axis: int = 0
    throttle_axis: int = 5
    brake_axis: int = 2
    pause_button: int = 7
    restart_button: int = 6
    deadzone: float = 0.08
    exponent: float = 1.5
    smoothing_s: float = 0.05


class GamepadInput:
    """The first gamepad pygame finds: stick steers, right trigger throttle, left trigger brake."""

    name = "gamepad"
    human = True

    def __init__(self, config: GamepadConfig | None = None, joystick: Any = None):
        self.config = config or GamepadConfig()
        self.joystick = joystick if joystick is not None else first_joystick()
        if self.joystick is None:
            raise ValueError("--input gamepad: no gamepad found (connect one, or use --input keyboard)")
        self._moved: set[int] = set()
        self.steer = self.throttle = self.brake = 0.0

    def reset(self, view: CarView) -> None:
        self.steer = self.throttle = self.brake = 0.0

    def handle_event(self, event: Any) -> set[str]:
        kind = getattr(event, "type_name", None) or _event_name(event)
        if kind == "JOYBUTTONDOWN":
            if event.button == self.config.pause_button:
                return {"pause"}
            if event.button == self.config.restart_button:
                return {"restart"}
        return set()

    def _axis(self, i: int) -> float:
        if i >= self.joystick.get_numaxes():
            return 0.0
        v = float(self.joystick.get_axis(i))
        if v != 0.0:
            self._moved.add(i)
        return v

    def _trigger(self, i: int) -> float:
        """A trigger in [0, 1]; 0 until it has moved once (SDL reads an untouched trigger as 0, mid-travel)."""
        v = self._axis(i)
        return 0.0 if i not in self._moved else float(np.clip((v + 1.0) / 2.0, 0.0, 1.0))

    def controls(self, view: CarView, dt: float) -> Controls:
        c = self.config
        k = 1.0 if c.smoothing_s <= 0 else 1.0 - math.exp(-dt / c.smoothing_s)
        steer = -deadzone(self._axis(c.steer_axis), c.deadzone, c.exponent)   # stick right is +, steering left is +
        self.steer += k * (steer - self.steer)
        self.throttle += k * (self._trigger(c.throttle_axis) - self.throttle)
        self.brake += k * (self._trigger(c.brake_axis) - self.brake)
        return Controls(self.steer, self.throttle, self.brake)


def first_joystick() -> Any:
    """pygame's first joystick (initialised), or None without one."""
    import pygame
    pygame.joystick.init()
    if pygame.joystick.get_count() < 1:
        return None
    js = pygame.joystick.Joystick(0)
    js.init()
    return js


def _event_name(event: Any) -> str:
    import pygame
    return pygame.event.event_name(event.type).upper()


class CombinedInput:
    """Several sources at once (keyboard and gamepad): the larger of each control, commands of all."""

    human = True

    def __init__(self, sources: list[Any]):
        if not sources:
            raise ValueError("no input source")
        self.sources = sources
        self.name = "+".join(s.name for s in sources)

    def reset(self, view: CarView) -> None:
        for s in self.sources:
            s.reset(view)

    def handle_event(self, event: Any) -> set[str]:
        out: set[str] = set()
        for s in self.sources:
            out |= s.handle_event(event)
        return out

    def controls(self, view: CarView, dt: float) -> Controls:
        all_c = [s.controls(view, dt) for s in self.sources]
        steer = max((c.steer for c in all_c), key=abs)
        return Controls(steer, max(c.throttle for c in all_c), max(c.brake for c in all_c))


# ---------------------------------------------------------------------------------------------
# scripted drivers

class ScriptedInput:
    """A script as the driver: `fn(view) -> Controls` (or an env action, 2 numbers), every frame.

    human: whether its laps count as a person's (a test's stand-in for one)."""

    def __init__(self, fn: Callable[[CarView], Any], name: str = "script", human: bool = True,
                 on_reset: Callable[[CarView], None] | None = None):
        self.fn, self.name, self.human, self._on_reset = fn, name, human, on_reset

    def reset(self, view: CarView) -> None:
        if self._on_reset is not None:
            self._on_reset(view)

    def handle_event(self, event: Any) -> set[str]:
        return set()

    def controls(self, view: CarView, dt: float) -> Controls:
        out = self.fn(view)
        if isinstance(out, Controls):
            return out
        a = np.asarray(out, dtype=np.float64).reshape(2)
        return Controls(action=(float(a[0]), float(a[1])))


class AutopilotInput(ScriptedInput):
    """The built-in AI as the driver, through the same loop (a demo; its laps are the built-in AI's).

    It acts on the env's last observation and info, so it drives exactly as in `pixelracer video`."""

    def __init__(self, driver: Any):
        self.driver = driver
        super().__init__(lambda view: self.driver(view.obs, view.info), name="autopilot", human=False,
                         on_reset=lambda view: self.driver.reset(view.obs, view.info))


@dataclass
class InputContext:
    """What a factory of `INPUT_SOURCES` may need: the drive's reference (racing line, car) and scenario."""

    reference: Any = None
    scenario: str | None = None
    proprio_names: list[str] = field(default_factory=list)


def _keyboard(ctx: InputContext) -> Any:
    return KeyboardInput()


def _gamepad(ctx: InputContext) -> Any:
    return GamepadInput()


def _auto(ctx: InputContext) -> Any:
    """The keyboard, and a gamepad as well when one is connected."""
    pad = first_joystick()
    return CombinedInput([KeyboardInput(), GamepadInput(joystick=pad)]) if pad is not None else KeyboardInput()


def _autopilot(ctx: InputContext) -> Any:
    from ..reference import builtin_driver, driver_config_for
    return AutopilotInput(builtin_driver(ctx.reference, driver_config_for(ctx.scenario), ctx.proprio_names))


INPUT_SOURCES: dict[str, Callable[[InputContext], Any]] = {
    "auto": _auto, "keyboard": _keyboard, "gamepad": _gamepad, "autopilot": _autopilot}
"""`--input` names and their factories."""


def register_input(name: str, factory: Callable[[InputContext], Any]) -> None:
    """Make `--input NAME` drive with `factory(InputContext) -> InputSource`."""
    if not name or not name.replace("-", "").replace("_", "").isalnum():
        raise ValueError(f"an input name must be a plain word, got {name!r}")
    INPUT_SOURCES[name] = factory


def make_input(name: str, ctx: InputContext) -> Any:
    """The input source named `name` (a key of INPUT_SOURCES)."""
    if name not in INPUT_SOURCES:
        raise ValueError(f"unknown input {name!r}; allowed: {', '.join(INPUT_SOURCES)}")
    return INPUT_SOURCES[name](ctx)
