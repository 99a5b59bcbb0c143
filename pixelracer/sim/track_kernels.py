"""Numba kernels over a track's sampled geometry.

A track is stored as one float64 array `geom` of shape (N, NCOL), sampled every `ds` metres along
the centre line (row i at s = i * ds, the lap closing from row N-1 back to row 0). Columns are the
constants below. Lateral offset n is measured from the centre line, positive to the left of the
driving direction.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

X, Y, Z, HEAD, KAPPA, SLOPE, VCURV, BANK = 0, 1, 2, 3, 4, 5, 6, 7
WIDTH_L, WIDTH_R, CURB_L, CURB_R, RUNOFF_L, RUNOFF_R, WALL_L, WALL_R = 8, 9, 10, 11, 12, 13, 14, 15
TX, TY = 16, 17
NCOL = 18

SURF_ASPHALT, SURF_CURB, SURF_GRASS, SURF_GRAVEL, SURF_RUNOFF_ASPHALT, SURF_WALL = 0, 1, 2, 3, 4, 5

NO_WALL = 1.0e6  # wall offset meaning "no wall on this side"


@njit(cache=True)
def wrap_s(s, length):
    """s folded into [0, length)."""
    r = s % length
    if r < 0.0:
        r += length
    if r >= length:
        r -= length
    return r


@njit(cache=True)
def wrap_ds(ds, length):
    """A difference of s folded into [-length/2, length/2)."""
    return (ds + 0.5 * length) % length - 0.5 * length


@njit(cache=True, inline="always")
def sample_index(n, ds, length, s):
    """Rows (i, j) around arc length s and the fraction f of the way from i to j (wraps)."""
    u = wrap_s(s, length) / ds
    i = int(u)
    if i >= n:
        i = n - 1
    j = i + 1
    if j >= n:
        j = 0
    return i, j, u - i


@njit(cache=True)
def interp_col(geom, ds, length, s, col):
    """Linear interpolation of one geometry column at arc length s (wraps around the lap)."""
    i, j, f = sample_index(geom.shape[0], ds, length, s)
    return geom[i, col] * (1.0 - f) + geom[j, col] * f


@njit(cache=True)
def _project_on_segment(geom, ds, i, x, y):
    """Squared distance, s and signed offset of (x, y) projected on segment i -> i+1."""
    n = geom.shape[0]
    j = i + 1 if i + 1 < n else 0
    ax, ay = geom[i, X], geom[i, Y]
    ex, ey = geom[j, X] - ax, geom[j, Y] - ay
    seg2 = ex * ex + ey * ey
    px, py = x - ax, y - ay
    t = (px * ex + py * ey) / seg2 if seg2 > 0.0 else 0.0
    if t < 0.0:
        t = 0.0
    elif t > 1.0:
        t = 1.0
    qx, qy = px - t * ex, py - t * ey
    d2 = qx * qx + qy * qy
    seg = math.sqrt(seg2) if seg2 > 0.0 else 1.0
    lateral = (ex * py - ey * px) / seg  # cross product: + means left of the direction
    return d2, (i + t) * ds, lateral


@njit(cache=True)
def locate_window(geom, ds, length, x, y, s_hint, window_m):
    """Project (x, y) on the centre line, searching +-window_m around s_hint.

    Returns (s, n, d2) with d2 the squared distance to the nearest centre-line point found.
    """
    n = geom.shape[0]
    i0 = int(wrap_s(s_hint, length) / ds)
    w = int(window_m / ds) + 1
    if 2 * w + 1 >= n:
        return locate_global(geom, ds, length, x, y)
    best_d2, best_s, best_n = 1e300, 0.0, 0.0
    for k in range(-w, w + 1):
        i = (i0 + k) % n
        d2, s, lat = _project_on_segment(geom, ds, i, x, y)
        if d2 < best_d2:
            best_d2, best_s, best_n = d2, s, lat
    return wrap_s(best_s, length), best_n, best_d2


@njit(cache=True)
def locate_global(geom, ds, length, x, y):
    """Project (x, y) on the whole centre line: (s, n, d2)."""
    n = geom.shape[0]
    best_d2, best_s, best_n = 1e300, 0.0, 0.0
    for i in range(n):
        d2, s, lat = _project_on_segment(geom, ds, i, x, y)
        if d2 < best_d2:
            best_d2, best_s, best_n = d2, s, lat
    return wrap_s(best_s, length), best_n, best_d2


@njit(cache=True)
def locate(geom, ds, length, x, y, s_hint, window_m):
    """Windowed projection with a global fallback when the local answer is implausible.

    The local search follows a car along the lap cheaply; it is redone over the whole lap when the
    point lies farther from the centre line than anything on the track (beyond the walls plus a
    margin), which only happens for a teleported car or a bad hint.
    """
    s, lat, d2 = locate_window(geom, ds, length, x, y, s_hint, window_m)
    lim = interp_col(geom, ds, length, s, WALL_L if lat > 0.0 else WALL_R)
    if lim > 200.0:
        lim = 200.0
    if abs(lat) > lim + 20.0:
        return locate_global(geom, ds, length, x, y)
    return s, lat, d2


@njit(cache=True, inline="always")
def side_profile(geom, ds, length, s, lat):
    """(limit width, curb width, run-off surface code, wall offset, |lat|) on lat's side at s."""
    i, j, f = sample_index(geom.shape[0], ds, length, s)
    if lat >= 0.0:
        cw, cc, cr, cwall, d = WIDTH_L, CURB_L, RUNOFF_L, WALL_L, lat
    else:
        cw, cc, cr, cwall, d = WIDTH_R, CURB_R, RUNOFF_R, WALL_R, -lat
    g = 1.0 - f
    return (geom[i, cw] * g + geom[j, cw] * f, geom[i, cc] * g + geom[j, cc] * f,
            geom[i, cr] if f < 0.5 else geom[j, cr], geom[i, cwall] * g + geom[j, cwall] * f, d)


@njit(cache=True)
def surface_at(geom, ds, length, s, lat):
    """Surface code at track coordinates (s, n)."""
    w, c, runoff, wall, d = side_profile(geom, ds, length, s, lat)
    if d <= w:
        return SURF_ASPHALT
    if d <= w + c:
        return SURF_CURB
    if d < wall:
        return int(runoff + 0.5)
    return SURF_WALL


@njit(cache=True)
def height_at(geom, ds, length, s, lat):
    """Ground height at (s, n): centre-line elevation plus banking."""
    z = interp_col(geom, ds, length, s, Z)
    bank = interp_col(geom, ds, length, s, BANK)
    return z + lat * math.tan(bank)


@njit(cache=True)
def frenet_to_world(geom, ds, length, s, lat):
    """World (x, y, z) of track coordinates (s, n)."""
    x = interp_col(geom, ds, length, s, X)
    y = interp_col(geom, ds, length, s, Y)
    tx = interp_col(geom, ds, length, s, TX)
    ty = interp_col(geom, ds, length, s, TY)
    norm = math.sqrt(tx * tx + ty * ty)
    tx /= norm
    ty /= norm
    return x - lat * ty, y + lat * tx, height_at(geom, ds, length, s, lat)


@njit(cache=True)
def locate_many(geom, ds, length, xs, ys):
    """Global projection for arrays of points: (s, n, surface) arrays."""
    m = xs.shape[0]
    s_out = np.empty(m)
    n_out = np.empty(m)
    surf = np.empty(m, dtype=np.int64)
    for k in range(m):
        s, lat, _ = locate_global(geom, ds, length, xs[k], ys[k])
        s_out[k] = s
        n_out[k] = lat
        surf[k] = surface_at(geom, ds, length, s, lat)
    return s_out, n_out, surf
