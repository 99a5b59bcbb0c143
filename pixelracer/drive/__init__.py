"""Human driving (`pixelracer drive`): a window with the ego camera and a HUD, keyboard and gamepad
input, every lap timed by the flying-lap protocol and stored in the lap store.

- `pixelracer.drive.session`: `DriveTask`, `DriveSession` (env, timing, storing, HUD numbers; no
  window), `DriveLoop` (input -> action, pictures, commands, pacing), `Pacer`;
- `pixelracer.drive.inputs`: `Controls`, `ActionMapper`, `KeyboardInput`, `GamepadInput`,
  `ScriptedInput`, `AutopilotInput` and the `INPUT_SOURCES` registry;
- `pixelracer.drive.window`: `PygameDisplay` (pygame-ce, an optional extra: `pip install 'pixelracer[drive]'`).

It sits on top of the analysis layer (it stores laps); see docs/drive.md.
"""
from .inputs import (INPUT_SOURCES, ActionMapper, AutopilotInput, CarView, Controls, GamepadInput, KeyboardInput,
                     ScriptedInput, SteeringConfig, make_input, register_input)
from .session import DriveLoop, DriveResult, DriveSession, DriveTask, HudState, LapSummary, Pacer

__all__ = ["INPUT_SOURCES", "ActionMapper", "AutopilotInput", "CarView", "Controls", "DriveLoop", "DriveResult",
           "DriveSession", "DriveTask", "GamepadInput", "HudState", "KeyboardInput", "LapSummary", "Pacer",
           "ScriptedInput", "SteeringConfig", "make_input", "register_input"]
