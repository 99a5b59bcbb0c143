"""Fixed observation scales: every input is divided by a documented constant (no running statistics).

Fixed scales keep a checkpoint self-contained and identical between collection and learning, and
they never drift between rollout workers.

- image: uint8 / 255 -> [0, 1].
- proprio: by name (PROPRIO_SCALES): velocities / 50 m/s, accelerations / 10 m/s^2, angular rates
  / 1 rad/s, steering angles / 0.5 rad (about a car's lock), pedals as they are (0-1), steering
  changes / 0.05 rad (an action of +-1 changes the angle by 3 degrees = 0.052 rad).
- course: per axis in the car frame, x (forward) / 100 m, y (left) / 20 m, z (up) / 10 m: points
  reach 500 m ahead at top speed, while the lateral position of the near points (a few metres) is
  what steering needs.
"""
from __future__ import annotations

import numpy as np

PROPRIO_SCALES = {
    "vx": 50.0, "vy": 50.0, "vz": 50.0,
    "ax": 10.0, "ay": 10.0, "az": 10.0,
    "roll_rate": 1.0, "pitch_rate": 1.0, "yaw_rate": 1.0,
    "steer": 0.5, "throttle": 1.0, "brake": 1.0,
    "steer_t": 0.5, "steer_t-1": 0.5, "steer_t-2": 0.5,
    "delta_t": 0.05, "delta_t-1": 0.05,
}
DEFAULT_PROPRIO_NAMES = list(PROPRIO_SCALES)
COURSE_AXIS_SCALES = (100.0, 20.0, 10.0)   # x forward, y left, z up (m)
IMAGE_SCALE = 255.0


def proprio_scale(names: list[str] | None = None) -> np.ndarray:
    """Per-entry scales for proprio vectors with these names (the env's `proprio_names`)."""
    names = DEFAULT_PROPRIO_NAMES if names is None else list(names)
    unknown = [n for n in names if n not in PROPRIO_SCALES]
    if unknown:
        raise ValueError(f"no fixed scale for proprio entries {unknown}; known: {list(PROPRIO_SCALES)}")
    return np.array([PROPRIO_SCALES[n] for n in names], dtype=np.float32)


def course_scale(size: int = 531) -> np.ndarray:
    """Scales for a course vector of (x, y, z) triples."""
    if size % 3:
        raise ValueError(f"course vectors hold (x, y, z) triples, got size {size}")
    return np.tile(np.array(COURSE_AXIS_SCALES, dtype=np.float32), size // 3)
