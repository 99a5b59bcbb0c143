"""Observation pieces: the 17 on-board values ('proprio') and the 3 x 59 course points ('course').

Course points (the critic's privileged input, after GT Sophy): the left limit, the centre line and
the right limit at the arc lengths the car would reach in 0.1 s, 0.2 s, ... 5.9 s at its current
speed (never below the env's `course_min_speed`, default `COURSE_MIN_SPEED`, so a car at standstill
still sees the road ahead), as
(x, y, z) in the car's own frame (x forward, y left, z up; rotated by yaw, pitch and roll).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..sim import state as S
from ..sim import track_kernels as tk

COURSE_POINTS = 59
COURSE_MIN_SPEED = 10.0  # m/s: the horizon at low speed is 0.1..5.9 s at 36 km/h (5.9 to 59 m)

PROPRIO_FIELDS = (
    ("velocity", ("vx", "vy", "vz")),
    ("acceleration", ("ax", "ay", "az")),
    ("angular_velocity", ("roll_rate", "pitch_rate", "yaw_rate")),
    ("controls", ("steer", "throttle", "brake")),
    ("steer_history", ("steer_t", "steer_t-1", "steer_t-2")),
    ("steer_deltas", ("delta_t", "delta_t-1")),
)


def proprio_names(include_velocity: bool = True, include_acceleration: bool = True) -> list[str]:
    """Names of the proprio entries in order, given the ablation switches."""
    names = []
    for group, fields in PROPRIO_FIELDS:
        if group == "velocity" and not include_velocity or group == "acceleration" and not include_acceleration:
            continue
        names.extend(fields)
    return names


@njit(cache=True, inline="always")
def _to_car_frame(dx, dy, dz, cy, sy, cp, sp, cr, sr):
    """World offset -> car frame (R = Rz(yaw) Ry(-pitch) Rx(roll), applied transposed)."""
    # undo yaw
    x1 = cy * dx + sy * dy
    y1 = -sy * dx + cy * dy
    z1 = dz
    # undo pitch (positive nose-up: forward axis tilted up)
    x2 = cp * x1 + sp * z1
    z2 = -sp * x1 + cp * z1
    # undo roll (positive left side up)
    y3 = cr * y1 + sr * z2
    z3 = -sr * y1 + cr * z2
    return x2, y3, z3


@njit(cache=True)
def course_points(state, geom, ds, length, horizon_s, min_speed, out):
    """Fill out (N, 531): per car 59 left, 59 centre, 59 right points (x, y, z) in the car frame."""
    n = state.shape[0]
    for i in range(n):
        st = state[i]
        v = math.sqrt(st[S.ST_VX] ** 2 + st[S.ST_VY] ** 2)
        if v < min_speed:
            v = min_speed
        cy, sy = math.cos(st[S.ST_YAW]), math.sin(st[S.ST_YAW])
        cp, sp = math.cos(st[S.ST_PITCH]), math.sin(st[S.ST_PITCH])
        cr, sr = math.cos(st[S.ST_ROLL]), math.sin(st[S.ST_ROLL])
        x0, y0, z0 = st[S.ST_X], st[S.ST_Y], st[S.ST_Z]
        for k in range(COURSE_POINTS):
            s = st[S.ST_S] + v * horizon_s * (k + 1) / COURSE_POINTS
            wl = tk.interp_col(geom, ds, length, s, tk.WIDTH_L)
            wr = tk.interp_col(geom, ds, length, s, tk.WIDTH_R)
            for line in range(3):
                lat = wl if line == 0 else (0.0 if line == 1 else -wr)
                px, py, pz = tk.frenet_to_world(geom, ds, length, s, lat)
                x, y, z = _to_car_frame(px - x0, py - y0, pz - z0, cy, sy, cp, sp, cr, sr)
                j = (line * COURSE_POINTS + k) * 3
                out[i, j] = x
                out[i, j + 1] = y
                out[i, j + 2] = z


@njit(cache=True)
def proprio_kernel(state, vz_world, steer_hist, include_velocity, include_acceleration, out):
    """Fill out (N, 17 or fewer) with the on-board values (see PROPRIO_FIELDS for the order)."""
    for i in range(state.shape[0]):
        st = state[i]
        j = 0
        if include_velocity:
            cy, sy = math.cos(st[S.ST_YAW]), math.sin(st[S.ST_YAW])
            vxw = st[S.ST_VX] * cy - st[S.ST_VY] * sy
            vyw = st[S.ST_VX] * sy + st[S.ST_VY] * cy
            x, y, z = _to_car_frame(vxw, vyw, vz_world[i], cy, sy, math.cos(st[S.ST_PITCH]),
                                    math.sin(st[S.ST_PITCH]), math.cos(st[S.ST_ROLL]), math.sin(st[S.ST_ROLL]))
            out[i, 0], out[i, 1], out[i, 2] = x, y, z
            j = 3
        if include_acceleration:
            out[i, j], out[i, j + 1], out[i, j + 2] = st[S.ST_AX], st[S.ST_AY], st[S.ST_AZ]
            j += 3
        out[i, j], out[i, j + 1], out[i, j + 2] = st[S.ST_ROLL_RATE], st[S.ST_PITCH_RATE], st[S.ST_R]
        out[i, j + 3], out[i, j + 4], out[i, j + 5] = st[S.ST_STEER], st[S.ST_THROTTLE], st[S.ST_BRAKE]
        out[i, j + 6], out[i, j + 7], out[i, j + 8] = steer_hist[i, 0], steer_hist[i, 1], steer_hist[i, 2]
        out[i, j + 9] = steer_hist[i, 0] - steer_hist[i, 1]
        out[i, j + 10] = steer_hist[i, 1] - steer_hist[i, 2]


def build_proprio(state: np.ndarray, vz_world: np.ndarray, steer_hist: np.ndarray,
                  include_velocity: bool = True, include_acceleration: bool = True) -> np.ndarray:
    """(N, 17) float32 on-board values (fewer when velocity or acceleration is left out).

    steer_hist: (N, 3) road-wheel angles of this step and the two before (rad).
    """
    width = 11 + 3 * include_velocity + 3 * include_acceleration
    out = np.empty((state.shape[0], width), dtype=np.float32)
    proprio_kernel(state, vz_world, steer_hist, include_velocity, include_acceleration, out)
    return out
