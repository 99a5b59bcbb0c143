#!/usr/bin/env python3
"""Quick point-mass lap-time estimate on a track's centre line.

usage:
    python tools/point_mass_lap.py TRACK --mass KG (--power-kw KW | --power-ps PS [--eta E])
                                   --mu MU [--cda M2] [--crr C] [--rho KG_M3] [--ds M]

TRACK is a shipped track name or a track file (.yaml / racetrack-database .csv).

Model: a point mass on the centre line (no racing line, no load transfer, no downforce), with a
friction circle of radius mu*g shared by the lateral (v^2 kappa) and longitudinal demand, a
power limit P/v at the wheels, aerodynamic drag 0.5 rho CdA v^2, rolling resistance Crr m g and
gravity along the slope. Quasi-steady-state speed profile: the cornering limit, a forward pass
(traction and power), a backward pass (braking), over a flying lap (the profile is periodic).
Driving the centre line is slower than a racing line, so treat the figure as a rough check.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

G = 9.81
PS_TO_KW = 0.73549875


def speed_profile(kappa, slope, ds, mass, power_w, mu, cda, rho=1.2, crr=0.012, v_cap=150.0):
    """Periodic quasi-steady-state speed profile (m/s) at the samples of a closed lap.

    ds[i] is the distance from sample i to sample i + 1 (a scalar for a uniform spacing).
    """
    n = len(kappa)
    ds = np.broadcast_to(np.asarray(ds, dtype=float), (n,))
    a_grip = mu * G
    k = np.abs(kappa)
    v_lat = np.where(k > 1e-9, np.sqrt(a_grip / np.maximum(k, 1e-9)), v_cap)
    v_lim = np.minimum(v_lat, v_cap)

    def long_grip(v, i):
        lat = v * v * k[i]
        return math.sqrt(max(a_grip * a_grip - lat * lat, 0.0))

    def resist(v, i):  # deceleration from drag, rolling and slope (m/s^2)
        return (0.5 * rho * cda * v * v) / mass + crr * G + G * slope[i]

    # forward pass over two laps from the slowest corner, so the lap is periodic
    start = int(np.argmin(v_lim))
    v_f = v_lim.copy()
    v = v_lim[start]
    for step in range(2 * n):
        i = (start + step) % n
        v = min(v, v_lim[i])
        v_f[i] = v
        a = min(long_grip(v, i), power_w / (mass * max(v, 1.0))) - resist(v, i)
        v = math.sqrt(max(v * v + 2.0 * a * ds[i], 0.01))
    # backward pass (braking), again over two laps
    v_b = v_f.copy()
    v = v_f[start]
    for step in range(2 * n):
        i = (start - step) % n
        v = min(v, v_f[i])
        v_b[i] = v
        j = (i - 1) % n
        a = long_grip(v, j) + resist(v, j)  # drag and uphill slope help braking
        v = math.sqrt(max(v * v + 2.0 * max(a, 0.0) * ds[j], 0.01))
    return v_b


def min_curvature_line(track, ds=2.0, margin=1.2, iterations=4):
    """A minimum-curvature line inside the track limits (a quick stand-in for a racing line).

    Lateral offsets n(s) (+ left) that minimise the summed squared curvature, keeping `margin`
    metres (half a car plus a little) from each limit; the curvature is linearised around the
    current line and the problem re-solved a few times (a bounded quadratic programme, L-BFGS-B).
    Returns (xy points (N, 2), offsets n, s of the centre-line stations).
    """
    from scipy import sparse
    from scipy.optimize import minimize

    m = int(round(track.length / ds))
    s = np.linspace(0.0, track.length, m, endpoint=False)  # uniform spacing, also over the line
    base = track.sample(s)[:, :2]
    nrm = track.normal(s)
    wl, wr = track.width(s)
    lo_n = -(wr - margin)
    hi_n = wl - margin
    n = np.zeros(m)
    idx = np.arange(m)
    d2 = sparse.csr_matrix((np.r_[np.ones(m), -2.0 * np.ones(m), np.ones(m)],
                            (np.r_[idx, idx, idx], np.r_[(idx - 1) % m, idx, (idx + 1) % m])), shape=(m, m))
    for _ in range(iterations):
        xy = base + n[:, None] * nrm
        k, h = _curvature(xy)
        # d(kappa)/d(offset): the second difference plus kappa^2 (an offset curve's k / (1 - n k))
        a = (d2 / (h.mean() ** 2) + sparse.diags(k * k)).tocsr()
        at = a.T.tocsr()

        def fun(d):
            r = a @ d + k
            return float(r @ r), 2.0 * (at @ r)

        res = minimize(fun, np.zeros(m), jac=True, method="L-BFGS-B",
                       bounds=list(zip(lo_n - n, hi_n - n)), options={"maxiter": 3000, "ftol": 1e-12})
        n = np.clip(n + res.x, lo_n, hi_n)
    # a light smoothing removes the kinks where the line meets a limit (finite-difference spikes)
    from scipy.ndimage import gaussian_filter1d
    n = np.clip(gaussian_filter1d(n, 2.0, mode="wrap"), lo_n, hi_n)
    return base + n[:, None] * nrm, n, s


def _curvature(xy):
    """Signed curvature and forward segment lengths of a closed polyline (periodic differences)."""
    nxt, prv = np.roll(xy, -1, axis=0), np.roll(xy, 1, axis=0)
    h = np.linalg.norm(nxt - xy, axis=1)
    hb = np.linalg.norm(xy - prv, axis=1)
    a, b = xy - prv, nxt - xy
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    c = np.linalg.norm(nxt - prv, axis=1)
    return 2.0 * cross / np.maximum(h * hb * c, 1e-12), h


def lap_time(track, mass, power_w, mu, cda, rho=1.2, crr=0.012, ds=1.0, line="racing"):
    """Point-mass lap time (s) on the centre line (`line="centre"`) or a minimum-curvature line."""
    if line == "centre":
        s = np.linspace(0.0, track.length, int(round(track.length / ds)), endpoint=False)
        ds = s[1] - s[0]
        kappa, seg = track.curvature(s), np.full(len(s), ds)
    else:
        xy, _, s = min_curvature_line(track, ds=max(ds, 2.0))
        kappa, seg = _curvature(xy)
    v = speed_profile(kappa, track.slope(s), seg, mass, power_w, mu, cda, rho, crr)
    v_mid = 0.5 * (v + np.roll(v, -1))
    return float(np.sum(seg / v_mid)), s, v


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("track")
    ap.add_argument("--mass", type=float, required=True, help="kg")
    ap.add_argument("--power-kw", type=float, help="power at the wheels (kW)")
    ap.add_argument("--power-ps", type=float, help="engine power (PS), times --eta")
    ap.add_argument("--eta", type=float, default=0.985,
                    help="drivetrain efficiency for --power-ps (default 0.985: 400 PS -> 290 kW)")
    ap.add_argument("--mu", type=float, required=True, help="peak tyre friction")
    ap.add_argument("--cda", type=float, default=0.7, help="drag area (m^2)")
    ap.add_argument("--crr", type=float, default=0.012, help="rolling resistance coefficient")
    ap.add_argument("--rho", type=float, default=1.2, help="air density (kg/m^3)")
    ap.add_argument("--ds", type=float, default=1.0, help="step along the lap (m)")
    ap.add_argument("--line", choices=("racing", "centre", "both"), default="both",
                    help="minimum-curvature line inside the limits, the centre line, or both (default)")
    ap.add_argument("--profile", action="store_true", help="also print the speed every 100 m")
    a = ap.parse_args(argv)
    if (a.power_kw is None) == (a.power_ps is None):
        ap.error("give exactly one of --power-kw and --power-ps")
    power_w = 1000.0 * (a.power_kw if a.power_kw is not None else a.power_ps * PS_TO_KW * a.eta)

    from pixelracer.sim.track import load_track
    track = load_track(a.track)
    lines = ("racing", "centre") if a.line == "both" else (a.line,)
    for line in lines:
        t, s, v = lap_time(track, a.mass, power_w, a.mu, a.cda, a.rho, a.crr, a.ds, line)
        if a.profile:
            step = max(1, int(round(100 / (s[1] - s[0]))))
            for i in range(0, len(s), step):
                print(f"  s {s[i]:7.0f} m  v {3.6 * v[i]:6.1f} km/h")
        print(f"{track.name} ({line} line): {track.length:.0f} m, mass {a.mass:g} kg, {power_w / 1000:.0f} kW at the "
              f"wheels, mu {a.mu:g}, CdA {a.cda:g} m2: lap {t:.2f} s (top {3.6 * v.max():.0f} km/h, "
              f"slowest {3.6 * v.min():.0f} km/h)")


if __name__ == "__main__":
    main()
