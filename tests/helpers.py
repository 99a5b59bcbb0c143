"""Shared helpers for the tests: small in-memory tracks and scripted drivers."""
from __future__ import annotations

import numpy as np

from pixelracer.sim import Track


def drag_strip(straight: float = 3000.0, radius: float = 150.0, width: float = 15.0) -> Track:
    """A long thin oval (two straights of `straight` m) for acceleration, braking and top speed."""
    desc = {
        "name": "drag_strip",
        "layout": [
            {"straight": straight / 2}, {"arc": {"radius": radius, "angle": 180}},
            {"straight": straight}, {"arc": {"radius": radius, "angle": 180}}, {"straight": straight / 2},
        ],
        "width": {"left": width, "right": width},
        "runoff": {"surface": "asphalt_runoff", "width": 30.0},
    }
    return Track.from_description(desc, "<drag_strip>")


def hold_line_steer(world, gain: float = 0.05, look: float = 0.6) -> np.ndarray:
    """A simple proportional steering law keeping each car near the centre line (for scripted tests)."""
    from pixelracer.sim import state as S
    st = world.state
    track = world.track
    heading = track.heading(st[:, S.ST_S])
    err_psi = np.angle(np.exp(1j * (st[:, S.ST_YAW] - heading)))
    kappa = track.curvature(st[:, S.ST_S])
    wb = world.car.params[1] + world.car.params[2]
    return np.arctan(wb * kappa) - gain * st[:, S.ST_N] - look * err_psi


class ConstantPolicy:
    """Acts `action` (steering, pedal) everywhere; carries an agent config like `pixelracer.agent.Policy`,
    so a `Collector` reads its collection options (pedal noise, throttle probes) from it."""

    def __init__(self, cfg, action=(0.0, 0.2)):
        self.cfg = cfg
        self.action = np.asarray(action, np.float32)

    def act(self, obs, deterministic=False, noise=None):
        return np.tile(self.action, (len(obs["proprio"]), 1))
