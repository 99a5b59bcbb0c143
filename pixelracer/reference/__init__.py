"""Racing line, optimal-lap reference and the built-in AI (the paper's traditional-control baseline).

- `min_curvature_line(track, car_width)`: the minimum-curvature racing line inside the limits;
- `speed_profile(path, car, tyre)`: the quasi-steady-state speed profile from the car model's limits;
- `compute_reference(track, car, tyre)` / `scenario_reference("monza")`: both, with the reference lap;
- `BuiltinDriver` / `run_builtin_ai(ref, laps=4)`: the rule-based driver through the env's actions,
  timed with the flying-lap protocol (`pixelracer.env.flying_lap`);
- `reference_summary(...)` / `reference_times("monza")`: both as plain data (what `pixelracer
  reference`, the training evaluations and `pixelracer eval` report).

See docs/reference.md.
"""
from .driver import BuiltinDriver, DriverConfig
from .racing_line import Path, RacingLine, centre_line_path, line_inside_limits, min_curvature_line
from .reference import (SCENARIO_DRIVERS, Reference, builtin_driver, builtin_env, compute_reference,
                        driver_config_for, run_builtin_ai, scenario_reference)
from .speed_profile import SpeedProfile, speed_profile, top_speed
from .summary import reference_summary, reference_times, task_reference

__all__ = ["BuiltinDriver", "DriverConfig", "Path", "RacingLine", "Reference", "SpeedProfile", "SCENARIO_DRIVERS",
           "builtin_driver", "builtin_env", "centre_line_path", "compute_reference", "driver_config_for",
           "line_inside_limits", "min_curvature_line", "reference_summary", "reference_times", "run_builtin_ai",
           "scenario_reference", "speed_profile", "task_reference", "top_speed"]
