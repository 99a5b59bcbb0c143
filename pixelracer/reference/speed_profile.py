"""Quasi-steady-state speed profile along a path, from the simulator's own car and tyre model.

At each point of the path the car is in a quasi-steady state: speed v, the path's curvature, the
road's slope, vertical curvature and banking fix the lateral demand and the normal load; the
longitudinal acceleration ax is what is left. The limits (the car's g-g-v envelope) are computed
from the same parameters the dynamics use (`pixelracer/sim/dynamics.py`), not hard-coded:

- normal loads: weight times (g cos(grade) + v^2 x vertical curvature), so compressions load the
  tyres and crests unload them; aero downforce 1/2 rho ClA v^2 split by the aero balance;
  longitudinal load transfer m ax_t h / wheelbase and lateral load transfer m ay_t h split by the
  roll stiffness share over each track width, where ax_t, ay_t are the tyre-force accelerations;
- tyre capacity per wheel mu(Fz) Fz with the load sensitivity mu(Fz) = mu (1 - ls (Fz - Fz0) / Fz0)
  (floored at mu / 2, as the simulator does); each wheel is a friction circle and takes its share
  of its axle's lateral force in proportion to its capacity (both wheels of an axle reach their
  peak at the same slip); drive and partial braking torque is split equally between an axle's
  wheels, so the lighter (inner) wheel limits them;
- lateral force split between the axles by the steady yaw balance (front b / wheelbase, rear
  a / wheelbase), with the yaw moment of the limited-slip couplings (they resist the wheel-speed
  difference of a corner, which loads the front axle), gravity along the banking helping or hurting;
- traction: the driven axles (front share of the drivetrain) within their circles (traction
  control holds the driven wheels at the tyre's peak slip); braking: both axles at full pedal
  with ABS, which holds each wheel's slip ratio at ABS_SLIP_FRACTION of the peak (so straight-line
  braking reaches magic_formula(ABS_SLIP_FRACTION) of the circle), or the brake bias split at
  partial pedal, whichever is better;
- engine: the torque curve through the gear the simulator's automatic gearbox would be in
  (shift up above shift_up_rpm, down below shift_down_rpm, a torque cut of shift_time_s on each
  upshift), the final drive and the drivetrain efficiency; the rev limiter; engine and wheel
  inertia; aero drag, rolling resistance and gravity along the slope.

Passes: the cornering limit v_max(point) with ax = 0; a backward pass limited by braking; a forward
pass limited by traction and power with the gearbox state carried along. The path is closed, so
both passes run around it twice and keep the second lap (a flying lap). The lap time is the sum of
segment lengths over mean segment speeds.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..sim import Car, Tyre
from ..sim.car import (P_A, P_ABS, P_AERO_FRONT, P_B, P_BRAKE_BIAS, P_BRAKE_F, P_CDA, P_CLA, P_DOWN, P_EFF,
                       P_ENG_I, P_FINAL, P_FRONT_SHARE, P_H, P_LSD, P_MASS, P_NCURVE, P_NGEARS, P_REDLINE, P_RF, P_ROLL_FRONT,
                       P_RR, P_SHIFT_T, P_TF, P_TR, P_UP, P_WHEEL_I)
from ..sim.dynamics import ABS_SLIP_FRACTION, AIR_DENSITY, GRAVITY, magic_formula
from .racing_line import Path

V_MAX_SEARCH = 130.0   # m/s: upper end of the cornering-speed search
A_MAX_SEARCH = 60.0    # m/s^2: upper end of the acceleration searches
BISECT = 40

# packed profile parameters
(Q_M, Q_A, Q_B, Q_H, Q_TF, Q_TR, Q_CDA, Q_CLA, Q_AF, Q_ROLLF, Q_FS, Q_BIAS, Q_BRAKE, Q_ABS, Q_RDRIVE, Q_MU,
 Q_LS, Q_FZ0, Q_RRES, Q_FABS, Q_EFF, Q_FINAL, Q_REDLINE, Q_UP, Q_DOWN, Q_SHIFT_T, Q_IENG, Q_IWHEEL, Q_NGEARS,
 Q_NCURVE, Q_GRIP, Q_MLSD) = range(32)
NQ = 32


def pack_limits(car: Car, tyre: Tyre, grip: float = 1.0) -> np.ndarray:
    """The car and tyre figures the profile needs, packed for the numba kernels.

    grip: a multiplier on the tyre friction (the surface's grip; 1.0 on asphalt).
    """
    p = car.params
    q = np.zeros(NQ)
    q[Q_M], q[Q_A], q[Q_B], q[Q_H] = p[P_MASS], p[P_A], p[P_B], p[P_H]
    q[Q_TF], q[Q_TR] = p[P_TF], p[P_TR]
    q[Q_CDA], q[Q_CLA], q[Q_AF], q[Q_ROLLF] = p[P_CDA], p[P_CLA], p[P_AERO_FRONT], p[P_ROLL_FRONT]
    q[Q_FS], q[Q_BIAS], q[Q_BRAKE], q[Q_ABS] = p[P_FRONT_SHARE], p[P_BRAKE_BIAS], p[P_BRAKE_F], p[P_ABS]
    fs = p[P_FRONT_SHARE]
    q[Q_RDRIVE] = fs * p[P_RF] + (1.0 - fs) * p[P_RR]
    q[Q_MU], q[Q_LS], q[Q_FZ0], q[Q_RRES] = tyre.mu, tyre.load_sensitivity, tyre.nominal_load, tyre.rolling_resistance
    q[Q_FABS] = magic_formula(ABS_SLIP_FRACTION, tyre.B, tyre.C, tyre.E)
    q[Q_EFF], q[Q_FINAL], q[Q_REDLINE] = p[P_EFF], p[P_FINAL], p[P_REDLINE]
    q[Q_UP], q[Q_DOWN], q[Q_SHIFT_T] = p[P_UP], p[P_DOWN], p[P_SHIFT_T]
    q[Q_IENG], q[Q_IWHEEL] = p[P_ENG_I], p[P_WHEEL_I]
    q[Q_NGEARS], q[Q_NCURVE], q[Q_GRIP] = p[P_NGEARS], p[P_NCURVE], grip
    # the limited-slip couplings of the driven axles resist the wheel-speed difference of a
    # corner (v kappa t / r): a yaw moment lsd * v * kappa * t^2 / r^2 against the turn
    front_driven, rear_driven = float(fs > 0.0), float(fs < 1.0)
    q[Q_MLSD] = p[P_LSD] * (front_driven * p[P_TF] ** 2 / p[P_RF] ** 2 + rear_driven * p[P_TR] ** 2 / p[P_RR] ** 2)
    return q


@njit(cache=True, inline="always")
def _capacity(fz, q):
    """Peak tyre force mu(Fz) Fz of one wheel (N)."""
    if fz <= 0.0:
        return 0.0
    mu = q[Q_MU] * (1.0 - q[Q_LS] * (fz - q[Q_FZ0]) / q[Q_FZ0])
    if mu < 0.5 * q[Q_MU]:
        mu = 0.5 * q[Q_MU]
    return mu * q[Q_GRIP] * fz


@njit(cache=True)
def _axle_state(v, kappa, slope, vcurv, bank, fx_t, q):
    """Wheel capacities and axle lateral demands: (inner_f, outer_f, inner_r, outer_r, fy_f, fy_r)."""
    m = q[Q_M]
    a, b, h = q[Q_A], q[Q_B], q[Q_H]
    wb = a + b
    tb = math.tan(bank)
    inv_norm = 1.0 / math.sqrt(1.0 + slope * slope + tb * tb)
    gn = GRAVITY * inv_norm + v * v * vcurv
    if gn < 0.0:
        gn = 0.0
    down = 0.5 * AIR_DENSITY * v * v * q[Q_CLA]
    fy_t = m * (v * v * kappa + GRAVITY * tb * inv_norm)
    fz_f = m * gn * b / wb + down * q[Q_AF] - fx_t * h / wb
    fz_r = m * gn * a / wb + down * (1.0 - q[Q_AF]) + fx_t * h / wb
    d_lat = abs(fy_t) * h
    d_f = d_lat * q[Q_ROLLF] / q[Q_TF]
    d_r = d_lat * (1.0 - q[Q_ROLLF]) / q[Q_TR]
    m_lsd = q[Q_MLSD] * v * abs(kappa)
    return (_capacity(max(0.5 * fz_f - d_f, 0.0), q), _capacity(max(0.5 * fz_f + d_f, 0.0), q),
            _capacity(max(0.5 * fz_r - d_r, 0.0), q), _capacity(max(0.5 * fz_r + d_r, 0.0), q),
            (abs(fy_t) * b + m_lsd) / wb, abs(abs(fy_t) * a - m_lsd) / wb)


@njit(cache=True, inline="always")
def _remaining(cap, fy):
    """Longitudinal force left in a friction circle of radius cap carrying fy (negative: overloaded)."""
    r = cap * cap - fy * fy
    return math.sqrt(r) if r >= 0.0 else -math.sqrt(-r)


@njit(cache=True, inline="always")
def _equal_split(inner, outer, fy):
    """Longitudinal force an axle carries with equal torque on its two wheels, each wheel taking
    its share of fy in proportion to its capacity: limited by the lighter wheel (-1: overloaded)."""
    cap = inner + outer
    if fy > cap:
        return -1.0
    if cap <= 0.0:
        return 0.0
    u = fy / cap
    return 2.0 * min(inner, outer) * math.sqrt(1.0 - u * u)


@njit(cache=True)
def resistance(v, slope, q):
    """Drag, rolling resistance and gravity along the slope (N, positive against motion)."""
    inv_norm = 1.0 / math.sqrt(1.0 + slope * slope)
    down = 0.5 * AIR_DENSITY * v * v * q[Q_CLA]
    drag = 0.5 * AIR_DENSITY * v * v * q[Q_CDA]
    return drag + q[Q_RRES] * (q[Q_M] * GRAVITY * inv_norm + down) + q[Q_M] * GRAVITY * slope * inv_norm


@njit(cache=True)
def traction_ok(v, kappa, slope, vcurv, bank, fx_t, q):
    """Whether the driven axles can carry tyre force fx_t >= 0 together with the lateral demand.

    The drive torque is split equally between an axle's wheels (an open differential with a
    viscous coupling; traction control holds each wheel at its peak slip), so the lighter,
    inner wheel limits the axle.
    """
    fl, fo, rl, ro, fy_f, fy_r = _axle_state(v, kappa, slope, vcurv, bank, fx_t, q)
    fs = q[Q_FS]
    x_f = _equal_split(fl, fo, fy_f)
    x_r = _equal_split(rl, ro, fy_r)
    if x_f < 0.0 or x_r < 0.0:
        return False
    return fs * fx_t <= x_f + 1e-9 and (1.0 - fs) * fx_t <= x_r + 1e-9


@njit(cache=True)
def braking_ok(v, kappa, slope, vcurv, bank, fx_t, q):
    """Whether the brakes and tyres can carry a tyre braking force -fx_t >= 0 with the lateral demand.

    Partial pedal: the brake bias splits the force between the axles and each axle's two wheels
    brake equally; full pedal with ABS: each wheel is held below its peak slip on its own.
    """
    fl, fo, rl, ro, fy_f, fy_r = _axle_state(v, kappa, slope, vcurv, bank, fx_t, q)
    cap_f, cap_r = fl + fo, rl + ro
    x_f = _equal_split(fl, fo, fy_f)
    x_r = _equal_split(rl, ro, fy_r)
    if x_f < 0.0 or x_r < 0.0:
        return False
    bias = q[Q_BIAS]
    fmax = q[Q_BRAKE]
    best = min(x_f / max(bias, 1e-9), x_r / max(1.0 - bias, 1e-9), fmax)
    if q[Q_ABS] > 0.5:
        a_f = min(_remaining(cap_f, fy_f), q[Q_FABS] * cap_f, bias * fmax)
        a_r = min(_remaining(cap_r, fy_r), q[Q_FABS] * cap_r, (1.0 - bias) * fmax)
        best = max(best, a_f + a_r)
    return -fx_t <= best + 1e-9


@njit(cache=True)
def engine_force(v, gear, q, gears, curve_rpm, curve_nm):
    """Full-throttle drive force at the wheels (N) in `gear` at speed v (0 beyond the rev limiter)."""
    ratio = gears[gear] * q[Q_FINAL]
    rpm = v / q[Q_RDRIVE] * ratio * 60.0 / (2.0 * math.pi)
    if rpm >= q[Q_REDLINE]:
        return 0.0
    n = int(q[Q_NCURVE])
    if rpm <= curve_rpm[0]:
        tq = curve_nm[0]
    else:
        tq = curve_nm[n - 1]
        for k in range(1, n):
            if rpm <= curve_rpm[k]:
                f = (rpm - curve_rpm[k - 1]) / (curve_rpm[k] - curve_rpm[k - 1])
                tq = curve_nm[k - 1] + f * (curve_nm[k] - curve_nm[k - 1])
                break
    return tq * ratio * q[Q_EFF] / q[Q_RDRIVE]


@njit(cache=True)
def gear_rpm(v, gear, q, gears):
    return v / q[Q_RDRIVE] * gears[gear] * q[Q_FINAL] * 60.0 / (2.0 * math.pi)


@njit(cache=True)
def shift(v, gear, q, gears):
    """The automatic gearbox's next gear at speed v (one shift at a time, as the simulator)."""
    ng = int(q[Q_NGEARS])
    rpm = gear_rpm(v, gear, q, gears)
    if rpm > q[Q_UP] and gear < ng - 1:
        return gear + 1
    if rpm < q[Q_DOWN] and gear > 0:
        return gear - 1
    return gear


@njit(cache=True)
def corner_speed(kappa, slope, vcurv, bank, q):
    """Highest steady speed (m/s) the tyres allow at this point (ax = 0, resistances on the driven axles)."""
    if traction_ok(V_MAX_SEARCH, kappa, slope, vcurv, bank, max(resistance(V_MAX_SEARCH, slope, q), 0.0), q):
        return V_MAX_SEARCH
    lo, hi = 0.0, V_MAX_SEARCH
    for _ in range(BISECT):
        mid = 0.5 * (lo + hi)
        if traction_ok(mid, kappa, slope, vcurv, bank, max(resistance(mid, slope, q), 0.0), q):
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True)
def _largest_force(v, kappa, slope, vcurv, bank, q, braking):
    """Largest longitudinal tyre force (N, positive) the tyres carry at this point, by bisection:
    drive force on the driven axles, or braking force when `braking` (0 when the corner takes all)."""
    sign = -1.0 if braking else 1.0
    ok = braking_ok if braking else traction_ok
    if not ok(v, kappa, slope, vcurv, bank, 0.0, q):
        return 0.0
    lo, hi = 0.0, q[Q_M] * A_MAX_SEARCH
    for _ in range(BISECT):
        mid = 0.5 * (lo + hi)
        if ok(v, kappa, slope, vcurv, bank, sign * mid, q):
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True)
def max_traction_force(v, kappa, slope, vcurv, bank, q):
    """Largest tyre drive force (N) the driven axles carry at this point (0 when none is left)."""
    return _largest_force(v, kappa, slope, vcurv, bank, q, False)


@njit(cache=True)
def max_braking_force(v, kappa, slope, vcurv, bank, q):
    """Largest tyre braking force (N, positive) at this point (0 when the corner takes everything)."""
    return _largest_force(v, kappa, slope, vcurv, bank, q, True)


@njit(cache=True)
def _rotating_mass(gear, q, gears, driven):
    """Equivalent mass (kg) of the wheels and, in gear, the engine, seen at the contact patch."""
    r = q[Q_RDRIVE]
    ratio = gears[gear] * q[Q_FINAL]
    m_w = 4.0 * q[Q_IWHEEL] / (r * r)
    if driven:
        return m_w + q[Q_IENG] * ratio * ratio / (r * r)
    return m_w


@njit(cache=True)
def _initial_gear(v, q, gears):
    ng = int(q[Q_NGEARS])
    for g in range(ng):
        if gear_rpm(v, g, q, gears) < 0.5 * (q[Q_UP] + q[Q_DOWN]):
            return g
    return ng - 1


@njit(cache=True)
def _backward(vc, du, kappa, slope, vcurv, bank, q, closed):
    """Braking limit: v[k] <= sqrt(v[k+1]^2 + 2 decel(v[k+1]) du[k]), twice round a closed path."""
    n = vc.shape[0]
    vb = vc.copy()
    for _ in range(2 if closed else 1):
        for k in range(n - 1 if closed else n - 2, -1, -1):
            j = k + 1 if k + 1 < n else 0
            vj = vb[j]
            decel = (max_braking_force(vj, kappa[j], slope[j], vcurv[j], bank[j], q) + resistance(vj, slope[j], q)) / q[Q_M]
            cap = math.sqrt(vj * vj + 2.0 * max(decel, 0.0) * du[k])
            if cap < vb[k]:
                vb[k] = cap
    return vb


@njit(cache=True)
def _accel(vi, i, gear, cut, kappa, slope, vcurv, bank, q, gears, curve_rpm, curve_nm):
    """Acceleration (m/s^2) at full throttle from point i: traction, power, torque cut, resistances."""
    m = q[Q_M]
    res = resistance(vi, slope[i], q)
    if cut > 0.0:
        return -res / (m + _rotating_mass(gear, q, gears, False))
    f_grip = max_traction_force(vi, kappa[i], slope[i], vcurv[i], bank[i], q)
    f_eng = engine_force(vi, gear, q, gears, curve_rpm, curve_nm)
    a_eng = (f_eng - res) / (m + _rotating_mass(gear, q, gears, True))
    a_grip = (f_grip - res) / (m + 0.5 * _rotating_mass(gear, q, gears, False))
    return min(a_eng, a_grip)


@njit(cache=True)
def _passes(du, kappa, slope, vcurv, bank, q, gears, curve_rpm, curve_nm, v_start, closed):
    """Cornering limit, backward (braking) pass, forward pass (traction, power, gearbox).

    Returns (v, ax, gear, v_corner). A closed path runs the forward pass twice round, so the
    gearbox state and speed at the line are those of a flying lap.
    """
    n = kappa.shape[0]
    vc = np.empty(n)
    for i in range(n):
        vc[i] = corner_speed(kappa[i], slope[i], vcurv[i], bank[i], q)
    vb = _backward(vc, du, kappa, slope, vcurv, bank, q, closed)
    v = vb.copy()
    if not closed:
        v[0] = min(v_start, vb[0])
    ax = np.zeros(n)
    gear_out = np.zeros(n, dtype=np.int64)
    gear = _initial_gear(v[0], q, gears)
    cut = 0.0
    for _ in range(2 if closed else 1):
        for i in range(n if closed else n - 1):
            j = i + 1 if i + 1 < n else 0
            vi = v[i]
            new_gear = shift(vi, gear, q, gears)
            if new_gear > gear:
                cut = q[Q_SHIFT_T]
            gear = new_gear
            gear_out[i] = gear
            a = _accel(vi, i, gear, cut, kappa, slope, vcurv, bank, q, gears, curve_rpm, curve_nm)
            vn2 = vi * vi + 2.0 * a * du[i]
            vn = math.sqrt(vn2) if vn2 > 0.25 else 0.5
            if vn > vb[j]:
                vn = vb[j]
            if cut > 0.0:
                cut -= du[i] / max(0.5 * (vi + vn), 0.1)
            v[j] = vn
            ax[i] = (vn * vn - vi * vi) / (2.0 * du[i])
    if not closed:
        gear_out[n - 1] = gear
    return v, ax, gear_out, vc


@njit(cache=True)
def _pedals(v, ax, gear, slope, q, gears, curve_rpm, curve_nm):
    """Feed-forward pedal along the profile: throttle (0..1) that gives ax, or -brake (-1..0)."""
    n = v.shape[0]
    out = np.zeros(n)
    m = q[Q_M]
    for i in range(n):
        res = resistance(v[i], slope[i], q)
        if ax[i] >= 0.0:
            f_eng = engine_force(v[i], gear[i], q, gears, curve_rpm, curve_nm)
            need = (m + _rotating_mass(gear[i], q, gears, True)) * ax[i] + res
            out[i] = 1.0 if f_eng <= 0.0 else min(max(need / f_eng, 0.0), 1.0)
        else:
            need = -m * ax[i] - res
            out[i] = -min(max(need / q[Q_BRAKE], 0.0), 1.0)
    return out


@dataclass(frozen=True)
class SpeedProfile:
    """Speeds along a path: v (m/s) at each point, ax (m/s^2) from each point to the next, the
    automatic gearbox's gear (0-based), the cornering limit v_corner and the lap time (s)."""

    path: Path
    v: np.ndarray
    ax: np.ndarray
    gear: np.ndarray
    v_corner: np.ndarray
    lap_time: float
    t: np.ndarray      # time (s) at each point from the first
    pedal: np.ndarray  # feed-forward pedal: throttle (0..1) giving ax, or -brake (-1..0)

    def speed_at(self, u) -> np.ndarray:
        """Profile speed at arc lengths u along the path (periodic linear interpolation)."""
        u = np.mod(np.asarray(u, dtype=np.float64), self.path.length)
        return np.interp(u, np.r_[self.path.u, self.path.length], np.r_[self.v, self.v[0]])


def speed_profile(path: Path, car: Car, tyre: Tyre, closed: bool = True, v_start: float = 0.0,
                  grip: float = 1.0) -> SpeedProfile:
    """The quasi-steady-state speed profile of `car` on `tyre` along `path` (see the module docs).

    closed: a flying lap of a closed path; otherwise a run from the first point starting at v_start.
    """
    q = pack_limits(car, tyre, grip)
    du = path.ds
    args = (np.ascontiguousarray(du, dtype=np.float64), *(np.ascontiguousarray(a, dtype=np.float64) for a in
                                                        (path.curvature, path.slope, path.vertical_curvature,
                                                         path.banking)))
    v, ax, gear, vc = _passes(*args, q, car.gears, car.curve_rpm, car.curve_nm, float(v_start), bool(closed))
    v_next = np.roll(v, -1)
    seg_t = du / np.maximum(0.5 * (v + v_next), 1e-3)
    if not closed:
        seg_t[-1] = 0.0
    t = np.r_[0.0, np.cumsum(seg_t)[:-1]]
    pedal = _pedals(v, ax, gear, args[2], q, car.gears, car.curve_rpm, car.curve_nm)
    return SpeedProfile(path=path, v=v, ax=ax, gear=gear, v_corner=vc, lap_time=float(seg_t.sum()), t=t, pedal=pedal)


def top_speed(car: Car, tyre: Tyre) -> float:
    """Drag-limited (or rev-limited) top speed on the level (m/s): drive force = resistance."""
    q = pack_limits(car, tyre)
    best = 0.0
    for gear in range(car.n_gears):
        v = 1.0
        while v < V_MAX_SEARCH:
            if engine_force(v, gear, q, car.gears, car.curve_rpm, car.curve_nm) >= resistance(v, 0.0, q):
                best = max(best, v)
            v += 0.05
    return best
