"""Numba kernels: per-column ray marching over the scene (see docs/render.md).

Each image column is the set of points whose camera-frame x/z ratio equals the column's tan_u: a
plane through the camera containing the camera's up axis (tilted by pitch and roll). We march
front to back along the horizontal line of that plane (corrected sideways for the height of the
ground, so roll and pitch are exact up to a one-step lag), look up track coordinates (s, n) and
ground height in the scene grid, project every sample with the full camera rotation and fill the
rows it uncovers. Steps are about one image row near the car and grow with distance.

Between two samples we test analytic crossings with the 'curtains' (walls, tree lines,
grandstands, buildings: vertical surfaces at a lateral offset n = off(s)) and with the boxes
across the track (boards, gantry, bridges, portals, lamps), so thin walls are never stepped over.
The ground colour is computed procedurally from (s, n) with a box filter as wide as the pixel's
footprint (edge lines, curb stripes, texture), which keeps distant detail from shimmering.
Pixels are written once, front to back (a per-row 'filled' flag), so nearer things occlude.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .conditions import L_AMB, L_FOG, L_FOGINV, L_HEAD, L_LAMP, L_SUN, L_SUNC, L_TUN, L_WIN, TAN_MAX, TAN_MIN
from .scene import (B_HB, B_HT, B_N0, B_N1, B_PARAM, B_S0, B_S1, B_TYPE, C_ARMCO, C_BUILDING, C_CONCRETE,
                    C_HEDGE, C_STAND, C_TREES, C_TUNNEL, C_TYRES, T_C, T_CEIL, T_LAMP, T_LAYER, T_RIB, T_RUN,
                    T_SKY, T_TANB, T_TX, T_TY, T_W, T_Z, X_BEAM, X_BOARD, X_BRIDGE, X_LAMPHEAD, X_LAMPPOST,
                    X_PORTAL, X_POST)

LAMP_SPACING = 45.0
TWO_PI = 2.0 * math.pi

# prm layout
P_ALPHA, P_TMAX, P_KMAX, P_HEADON, P_STEP, P_KMIN, P_TERRAIN, P_SEED = 0, 1, 2, 3, 4, 5, 6, 7


@njit(cache=True, fastmath=True, inline="always")
def _hash(a, b):
    h = (a * 374761393 + b * 668265263 + 1013904223) & 0xFFFFFFFF
    h = ((h ^ (h >> 13)) * 1274126177) & 0xFFFFFFFF
    return ((h ^ (h >> 16)) & 0xFFFFFF) / 16777216.0


@njit(cache=True, fastmath=True, inline="always")
def _ramp(x, w):
    v = x / w + 0.5
    return 0.0 if v < 0.0 else (1.0 if v > 1.0 else v)


@njit(cache=True, fastmath=True, inline="always")
def _sqint(x, p):
    k = math.floor(x / p)
    r = x - k * p
    return k * 0.5 * p + (r if r < 0.5 * p else 0.5 * p)


@njit(cache=True, fastmath=True, inline="always")
def _stripe(x, w, p):
    """Fraction of [x - w/2, x + w/2] on the first half of a square wave of period p."""
    if w < 1e-3:
        fr = x / p - math.floor(x / p)
        return 1.0 if fr < 0.5 else 0.0
    return (_sqint(x + 0.5 * w, p) - _sqint(x - 0.5 * w, p)) / w


@njit(cache=True, fastmath=True, inline="always")
def _wrap_ds(d, length):
    # branches instead of a float modulo (fmod is slow); |d| < 1.5 length in all uses
    if d >= 0.5 * length:
        d -= length
        if d >= 0.5 * length:
            d -= length
    elif d < -0.5 * length:
        d += length
        if d < -0.5 * length:
            d += length
    return d


@njit(cache=True, fastmath=True, inline="always")
def _row(t, dz, a1, a2, b1, b2, cy, fy):
    zc = t * a1 + dz * a2
    yc = t * b1 + dz * b2
    if zc < 1e-4:
        return -1e9 if yc > 0.0 else 1e9
    return cy - fy * yc / zc


@njit(cache=True, fastmath=True, _nrt=False)
def _grid(grid, gmeta, length, x, y):
    x0, y0, cell = gmeta[0], gmeta[1], gmeta[2]
    gw, gh = int(gmeta[3]), int(gmeta[4])
    fx = (x - x0) / cell
    fy = (y - y0) / cell
    ok = True
    ix = int(math.floor(fx))
    iy = int(math.floor(fy))
    if ix < 0 or iy < 0 or ix > gw - 2 or iy > gh - 2:
        ok = False
        ix = min(max(ix, 0), gw - 2)
        iy = min(max(iy, 0), gh - 2)
    ux = fx - ix
    uy = fy - iy
    ux = 0.0 if ux < 0.0 else (1.0 if ux > 1.0 else ux)
    uy = 0.0 if uy < 0.0 else (1.0 if uy > 1.0 else uy)
    s00 = grid[iy, ix, 0]
    d10 = _wrap_ds(grid[iy, ix + 1, 0] - s00, length)
    d01 = _wrap_ds(grid[iy + 1, ix, 0] - s00, length)
    d11 = _wrap_ds(grid[iy + 1, ix + 1, 0] - s00, length)
    w00 = (1 - ux) * (1 - uy)
    w10 = ux * (1 - uy)
    w01 = (1 - ux) * uy
    w11 = ux * uy
    lim = 3.0 * cell + 2.0
    if abs(d10) > lim or abs(d01) > lim or abs(d11) > lim:
        # a seam between two parts of the track: no interpolation across it
        jx = ix + (1 if ux > 0.5 else 0)
        jy = iy + (1 if uy > 0.5 else 0)
        s = grid[jy, jx, 0]
        n = grid[jy, jx, 1]
        ok = False
    else:
        s = s00 + w10 * d10 + w01 * d01 + w11 * d11
        if s < 0.0:
            s += length
        elif s >= length:
            s -= length
        n = (w00 * grid[iy, ix, 1] + w10 * grid[iy, ix + 1, 1] + w01 * grid[iy + 1, ix, 1]
             + w11 * grid[iy + 1, ix + 1, 1])
    h00 = grid[iy, ix, 2]
    h10 = grid[iy, ix + 1, 2]
    h01 = grid[iy + 1, ix, 2]
    h11 = grid[iy + 1, ix + 1, 2]
    h = w00 * h00 + w10 * h10 + w01 * h01 + w11 * h11
    gx = ((h10 - h00) * (1 - uy) + (h11 - h01) * uy) / cell
    gy = ((h01 - h00) * (1 - ux) + (h11 - h10) * ux) / cell
    forest = (w00 * grid[iy, ix, 3] + w10 * grid[iy, ix + 1, 3] + w01 * grid[iy + 1, ix, 3]
              + w11 * grid[iy + 1, ix + 1, 3])
    return s, n, h, gx, gy, forest, ok


@njit(cache=True, fastmath=True, inline="always")
def _idx(s, ds, ns):
    u = s / ds
    i = int(u)
    if i >= ns:
        i = ns - 1
    if i < 0:
        i = 0
    f = u - i
    j = i + 1
    if j >= ns:
        j = 0
    return i, j, f


@njit(cache=True, fastmath=True)
def _lamp_pool(s):
    d = s - LAMP_SPACING * math.floor(s / LAMP_SPACING)
    d = min(d, LAMP_SPACING - d)
    return 0.12 + 0.45 * math.exp(-d * d / 140.0)


@njit(cache=True, fastmath=True, _nrt=False)
def _light(T, i, sky_vis, diffuse, up, s, t, tu, light, prm, inside, lamp_ok=True):
    """Light colour reaching a surface: ambient + sun + lamps + headlights (+ tunnel lamps)."""
    r = sky_vis * (light[L_AMB] * up + light[L_SUNC] * diffuse)
    g = sky_vis * (light[L_AMB + 1] * up + light[L_SUNC + 1] * diffuse)
    b = sky_vis * (light[L_AMB + 2] * up + light[L_SUNC + 2] * diffuse)
    if inside:
        tl = light[L_TUN] * (0.38 + 0.15 * math.cos(s * TWO_PI / 8.0))
        r += 0.95 * tl
        g += 0.80 * tl
        b += 0.55 * tl
    elif lamp_ok and light[L_LAMP] > 0.0 and T[i, T_LAMP] > 0.0:
        lp = light[L_LAMP] * _lamp_pool(s)
        r += 0.90 * lp
        g += 0.80 * lp
        b += 0.62 * lp
    if prm[P_HEADON] > 0.0 and light[L_HEAD] > 0.0 and t > 1.5:
        hl = light[L_HEAD] * 0.8 * math.exp(-(tu / 0.45) ** 2) / (1.0 + (t / 25.0) ** 2)
        r += hl
        g += hl * 0.97
        b += hl * 0.9
    return r, g, b


@njit(cache=True, fastmath=True)
def _region_color(reg, s, n, ws, wn, fw, run, forest, terrain):
    """Albedo of one cross-section region: 0 asphalt, 1 edge line, 2 curb, 3 run-off, 4 beyond the wall."""
    if reg == 0:
        tex = 1.0
        if fw < 5.0:
            q2 = _hash(int(math.floor(s / 5.0)), int(math.floor(n / 3.0)) + 9000) - 0.5
            tex += 0.07 * q2 * (1.0 - fw / 5.0)
            if fw < 0.6:
                q = _hash(int(math.floor(s * 1.7)), int(math.floor(n * 1.7)) + 5000) - 0.5
                tex += 0.10 * q * (1.0 - fw / 0.6)
        return 0.34 * tex, 0.34 * tex, 0.36 * tex
    if reg == 1:
        return 0.88, 0.88, 0.86
    if reg == 2:
        red = _stripe(s, 0.7 * ws, 2.0)
        return red * 0.80 + (1 - red) * 0.90, red * 0.12 + (1 - red) * 0.90, red * 0.10 + (1 - red) * 0.88
    if reg == 3:
        v = 1.0
        if fw < 1.25:
            v += 0.12 * (_hash(int(math.floor(s * 0.8)), int(math.floor(n * 0.8)) + 300) - 0.5) * (1.0 - fw * 0.8)
        if run == 3:  # gravel
            return 0.72 * v, 0.63 * v, 0.47 * v
        if run == 4:  # asphalt run-off: lighter, bluish, with painted bands
            band = _stripe(s, ws, 8.0)
            return (0.46 + 0.04 * band) * v, (0.48 + 0.04 * band) * v, (0.53 + 0.06 * band) * v
        v += 0.10 * (_stripe(s, ws, 14.0) - 0.5)  # mowing stripes
        return 0.28 * v, 0.50 * v, 0.17 * v
    if terrain == 2:  # city: paved ground beyond the walls
        return 0.36, 0.35, 0.34
    return 0.30 * (1 - forest) + 0.11 * forest, 0.50 * (1 - forest) + 0.25 * forest, 0.18 * (1 - forest) + 0.09 * forest


@njit(cache=True, fastmath=True, _nrt=False)
def _ground_albedo(T, i, j, f, s, n, ws, wn, forest, terrain, length):
    """Box-filtered albedo of the ground at (s, n) for a footprint ws x wn (m)."""
    sd = 0 if n >= 0.0 else 1
    a = abs(n)
    k = i if f < 0.5 else j
    W = T[i, T_W + sd] * (1 - f) + T[j, T_W + sd] * f
    C = T[i, T_C + sd] * (1 - f) + T[j, T_C + sd] * f
    wall = T[i, T_LAYER + sd] * (1 - f) + T[j, T_LAYER + sd] * f if T[k, T_LAYER + 2 + sd] > 0 else 1e6
    run = int(T[k, T_RUN + sd] + 0.5)
    fw = max(ws, wn)
    wn2 = max(wn, 0.01)
    # region boundaries (lateral distance from the centre line)
    lo = a - 0.5 * wn2
    hi = a + 0.5 * wn2
    r = 0.0
    g = 0.0
    b = 0.0
    prev = -1e9
    for reg in range(5):
        if reg == 0:
            end = W - 0.3
        elif reg == 1:
            end = W
        elif reg == 2:
            end = W + C
        elif reg == 3:
            end = wall
        else:
            end = 1e9
        if end <= prev:
            continue
        ov = min(hi, end) - max(lo, prev)
        prev = end
        if ov <= 0.0:
            continue
        wgt = ov / wn2
        cr, cg, cb = _region_color(reg, s, n, ws, wn, fw, run, forest, terrain)
        r += wgt * cr
        g += wgt * cg
        b += wgt * cb
        if end >= hi:
            break
    # start/finish line across the track
    if a < W:
        dsl = _wrap_ds(s, length)
        if abs(dsl) < 1.0 + ws:
            cov = min(1.0, max(0.0, (min(0.35, dsl + 0.5 * ws) - max(-0.35, dsl - 0.5 * ws)) / max(ws, 1e-3)))
            r += cov * (0.92 - r)
            g += cov * (0.92 - g)
            b += cov * (0.92 - b)
    return r, g, b


@njit(cache=True, fastmath=True)
def _curtain_top(typ, H, s, ws, sd, seed):
    if typ == C_TREES:
        P = 7.0
        u = s / P + 0.37 * sd
        kk = int(math.floor(u))
        fr = u - kk
        hr = _hash(kk, sd * 7919 + seed)
        x = 2.0 * fr - 1.0
        crown = math.sqrt(max(0.0, 1.0 - x * x))
        top = H * (0.72 + 0.4 * hr) * (0.72 + 0.28 * crown)
        if hr < 0.07:
            top = 0.3 * H
        mean = H * 0.82
        att = max(0.0, 1.0 - ws / P)
        return mean + (top - mean) * att
    if typ == C_BUILDING:
        P = 24.0
        kk = int(math.floor(s / P + 0.5 * sd))
        hr = _hash(kk, sd * 104729 + seed + 11)
        top = H * (0.45 + 1.1 * hr)
        if hr < 0.1:
            top = 0.15 * H
        att = max(0.0, 1.0 - ws / P)
        return H + (top - H) * att
    return H


@njit(cache=True, fastmath=True, _nrt=False)
def _curtain_albedo(typ, s, hm, top, ws, sd, seed, light):
    """Albedo (r, g, b) and emission (er, eg, eb) of a curtain at height hm (m) above its foot."""
    er = 0.0
    eg = 0.0
    eb = 0.0
    if typ == C_CONCRETE:
        j = _stripe(s, ws, 4.0)
        v = 0.64 - 0.05 * (j < 0.06) - 0.10 * (hm < 0.12)
        if hm > top - 0.08:
            v = 0.75
        if hm < 0.3 * top:  # darker, dirtier foot
            v *= 0.8
        return v, v, v * 0.97, er, eg, eb
    if typ == C_ARMCO:
        fr = hm / max(top, 1e-3)
        if 0.42 < fr < 0.62 or 0.72 < fr < 0.92:
            return 0.74, 0.76, 0.78, er, eg, eb
        post = _stripe(s, ws, 2.0)
        v = 0.20 + 0.12 * post
        return v, v * 1.1, v * 0.9, er, eg, eb
    if typ == C_TYRES:
        band = int(hm / 0.3) % 3
        if band == 1:
            red = _stripe(s, ws, 3.0)
            return 0.85 * red + 0.9 * (1 - red), 0.15 * red + 0.9 * (1 - red), 0.12 * red + 0.9 * (1 - red), er, eg, eb
        return 0.10, 0.10, 0.11, er, eg, eb
    if typ == C_TREES:
        u = s / 7.0 + 0.37 * sd
        kk = int(math.floor(u))
        hr = _hash(kk, sd * 31 + seed + 3)
        q = _hash(int(math.floor(s * 1.2)), int(math.floor(hm * 1.2)) + 77) - 0.5
        att = max(0.0, 1.0 - ws * 1.2)
        v = 1.0 + 0.35 * q * att - 0.25 * (1.0 - hm / max(top, 1.0))
        if hm < 0.18 * top:
            return 0.17 * v, 0.14 * v, 0.09 * v, er, eg, eb
        return (0.15 + 0.08 * hr) * v, (0.30 + 0.12 * hr) * v, (0.11 + 0.04 * hr) * v, er, eg, eb
    if typ == C_HEDGE:
        return 0.15, 0.30, 0.10, er, eg, eb
    if typ == C_STAND:
        if hm > top - 1.4:
            return 0.22, 0.23, 0.26, er, eg, eb
        if hm < 2.2:
            return 0.58, 0.58, 0.56, er, eg, eb
        q = _hash(int(math.floor(s * 1.6)), int(math.floor(hm * 1.8)) + 123)
        att = max(0.0, 1.0 - ws * 1.6)
        row = _stripe(hm, 0.0, 0.9)
        seat = _stripe(s, ws, 30.0)  # blocks of blue and grey seats, speckled with spectators
        sp = att * (q - 0.5) * 0.35
        v = 1.0 - 0.15 * row
        return ((0.30 * seat + 0.58 * (1 - seat) + sp) * v, (0.38 * seat + 0.58 * (1 - seat) + 0.6 * sp) * v,
                (0.62 * seat + 0.56 * (1 - seat) + 0.3 * sp) * v, er, eg, eb)
    if typ == C_BUILDING:
        kk = int(math.floor(s / 24.0 + 0.5 * sd))
        hr = _hash(kk, sd * 57 + seed)
        tone = _hash(kk, 9)
        br = 0.42 + 0.25 * hr
        bg = br * (0.95 + 0.06 * tone)
        bb = br * (0.88 + 0.14 * _hash(kk, 17))
        if ws > 3.0:  # windows smaller than a pixel: their average
            wx = 0.5
            wy = 0.64
        else:
            wx = _stripe(s, ws, 2.8)
            wy = 1.0 if (hm - 3.3 * math.floor(hm / 3.3)) > 1.2 else 0.0
        win = wx * wy * (hm > 2.5) * (hm < top - 1.0)
        r = br * (1 - 0.55 * win)
        g = bg * (1 - 0.50 * win)
        b = bb * (1 - 0.40 * win)
        if light[L_WIN] > 0.0 and win > 0.0:
            if ws > 3.0:
                e = light[L_WIN] * win * 0.75 * 0.45
            else:
                e = light[L_WIN] * win * 0.75 * (1.0 if _hash(int(math.floor(s / 2.8)),
                                                           int(math.floor(hm / 3.3)) + kk * 13) > 0.55 else 0.0)
            er, eg, eb = e, e * 0.82, e * 0.5
        return r, g, b, er, eg, eb
    if typ == C_TUNNEL:
        if 3.2 < hm < 3.6:
            lp = _stripe(s, ws, 6.0)
            e = light[L_TUN] * lp * 0.5
            return 0.6, 0.6, 0.55, e, e * 0.85, e * 0.55
        v = 0.55 if hm < 3.2 else 0.30
        return v, v * 0.97, v * 0.9, er, eg, eb
    return 0.5, 0.5, 0.5, er, eg, eb


@njit(cache=True, fastmath=True, _nrt=False)
def _box_albedo(typ, param, fr, face, light):
    if typ == X_BOARD:
        if not face:
            return 0.3, 0.3, 0.3, 0.0, 0.0, 0.0
        # white board with 'param' dark bars (3 = 150 m, 2 = 100 m, 1 = 50 m)
        nb = int(param + 0.5)
        band = int(fr * 8.0)
        dark = (band == 1 and nb >= 1) or (band == 3 and nb >= 2) or (band == 5 and nb >= 3)
        if fr < 0.05 or fr > 0.95:
            return 0.2, 0.2, 0.25, 0.0, 0.0, 0.0
        if dark:
            return 0.1, 0.1, 0.12, 0.0, 0.0, 0.0
        return 0.92, 0.92, 0.92, 0.0, 0.0, 0.0
    if typ == X_BEAM:
        if face and 0.25 < fr < 0.75:
            return 0.90, 0.90, 0.92, 0.0, 0.0, 0.0
        return 0.15, 0.18, 0.30, 0.0, 0.0, 0.0
    if typ == X_POST or typ == X_LAMPPOST:
        return 0.35, 0.36, 0.38, 0.0, 0.0, 0.0
    if typ == X_LAMPHEAD:
        e = light[L_LAMP] * 1.5
        return 0.4, 0.4, 0.42, e, e * 0.9, e * 0.6
    if typ == X_PORTAL:
        if face:
            return 0.52, 0.51, 0.48, 0.0, 0.0, 0.0
        return 0.25, 0.25, 0.25, 0.0, 0.0, 0.0
    if typ == X_BRIDGE:
        if face:
            if fr > 0.8:
                return 0.45, 0.46, 0.50, 0.0, 0.0, 0.0
            return 0.62, 0.61, 0.58, 0.0, 0.0, 0.0
        return 0.22, 0.22, 0.22, 0.0, 0.0, 0.0
    return 0.5, 0.5, 0.5, 0.0, 0.0, 0.0


@njit(cache=True, fastmath=True, _nrt=False)
def _fog(r, g, b, t, light):
    x = t * light[L_FOGINV]
    e = 1.0 / (1.0 + x + 0.5 * x * x + 0.1667 * x * x * x)
    return (r * e + light[L_FOG] * (1 - e), g * e + light[L_FOG + 1] * (1 - e), b * e + light[L_FOG + 2] * (1 - e))


@njit(cache=True, fastmath=True)
def _sky(sky, tan_el, az):
    nel, naz = sky.shape[0], sky.shape[1]
    fe = (tan_el - TAN_MIN) / (TAN_MAX - TAN_MIN) * (nel - 1)
    if fe < 0.0:
        fe = 0.0
    if fe > nel - 1.001:
        fe = nel - 1.001
    ie = int(fe)
    ue = fe - ie
    u = az / TWO_PI
    fa = (u - math.floor(u)) * naz
    ia = int(fa)
    ua = fa - ia
    if ia >= naz:
        ia = naz - 1
    ja = ia + 1
    if ja >= naz:
        ja = 0
    r = ((sky[ie, ia, 0] * (1 - ua) + sky[ie, ja, 0] * ua) * (1 - ue)
         + (sky[ie + 1, ia, 0] * (1 - ua) + sky[ie + 1, ja, 0] * ua) * ue)
    g = ((sky[ie, ia, 1] * (1 - ua) + sky[ie, ja, 1] * ua) * (1 - ue)
         + (sky[ie + 1, ia, 1] * (1 - ua) + sky[ie + 1, ja, 1] * ua) * ue)
    b = ((sky[ie, ia, 2] * (1 - ua) + sky[ie, ja, 2] * ua) * (1 - ue)
         + (sky[ie + 1, ia, 2] * (1 - ua) + sky[ie + 1, ja, 2] * ua) * ue)
    return r, g, b


@njit(cache=True, fastmath=True)
def render_view(out, cams, cols, grid, gmeta, cgrid, cmeta, T, ds, length, boxes, box_s0, box_by1, box_s1, cum0, cum1, sky, light, prm,
                overlay):
    """Render the columns `cols` of every camera in `cams` into out (N, H, W, 3) uint8.

    overlay (H, W) uint8: 1 = mirror housing (dark frame), 3 = black (masked mirror); applied last.
    """
    ncam = cams.shape[0]
    H = out.shape[1]
    ns = T.shape[0]
    nbox = boxes.shape[0]
    filled = np.zeros(H, np.uint8)
    cbuf = np.zeros((H, 3), np.float32)
    ev_t = np.zeros(32)
    ev_kind = np.zeros(32, np.int64)
    ev_a = np.zeros(32)
    ev_dir = np.zeros(32)
    inside = np.zeros(8, np.int64)
    alpha = prm[P_ALPHA]
    tmax = prm[P_TMAX]
    kmax = prm[P_KMAX]
    kmin = prm[P_KMIN]
    step_rows = prm[P_STEP]
    terrain = int(prm[P_TERRAIN])
    seed = int(prm[P_SEED])
    hmax = gmeta[5]
    t_fine = 6.0 * gmeta[2] + 8.0   # beyond this the coarse grid (in cache) is exact enough
    sx, sy, sz = light[L_SUN], light[L_SUN + 1], light[L_SUN + 2]
    for k in range(ncam):
        px, py, pz = cams[k, 0], cams[k, 1], cams[k, 2]
        F0, F1, F2 = cams[k, 3], cams[k, 4], cams[k, 5]
        R0, R1, R2 = cams[k, 6], cams[k, 7], cams[k, 8]
        U0, U1, U2 = cams[k, 9], cams[k, 10], cams[k, 11]
        s_c, n_c, h_c, _, _, _, ok_c = _grid(grid, gmeta, length, px, py)
        ic, jc, fc = _idx(s_c, ds, ns)
        sdc = 0 if n_c >= 0 else 1
        if abs(n_c) < T[ic, T_RIB + sdc]:
            h_c = (T[ic, T_Z] * (1 - fc) + T[jc, T_Z] * fc) + n_c * (T[ic, T_TANB] * (1 - fc) + T[jc, T_TANB] * fc)
        # boxes whose s range contains the camera (under a bridge, at the gantry)
        nin = 0
        for b in range(nbox):
            d0 = _wrap_ds(s_c - boxes[b, B_S0], length)
            d1 = _wrap_ds(boxes[b, B_S1] - s_c, length)
            if d0 >= 0.0 and d1 >= 0.0 and nin < 8:
                inside[nin] = b
                nin += 1
        cam_ceil = T[ic, T_CEIL] if abs(n_c) < T[ic, T_LAYER + sdc] else 0.0
        for c in range(cols.shape[0]):
            oc = int(cols[c, 0])
            tu = cols[c, 1]
            r0 = int(cols[c, 2])
            r1 = int(cols[c, 3])
            cy = cols[c, 4]
            fy = cols[c, 5]
            if r1 <= r0:
                continue
            nux = R0 - tu * F0
            nuy = R1 - tu * F1
            nuz = R2 - tu * F2
            dx = -nuy
            dy = nux
            dn = math.sqrt(dx * dx + dy * dy)
            dx /= dn
            dy /= dn
            if dx * F0 + dy * F1 < 0.0:
                dx = -dx
                dy = -dy
            nh = math.sqrt(nux * nux + nuy * nuy)
            Nhx = nux / nh
            Nhy = nuy / nh
            kf = -nuz / nh
            a1 = dx * F0 + dy * F1
            a2 = kf * (Nhx * F0 + Nhy * F1) + F2
            b1 = dx * U0 + dy * U1
            b2 = kf * (Nhx * U0 + Nhy * U1) + U2
            for r in range(r0, r1):
                filled[r] = 0
            ybuf = r1
            ytop = r0
            # first sample distance: where the bottom row meets the ground
            tvb = (cy - r1) / fy
            ddz = F2 + tu * R2 + tvb * U2
            ddx = F0 + tu * R0 + tvb * U0
            ddy = F1 + tu * R1 + tvb * U1
            ddh = math.sqrt(ddx * ddx + ddy * ddy)
            hcam = pz - h_c
            if ddz < -1e-3 and hcam > 0.0:
                # just short of the bottom row (the first sample fills the rows below it)
                t = max(0.25, 0.97 * hcam * ddh / (-ddz))
            else:
                t = 0.5
            t_p = 0.0
            s_p, n_p, h_p, ok_p = s_c, n_c, h_c, ok_c
            row_p = 1e9
            under_p = cam_ceil > 0.0
            rc_p = -1e9
            first = True
            hid_boost = False
            pc_ok = False
            pc_r = 0.0
            pc_g = 0.0
            pc_b = 0.0
            while t < tmax:
                dzc = h_p - pz
                wx = px + t * dx + kf * dzc * Nhx
                wy = py + t * dy + kf * dzc * Nhy
                if t < t_fine:
                    s, n, h, gx, gy, forest, ok = _grid(grid, gmeta, length, wx, wy)
                else:
                    # far samples use the coarse grid: (s, n) are smooth, and it stays in cache
                    s, n, h, gx, gy, forest, ok = _grid(cgrid, cmeta, length, wx, wy)
                i, j, f = _idx(s, ds, ns)
                sd = 0 if n >= 0.0 else 1
                an = abs(n)
                if an < T[i, T_RIB + sd]:
                    h = (T[i, T_Z] * (1 - f) + T[j, T_Z] * f) + n * (T[i, T_TANB] * (1 - f) + T[j, T_TANB] * f)
                dz = h - pz
                row = _row(t, dz, a1, a2, b1, b2, cy, fy)
                step = t - t_p
                dsn = _wrap_ds(s - s_p, length)
                consistent = ok and ok_p and abs(dsn) < 1.5 * step + 4.0
                # ---- analytic crossings between the previous sample and this one ----
                ne = 0
                if consistent:
                    if (n >= 0.0) == (n_p >= 0.0):
                        ip, jp, fp = _idx(s_p, ds, ns)
                        for layer in range(3):
                            col_o = T_LAYER + 6 * layer + sd
                            kk = i if f < 0.5 else j
                            typ = T[kk, col_o + 2]
                            if typ == 0.0:
                                continue
                            oq = T[kk, col_o]
                            if an < oq - 2.0 and abs(n_p) < oq - 2.0 - abs(dsn):
                                continue
                            if an > oq + 2.0 and abs(n_p) > oq + 2.0 + abs(dsn):
                                continue
                            offc = T[i, col_o] * (1 - f) + T[j, col_o] * f
                            offp = T[ip, col_o] * (1 - fp) + T[jp, col_o] * fp
                            dp = abs(n_p) - offp
                            dc = an - offc
                            if (dp < 0.0) != (dc < 0.0) and ne < 32:
                                a = dp / (dp - dc)
                                ev_t[ne] = t_p + a * step
                                ev_kind[ne] = layer
                                ev_a[ne] = a
                                ev_dir[ne] = 1.0 if dp < 0.0 else -1.0
                                ne += 1
                    anyb = False
                    if nbox > 0 and abs(dsn) > 1e-9:
                        if dsn > 0.0:
                            ia_ = int(s_p / ds)
                            ib_ = int((s_p + dsn) / ds) + 1
                            anyb = ib_ > ns or cum0[ib_] - cum0[ia_] > 0
                        else:
                            ia_ = int((s_p + dsn) / ds)
                            ib_ = int(s_p / ds) + 1
                            anyb = ia_ < 0 or ib_ > ns or cum1[ib_] - cum1[ia_] > 0
                    if anyb:
                        if dsn > 0.0:
                            hi = s_p + dsn
                            for part in range(2):
                                if part == 0:
                                    lo_ = s_p
                                    hi_ = hi if hi < length else length
                                    base = 0.0
                                else:
                                    if hi < length:
                                        break
                                    lo_ = -1e-9
                                    hi_ = hi - length
                                    base = length
                                b = np.searchsorted(box_s0, lo_, side="right")
                                while b < nbox and box_s0[b] <= hi_ and ne < 32:
                                    a = (box_s0[b] + base - s_p) / dsn
                                    ev_t[ne] = t_p + a * step
                                    ev_kind[ne] = 100 + b
                                    ev_a[ne] = a
                                    ev_dir[ne] = 1.0
                                    ne += 1
                                    b += 1
                        else:
                            lo = s_p + dsn
                            for part in range(2):
                                if part == 0:
                                    lo_ = lo if lo >= 0.0 else 0.0
                                    hi_ = s_p
                                    base = 0.0
                                else:
                                    if lo >= 0.0:
                                        break
                                    lo_ = lo + length
                                    hi_ = length
                                    base = -length
                                b = np.searchsorted(box_s1, lo_, side="left")
                                while b < nbox and box_s1[b] < hi_ and ne < 32:
                                    bi = box_by1[b]
                                    a = (s_p - (box_s1[b] + base)) / (-dsn)
                                    ev_t[ne] = t_p + a * step
                                    ev_kind[ne] = 100 + bi
                                    ev_a[ne] = a
                                    ev_dir[ne] = -1.0
                                    ne += 1
                                    b += 1
                if first:
                    for q in range(nin):
                        if ne < 32:
                            ev_t[ne] = 0.05
                            ev_kind[ne] = 100 + inside[q]
                            ev_a[ne] = 0.0
                            ev_dir[ne] = 1.0 if dsn >= 0.0 else -1.0
                            ne += 1
                # sort events by distance (insertion sort, few events)
                for e1 in range(1, ne):
                    e2 = e1
                    while e2 > 0 and ev_t[e2 - 1] > ev_t[e2]:
                        tmp = ev_t[e2 - 1]; ev_t[e2 - 1] = ev_t[e2]; ev_t[e2] = tmp
                        tk_ = ev_kind[e2 - 1]; ev_kind[e2 - 1] = ev_kind[e2]; ev_kind[e2] = tk_
                        tmp = ev_a[e2 - 1]; ev_a[e2 - 1] = ev_a[e2]; ev_a[e2] = tmp
                        tmp = ev_dir[e2 - 1]; ev_dir[e2 - 1] = ev_dir[e2]; ev_dir[e2] = tmp
                        e2 -= 1
                dnd = (n - n_p) / step if step > 0 else 0.0
                for e in range(ne):
                    a = ev_a[e]
                    tx = ev_t[e]
                    sx_ = s_p + a * dsn
                    if sx_ < 0.0:
                        sx_ += length
                    elif sx_ >= length:
                        sx_ -= length
                    hx = h_p + a * (h - h_p)
                    nx_ = n_p + a * (n - n_p)
                    ix, jx, fx = _idx(sx_, ds, ns)
                    kind = ev_kind[e]
                    if kind < 100:
                        col_o = T_LAYER + 6 * kind + sd
                        kx = ix if fx < 0.5 else jx
                        typ = int(T[kx, col_o + 2])
                        Hh = T[kx, col_o + 4]
                        wsc = tx * alpha / max(abs(dnd), 0.03)
                        top = _curtain_top(typ, Hh, sx_, wsc, sd, seed)
                        if top <= 0.05:
                            continue
                        rt = _row(tx, hx + top - pz, a1, a2, b1, b2, cy, fy)
                        rb = _row(tx, hx - pz, a1, a2, b1, b2, cy, fy)
                        rs = int(math.ceil(rt - 0.5))
                        if rs < ytop:
                            rs = ytop
                        re = int(math.ceil(rb - 0.5))
                        if re < ybuf:
                            re = ybuf
                        if re > r1:
                            re = r1
                        if rs >= re:
                            continue
                        sg = 1.0 if sd == 0 else -1.0
                        # face normal points back toward the viewer's side
                        lx = -T[ix, T_TY]
                        ly = T[ix, T_TX]
                        nrx = -sg * ev_dir[e] * lx
                        nry = -sg * ev_dir[e] * ly
                        diff = max(0.0, nrx * sx + nry * sy)
                        if typ == C_TREES:
                            diff = 0.35 * diff + 0.25 * max(0.0, sz)
                        insd = T[kx, T_CEIL] > 0.0 and typ == C_TUNNEL
                        skyv = 1.0 if not insd else 0.0
                        lr, lg, lb = _light(T, ix, skyv, diff, 0.95, sx_, tx, tu, light, prm, insd, kind == 0)
                        inv = 1.0 / max(rb - rt, 1e-6)
                        for r in range(rs, re):
                            if filled[r]:
                                continue
                            hm = top * (rb - (r + 0.5)) * inv
                            if hm < 0.0:
                                hm = 0.0
                            ar, ag, ab, er, eg, eb = _curtain_albedo(typ, sx_, hm, top, max(wsc, top * inv), sd, seed,
                                                                     light)
                            cr, cg, cb = _fog(ar * lr + er, ag * lg + eg, ab * lb + eb, tx, light)
                            cbuf[r, 0] = cr
                            cbuf[r, 1] = cg
                            cbuf[r, 2] = cb
                            filled[r] = 1
                    else:
                        bi = kind - 100
                        pad = 0.5 * tx * alpha
                        bw = boxes[bi, B_N1] - boxes[bi, B_N0]
                        extra = max(0.0, pad - 0.5 * bw)
                        if not (boxes[bi, B_N0] - extra <= nx_ <= boxes[bi, B_N1] + extra):
                            continue
                        typ = int(boxes[bi, B_TYPE])
                        rate = abs(dsn) / step if step > 0 else 1.0
                        if rate < 0.05:
                            rate = 0.05
                        ext = _wrap_ds(boxes[bi, B_S1] - boxes[bi, B_S0], length)
                        t2 = tx + abs(ext) / rate
                        hb = hx + boxes[bi, B_HB] - pz
                        ht = hx + boxes[bi, B_HT] - pz
                        rft = _row(tx, ht, a1, a2, b1, b2, cy, fy)
                        rfb = _row(tx, hb, a1, a2, b1, b2, cy, fy)
                        rbt = _row(t2, ht, a1, a2, b1, b2, cy, fy)
                        rbb = _row(t2, hb, a1, a2, b1, b2, cy, fy)
                        lo_r = min(min(rft, rfb), min(rbt, rbb))
                        hi_r = max(max(rft, rfb), max(rbt, rbb))
                        rs = int(math.ceil(lo_r - 0.5))
                        re = int(math.ceil(hi_r - 0.5))
                        if rs < ytop:
                            rs = ytop
                        if re > r1:
                            re = r1
                        if rs >= re:
                            continue
                        diff = max(0.0, -(dx * sx + dy * sy))
                        lr, lg, lb = _light(T, ix, T[ix, T_SKY] if typ != X_BRIDGE else 1.0, diff, 0.8, sx_, tx,
                                            tu, light, prm, False)
                        inv = 1.0 / max(rfb - rft, 1e-6)
                        for r in range(rs, re):
                            if filled[r]:
                                continue
                            face = rft <= r + 0.5 <= rfb
                            fr = (rfb - (r + 0.5)) * inv
                            ar, ag, ab, er, eg, eb = _box_albedo(typ, boxes[bi, B_PARAM], fr, face, light)
                            m = 1.0 if face else 0.55
                            cr, cg, cb = _fog(ar * lr * m + er, ag * lg * m + eg, ab * lb * m + eb, tx, light)
                            cbuf[r, 0] = cr
                            cbuf[r, 1] = cg
                            cbuf[r, 2] = cb
                            filled[r] = 1
                first = False
                # advance the contiguous bounds over rows filled by spans
                while ybuf > ytop and filled[ybuf - 1]:
                    ybuf -= 1
                while ytop < ybuf and filled[ytop]:
                    ytop += 1
                # ---- ground ----
                rn = int(math.ceil(row - 0.5))
                if rn < ytop:
                    rn = ytop
                if rn < ybuf:
                    # pixel footprint along the ray (one row, at least the step) and across it
                    rowfoot = t * t / (fy * (abs(dz) + 0.05) + 1e-9)
                    fa = max(0.5 * step, min(rowfoot, 0.6 * t))
                    fl = t * alpha
                    if consistent:
                        dsd = abs(dsn) / step if step > 0 else 1.0
                        dnd2 = abs(n - n_p) / step if step > 0 else 0.0
                    else:
                        dsd = 1.0
                        dnd2 = 0.3
                    if dsd > 1.5:
                        dsd = 1.5
                    if dnd2 > 1.5:
                        dnd2 = 1.5
                    ws = dsd * fa + math.sqrt(max(0.0, 1.0 - min(dsd, 1.0) ** 2)) * fl + 0.02
                    wn = dnd2 * fa + math.sqrt(max(0.0, 1.0 - min(dnd2, 1.0) ** 2)) * fl + 0.02
                    ar, ag, ab = _ground_albedo(T, i, j, f, s, n, ws, wn, forest, terrain, length)
                    kk = i if f < 0.5 else j
                    insd = T[kk, T_CEIL] > 0.0 and an < T[kk, T_LAYER + sd]
                    skyv = T[kk, T_SKY] if an < T[kk, T_LAYER + sd] + 3.0 else 1.0
                    gnz = 1.0 / math.sqrt(1.0 + gx * gx + gy * gy)
                    diff = max(0.0, (-gx * sx - gy * sy + sz) * gnz)
                    lr, lg, lb = _light(T, i, skyv, diff, 1.0, s, t, tu, light, prm, insd)
                    cr, cg, cb = _fog(ar * lr, ag * lg, ab * lb, t, light)
                    span_r = row_p - row
                    if pc_ok and ne == 0 and span_r > 1.0:
                        # blend toward the previous sample across the rows between them
                        inv_span = 1.0 / span_r
                        for r in range(rn, ybuf):
                            if filled[r]:
                                continue
                            w = ((r + 0.5) - row) * inv_span
                            if w < 0.0:
                                w = 0.0
                            if w > 1.0:
                                w = 1.0
                            cbuf[r, 0] = cr + w * (pc_r - cr)
                            cbuf[r, 1] = cg + w * (pc_g - cg)
                            cbuf[r, 2] = cb + w * (pc_b - cb)
                            filled[r] = 1
                    else:
                        for r in range(rn, ybuf):
                            if filled[r]:
                                continue
                            cbuf[r, 0] = cr
                            cbuf[r, 1] = cg
                            cbuf[r, 2] = cb
                            filled[r] = 1
                    pc_r = cr
                    pc_g = cg
                    pc_b = cb
                    pc_ok = True
                    ybuf = rn
                    while ybuf > ytop and filled[ybuf - 1]:
                        ybuf -= 1
                else:
                    pc_ok = False
                    if t > 60.0:
                        # far and hidden behind nearer ground: a longer step (curtains and boxes
                        # in between are still found analytically)
                        hid_boost = True
                # ---- tunnel ceiling ----
                kk = i if f < 0.5 else j
                ceil = T[kk, T_CEIL]
                under = consistent and ceil > 0.0 and an < T[kk, T_LAYER + sd]
                if under:
                    rc = _row(t, h + ceil - pz, a1, a2, b1, b2, cy, fy)
                    if under_p:
                        ra = int(math.ceil(rc_p - 0.5))
                        if ra < ytop:
                            ra = ytop
                        rb_ = int(math.ceil(rc - 0.5))
                        if rb_ > ybuf:
                            rb_ = ybuf
                        if ra < rb_:
                            strip = _stripe(s, max(step, 0.05), 10.0) if an < 1.2 else 0.0
                            e = light[L_TUN] * 1.2 * strip
                            cr, cg, cb = _fog(0.16 + e, 0.16 + e * 0.9, 0.17 + e * 0.6, t, light)
                            for r in range(ra, rb_):
                                if filled[r]:
                                    continue
                                cbuf[r, 0] = cr
                                cbuf[r, 1] = cg
                                cbuf[r, 2] = cb
                                filled[r] = 1
                            while ytop < ybuf and filled[ytop]:
                                ytop += 1
                    rc_p = rc
                under_p = under
                if ytop >= ybuf:
                    break
                # nothing farther can rise above the rows still open
                if _row(t, hmax - pz, a1, a2, b1, b2, cy, fy) >= ybuf - 0.5 and not under:
                    break
                # ---- step ----
                rate = fy * (abs(dz) + 0.05) / (t * t)
                if row_p < 1e8 and step > 0.0:
                    obs = abs(row - row_p) / step
                    if obs > rate:
                        rate = obs
                dtn = step_rows / rate
                if dtn < kmin * t:
                    dtn = kmin * t
                if dtn > kmax * t:
                    dtn = kmax * t
                if hid_boost:
                    dtn = 0.6 * t
                    hid_boost = False
                t_p = t
                s_p, n_p, h_p, ok_p = s, n, h, ok
                row_p = row
                t += dtn
            # ---- sky in the rows still open ----
            if ytop < ybuf:
                # one panorama column per image column (azimuth at the middle of the open rows),
                # interpolated in elevation only; sky is (n_az, n_el, 3)
                tvm = (cy - 0.5 * (ytop + ybuf)) / fy
                axm = F0 + tu * R0 + tvm * U0
                aym = F1 + tu * R1 + tvm * U1
                u = math.atan2(aym, axm) / TWO_PI
                naz = sky.shape[0]
                nel = sky.shape[1]
                ia = int((u - math.floor(u)) * naz + 0.5)
                if ia >= naz:
                    ia -= naz
                escale = (nel - 1) / (TAN_MAX - TAN_MIN)
                for r in range(ytop, ybuf):
                    if filled[r]:
                        continue
                    tv = (cy - (r + 0.5)) / fy
                    ex = F0 + tu * R0 + tv * U0
                    ey = F1 + tu * R1 + tv * U1
                    ez = F2 + tu * R2 + tv * U2
                    fe = (ez / math.sqrt(ex * ex + ey * ey + 1e-12) - TAN_MIN) * escale
                    if fe < 0.0:
                        fe = 0.0
                    if fe > nel - 1.001:
                        fe = nel - 1.001
                    ie = int(fe)
                    ue = fe - ie
                    cbuf[r, 0] = sky[ia, ie, 0] + ue * (sky[ia, ie + 1, 0] - sky[ia, ie, 0])
                    cbuf[r, 1] = sky[ia, ie, 1] + ue * (sky[ia, ie + 1, 1] - sky[ia, ie, 1])
                    cbuf[r, 2] = sky[ia, ie, 2] + ue * (sky[ia, ie + 1, 2] - sky[ia, ie, 2])
            for r in range(r0, r1):
                for ch in range(3):
                    v = cbuf[r, ch] * 255.0 + 0.5
                    if v < 0.0:
                        v = 0.0
                    if v > 255.0:
                        v = 255.0
                    out[k, r, oc, ch] = np.uint8(v)
        # overlay: mirror housing / masked mirror
        for r in range(overlay.shape[0]):
            for cc in range(overlay.shape[1]):
                o = overlay[r, cc]
                if o == 1:
                    out[k, r, cc, 0] = 24
                    out[k, r, cc, 1] = 24
                    out[k, r, cc, 2] = 26
                elif o == 3:
                    out[k, r, cc, 0] = 0
                    out[k, r, cc, 1] = 0
                    out[k, r, cc, 2] = 0
