"""The built-in AI: a rule-based driver tracking the racing line and a scaled speed profile.

Like GT7's built-in AI it follows a predefined expert line, and like any agent it acts only
through the env's action interface: each 10 Hz step it returns (delta steering in units of
3 degrees of road-wheel angle, combined throttle/brake), so the steering rate limit, the pedal
coupling and the 0.1 s control period bind it exactly as they bind a learned agent. It reads the
car's pose and speed from the env's `info` and its current steering angle from the proprio
observation (privileged, as the game's AI is).

Steering: pure pursuit on the racing line. The car's position is first predicted 0.1 s ahead
(the steering command takes a step to act); the goal point lies `lookahead_s` seconds of travel
ahead on the line (at least `lookahead_min_m`); the arc through it gives a curvature, which the
kinematic bicycle turns into a road-wheel angle; the difference of the front and rear slip angles
the tyres need for that curvature (from the speed profile's axle model and the Magic Formula) is
added, so the car does not run wide where the tyres work hard; a small integral of the lateral
error from the line removes what is left.

Speed: the reference profile scaled by `speed_factor`, read `preview_s` ahead of the car; a
proportional pedal on top of the profile's feed-forward pedal, the throttle never more than
`throttle_margin` above that feed-forward (traction control holds the driven wheels at their peak
slip ratio, which leaves no lateral grip: full throttle out of a corner would spin the car). When
the rear steps out (lateral velocity or yaw rate well above the line's) it lifts off and eases the
brake, as a driver catches a slide.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..env.core import STEER_STEP_RAD
from ..env.observation import proprio_names
from ..sim import Car, Tyre
from ..sim.dynamics import magic_formula
from .racing_line import RacingLine
from .speed_profile import SpeedProfile, _axle_state, pack_limits

SEARCH_WINDOW = 60  # line points searched around the previous nearest point


@dataclass(frozen=True)
class DriverConfig:
    """Tuning of the built-in AI (see the module docstring)."""

    speed_factor: float = 0.95
    lookahead_s: float = 0.45
    lookahead_min_m: float = 7.0
    predict_s: float = 0.1
    preview_s: float = 0.35
    kp_throttle: float = 0.6     # pedal per m/s below the target
    kp_brake: float = 0.5        # pedal per m/s above the target
    coast_band: float = 0.3      # m/s above the target where neither pedal is pressed
    slip_gain: float = 1.0       # share of the tyres' slip-angle difference added to the steering
    kp_lateral: float = 0.0      # rad of steer per m of lateral error (on top of pure pursuit)
    ki_lateral: float = 0.0005   # rad of steer per (m s) of lateral error
    throttle_margin: float = 0.15  # throttle allowed above the profile's feed-forward (traction)
    slide_limit: float = 0.05      # lift off when the lateral velocity exceeds this fraction of the speed
    yaw_margin: float = 0.12       # ... or the yaw rate exceeds the line's (v kappa) by this (rad/s)
    slide_brake: float = 0.15      # most brake while sliding (braking in a slide spins the car)
    trail_brake: float = 0.0       # brake limit 1 - trail_brake * (lateral g / mu) while cornering
    practice_runs: int = 0         # practice runs that learn local speed margins (0: one margin everywhere)
    practice_cut: float = 0.03     # each incident lowers the local speed by this share ...
    practice_before_m: float = 250.0  # ... from this far before it ...
    practice_after_m: float = 50.0    # ... to this far after it (along the racing line)
    practice_floor: float = 0.8       # the local factor never drops below this


class BuiltinDriver:
    """Callable driver(obs, info) -> action for `pixelracer.env.flying_lap.run_flying_laps`.

    Args:
        line, profile: the racing line and its speed profile (`pixelracer.reference.reference`).
        car, tyre: the car (wheelbase, steering lock, axle loads) and tyre (slip angles).
        config: tuning; `speed_factor` is the safety margin on the profile's speeds.
        proprio: the env's proprio names (to find the steering angle), default the paper's 17.
        local_factor: an extra speed factor per racing-line point (see `pixelracer.reference.practice`),
            multiplying `speed_factor`; default 1 everywhere.
    """

    def __init__(self, line: RacingLine, profile: SpeedProfile, car: Car, tyre: Tyre,
                 config: DriverConfig | None = None, proprio: list[str] | None = None,
                 local_factor: np.ndarray | None = None):
        self.line = line
        self.profile = profile
        self.cfg = config or DriverConfig()
        self.wheelbase = float(car.params[1] + car.params[2])
        self.lock = car.lock_rad
        names = proprio or proprio_names()
        self.i_steer = names.index("steer")
        self.i_vy = names.index("vy") if "vy" in names else None
        self.i_r = names.index("yaw_rate")
        self.xy = line.xy
        self.u = line.u
        self.length = line.length
        if local_factor is None:
            local_factor = np.ones_like(profile.v)
        local_factor = np.asarray(local_factor, dtype=np.float64)
        if local_factor.shape != profile.v.shape:
            raise ValueError(f"local_factor must have one value per racing-line point {profile.v.shape}, "
                             f"got {local_factor.shape}")
        self.local_factor = local_factor
        self.v_ref = profile.v * self.cfg.speed_factor * local_factor
        self.ff = profile.pedal
        self.idx = 0
        self.integral = 0.0
        self.limits = pack_limits(car, tyre)
        self.mu = tyre.mu
        rho = np.linspace(0.0, 1.0, 201)
        self._mf_force = np.array([magic_formula(r, tyre.B, tyre.C, tyre.E) for r in rho])
        self._mf_rho = rho
        self._tan_peak = math.tan(math.radians(tyre.peak_slip_angle_deg))

    def _slip_steer(self, v: float, kappa: float) -> float:
        """Front minus rear slip angle (rad) the tyres need for curvature kappa at speed v.

        Each axle's utilisation (lateral force over capacity, with load transfer, from the same
        model as the speed profile) is turned into a slip angle through the Magic Formula: the
        understeer a purely kinematic steering law would leave.
        """
        fl, fo, rl, ro, fy_f, fy_r = _axle_state(v, abs(kappa), 0.0, 0.0, 0.0, 0.0, self.limits)
        angles = []
        for fy, cap in ((fy_f, fl + fo), (fy_r, rl + ro)):
            u = min(fy / cap, 1.0) if cap > 0 else 1.0
            angles.append(math.atan(float(np.interp(u, self._mf_force, self._mf_rho)) * self._tan_peak))
        return math.copysign(angles[0] - angles[1], kappa)

    # ---- geometry ----
    def _nearest(self, x: float, y: float, window: int | None = SEARCH_WINDOW) -> tuple[int, float]:
        """Index of the nearest line point (searching near the last one) and the signed lateral error."""
        m = len(self.xy)
        idx = np.arange(m) if window is None else (self.idx + np.arange(-window, window + 1)) % m
        d2 = (self.xy[idx, 0] - x) ** 2 + (self.xy[idx, 1] - y) ** 2
        i = int(idx[int(np.argmin(d2))])
        j = (i + 1) % m
        tx, ty = self.xy[j] - self.xy[i]
        norm = math.hypot(tx, ty) or 1.0
        err = (tx * (y - self.xy[i, 1]) - ty * (x - self.xy[i, 0])) / norm  # + left of the line
        return i, err

    def _point_at(self, u: float) -> np.ndarray:
        u = u % self.length
        uu = np.r_[self.u, self.length]
        k = int(np.searchsorted(uu, u, side="right") - 1)
        k = min(max(k, 0), len(self.u) - 1)
        f = (u - uu[k]) / max(uu[k + 1] - uu[k], 1e-9)
        return self.xy[k] * (1 - f) + self.xy[(k + 1) % len(self.xy)] * f

    # ---- protocol ----
    def reset(self, obs: dict, info: dict) -> None:
        x, y = info["position"][0], info["position"][1]
        self.idx, _ = self._nearest(x, y, window=None)
        self.integral = 0.0

    def __call__(self, obs: dict, info: dict) -> np.ndarray:
        cfg = self.cfg
        x, y = info["position"][0], info["position"][1]
        yaw, v = info["heading"], max(info["speed"], 1.0)
        steer_now = float(obs["proprio"][self.i_steer])
        # predict where the car will be when the command acts
        xp = x + v * math.cos(yaw) * cfg.predict_s
        yp = y + v * math.sin(yaw) * cfg.predict_s
        self.idx, err = self._nearest(xp, yp)
        u_here = self.u[self.idx]
        goal = self._point_at(u_here + max(cfg.lookahead_min_m, v * cfg.lookahead_s))
        dx, dy = goal[0] - xp, goal[1] - yp
        c, s = math.cos(yaw), math.sin(yaw)
        gx, gy = c * dx + s * dy, -s * dx + c * dy
        kappa = 2.0 * gy / max(gx * gx + gy * gy, 1e-6)
        self.integral = float(np.clip(self.integral + err * 0.1, -20.0, 20.0))
        steer = (math.atan(self.wheelbase * kappa) + cfg.slip_gain * self._slip_steer(v, kappa)
                 - cfg.kp_lateral * err - cfg.ki_lateral * self.integral)
        steer = min(max(steer, -self.lock), self.lock)
        a_steer = (steer - steer_now) / STEER_STEP_RAD
        k_line = float(self.line.curvature[self.idx])
        sliding = self._sliding(obs, v, k_line)
        brake_cap = float(np.clip(1.0 - cfg.trail_brake * v * v * abs(k_line) / (9.81 * self.mu), cfg.slide_brake, 1.0))
        return np.array([np.clip(a_steer, -1.0, 1.0), self._pedal(u_here, info["speed"], sliding, brake_cap)])

    def _sliding(self, obs: dict, v: float, kappa: float) -> bool:
        """Whether the rear is stepping out: large lateral velocity, or yawing much faster than the line."""
        pr = obs["proprio"]
        if self.i_vy is not None and abs(float(pr[self.i_vy])) > self.cfg.slide_limit * max(v, 5.0):
            return True
        r = float(pr[self.i_r])
        return abs(r) > abs(v * kappa) + self.cfg.yaw_margin

    def _pedal(self, u_here: float, speed: float, sliding: bool, brake_cap: float = 1.0) -> float:
        """Combined pedal: the lowest target speed over the preview (brake early, accelerate late)."""
        cfg = self.cfg
        ahead = u_here + np.linspace(0.0, max(speed, 1.0) * cfg.preview_s, 6)
        target = float(np.min(np.interp(ahead % self.length, np.r_[self.u, self.length],
                                        np.r_[self.v_ref, self.v_ref[0]])))
        gap = target - speed
        ff = float(self.ff[self.idx])
        if gap >= 0.0:
            cap = 0.0 if sliding else max(ff, 0.0) + cfg.throttle_margin
            pedal = min(max(ff, 0.0) + cfg.kp_throttle * gap, cap)
        elif gap > -cfg.coast_band:
            pedal = 0.0
        else:
            pedal = cfg.kp_brake * (gap + cfg.coast_band)
            pedal = max(pedal, -(cfg.slide_brake if sliding else brake_cap))
        return float(np.clip(pedal, -1.0, 1.0))
