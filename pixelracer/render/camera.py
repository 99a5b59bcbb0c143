"""Camera mount, field of view, the rear-view mirror notch, and the per-car camera bases.

Car frame: x forward, y left, z up, origin at the reference point (ground level under the car's
centre). The forward camera sits at `CameraMount.position` and looks along the car's x axis,
tilted down by `pitch_deg`; the mirror camera sits near the top of the windscreen and looks
backwards. Its image is flipped left-right, like a mirror, and shown in a notch at the top centre.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit


@dataclass(frozen=True)
class CameraMount:
    """Where the cameras sit on the car and what they see.

    Defaults: eye point 1.10 m above the ground, 0.50 m ahead of the car's centre, looking 2 deg
    down; 75 deg horizontal and 46.6 deg vertical field of view (a 16:9 view, as in the game, even
    when the image is square: the paper scales 1920x1080 to 64x64). Mirror: 1.15 m up, 0.2 m
    behind the eye, 40 deg wide, showing the strip around the horizon behind the car.
    """

    position: tuple[float, float, float] = (0.50, 0.0, 1.10)
    pitch_deg: float = -2.0
    hfov_deg: float = 75.0
    vfov_deg: float = 2.0 * math.degrees(math.atan(math.tan(math.radians(37.5)) * 9.0 / 16.0))
    mirror_position: tuple[float, float, float] = (0.30, 0.0, 1.15)
    mirror_pitch_deg: float = -1.5
    mirror_hfov_deg: float = 40.0
    mirror_width: float = 0.40   # fraction of the image width
    mirror_height: float = 0.14  # fraction of the image height


@njit(cache=True)
def camera_bases(x, y, z, yaw, pitch, roll, mx, my, mz, mpitch, backward, out):
    """Camera position and axes (F forward, R right, U up) for each car into out (N, 12)."""
    for k in range(x.shape[0]):
        cy, sy = math.cos(yaw[k]), math.sin(yaw[k])
        cp, sp = math.cos(pitch[k]), math.sin(pitch[k])
        cr, sr = math.cos(roll[k]), math.sin(roll[k])
        fx, fy, fz = cy * cp, sy * cp, sp                 # car forward
        l0x, l0y, l0z = -sy, cy, 0.0                      # level left
        u0x, u0y, u0z = -cy * sp, -sy * sp, cp            # up in the pitch plane
        lx, ly, lz = cr * l0x + sr * u0x, cr * l0y + sr * u0y, cr * l0z + sr * u0z  # roll: left side up
        ux, uy, uz = fy * lz - fz * ly, fz * lx - fx * lz, fx * ly - fy * lx       # up = f x l
        px = x[k] + mx * fx + my * lx + mz * ux
        py = y[k] + mx * fy + my * ly + mz * uy
        pz = z[k] + mx * fz + my * lz + mz * uz
        if backward:
            fx, fy, fz = -fx, -fy, -fz
            lx, ly, lz = -lx, -ly, -lz
        cm, sm = math.cos(mpitch), math.sin(mpitch)
        Fx, Fy, Fz = cm * fx + sm * ux, cm * fy + sm * uy, cm * fz + sm * uz
        Ux, Uy, Uz = -sm * fx + cm * ux, -sm * fy + cm * uy, -sm * fz + cm * uz
        out[k, 0], out[k, 1], out[k, 2] = px, py, pz
        out[k, 3], out[k, 4], out[k, 5] = Fx, Fy, Fz
        out[k, 6], out[k, 7], out[k, 8] = -lx, -ly, -lz
        out[k, 9], out[k, 10], out[k, 11] = Ux, Uy, Uz


def main_columns(h: int, w: int, mount: CameraMount, notch_rows: np.ndarray | None) -> np.ndarray:
    """Column specs (W, 6) [out column, tan_u, first row, end row, cy, fy] of the forward view."""
    fx = (w / 2) / math.tan(math.radians(mount.hfov_deg) / 2)
    fy = (h / 2) / math.tan(math.radians(mount.vfov_deg) / 2)
    cols = np.zeros((w, 6))
    for j in range(w):
        cols[j] = [j, (j + 0.5 - w / 2) / fx, 0 if notch_rows is None else notch_rows[j], h, h / 2, fy]
    return cols


def mirror_layout(h: int, w: int, mount: CameraMount):
    """The notch: (housing mask (H, W) uint8 with 1 = frame, 2 = mirror glass; rows it covers per
    column; mirror column specs)."""
    mw = max(6, int(round(w * mount.mirror_width)))
    mh = max(3, int(round(h * mount.mirror_height)))
    c0 = (w - mw) // 2
    frame = max(1, int(round(w / 64)))
    mask = np.zeros((h, w), np.uint8)
    rows = np.zeros(w, np.int64)
    inner_w = mw - 2 * frame
    # the housing narrows a little toward the bottom (a notch, not a box)
    taper = max(1, int(round(mw * 0.06)))
    for j in range(c0, c0 + mw):
        dj = min(j - c0, c0 + mw - 1 - j)
        depth = mh if dj >= taper else mh - (taper - dj)
        depth = max(depth, frame + 1)
        mask[:depth, j] = 1
        rows[j] = depth
    glass = []
    fxm = (inner_w / 2) / math.tan(math.radians(mount.mirror_hfov_deg) / 2)
    # same angular pixel aspect as the main view
    fx_main = (w / 2) / math.tan(math.radians(mount.hfov_deg) / 2)
    fy_main = (h / 2) / math.tan(math.radians(mount.vfov_deg) / 2)
    fym = fxm * fy_main / fx_main
    gh_rows = mh - frame  # glass rows 0 .. mh-frame (frame at the bottom and sides)
    for j in range(c0 + frame, c0 + mw - frame):
        r1 = rows[j] - frame
        if r1 <= 0:
            continue
        mask[:r1, j] = 2
        u = (j + 0.5 - (c0 + mw / 2)) / fxm
        glass.append([j, -u, 0, r1, gh_rows / 2, fym])  # flipped: a mirror
    return mask, rows, np.array(glass, dtype=np.float64).reshape(-1, 6)
