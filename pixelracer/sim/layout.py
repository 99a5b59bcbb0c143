"""Turn a track's compact layout description into a sampled, closed centre line.

A layout is a list of pieces in driving order, starting on the start/finish line:

    - straight: 250                      # metres
    - arc: {radius: 40, angle: -90}      # degrees; positive turns left, negative right
    - arc: {radius: 40, length: 62.8, dir: right}
    - clothoid: 30                       # curvature ramps linearly from the previous
                                         # piece's end to the next piece's start
    - curve: {length: 80, k0: 0.0, k1: 0.01}   # explicit linear curvature (1/m)

The curvature along s is therefore piecewise linear; heading and position are integrated from it.
A layout must close: the end point within `CLOSE_TOL_M` of the start and the end heading within
`CLOSE_TOL_DEG` of the start heading (plus a whole number of turns). The remaining small error is
spread along the lap so the sampled line closes exactly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import DataFileError

CLOSE_TOL_M = 25.0
CLOSE_TOL_DEG = 5.0


@dataclass(frozen=True)
class CurvatureProfile:
    """Piecewise-linear curvature: knots s (m, increasing, from 0 to length) and kappa (1/m)."""

    s: np.ndarray
    kappa: np.ndarray

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def at(self, s: np.ndarray) -> np.ndarray:
        return np.interp(s, self.s, self.kappa)


def _number(source: str, field: str, value, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DataFileError(source, field, f"expected a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise DataFileError(source, field, f"must be finite, got {value!r}")
    if positive and value <= 0:
        raise DataFileError(source, field, f"must be > 0, got {value!r}")
    return value


def _arc_curvature_and_length(source: str, field: str, spec: dict) -> tuple[float, float]:
    if not isinstance(spec, dict):
        raise DataFileError(source, field, f"an arc needs {{radius, angle}} or {{radius, length, dir}}, got {spec!r}")
    radius = _number(source, f"{field}.radius", spec.get("radius"), positive=True)
    if "angle" in spec:
        angle = math.radians(_number(source, f"{field}.angle", spec["angle"]))
        if angle == 0:
            raise DataFileError(source, f"{field}.angle", "must be non-zero (use a straight)")
        return math.copysign(1.0 / radius, angle), abs(angle) * radius
    if "length" in spec:
        length = _number(source, f"{field}.length", spec["length"], positive=True)
        direction = spec.get("dir")
        if direction not in ("left", "right"):
            raise DataFileError(source, f"{field}.dir", f"must be 'left' or 'right', got {direction!r}")
        return (1.0 if direction == "left" else -1.0) / radius, length
    raise DataFileError(source, field, "an arc needs 'angle' (deg, + = left) or 'length' with 'dir'")


def curvature_profile(pieces: list, source: str = "<layout>") -> CurvatureProfile:
    """Build the piecewise-linear curvature profile of a layout description."""
    if not isinstance(pieces, list) or not pieces:
        raise DataFileError(source, "layout", "must be a non-empty list of pieces")
    # First pass: each piece as (length, k0, k1) with None where a clothoid borrows its neighbours.
    parsed: list[list] = []
    for i, piece in enumerate(pieces):
        field = f"layout[{i}]"
        kind = next((k for k in ("straight", "arc", "clothoid", "curve") if isinstance(piece, dict) and k in piece), None)
        if kind is None:
            raise DataFileError(source, field, f"unknown piece {piece!r}; allowed: straight, arc, clothoid, curve")
        spec = piece[kind]
        if kind == "straight":
            parsed.append([_number(source, f"{field}.straight", spec, positive=True), 0.0, 0.0])
        elif kind == "arc":
            k, length = _arc_curvature_and_length(source, f"{field}.arc", spec)
            parsed.append([length, k, k])
        elif kind == "clothoid":
            parsed.append([_number(source, f"{field}.clothoid", spec, positive=True), None, None])
        else:
            if not isinstance(spec, dict):
                raise DataFileError(source, f"{field}.curve", "needs {length, k0, k1}")
            parsed.append([
                _number(source, f"{field}.curve.length", spec.get("length"), positive=True),
                _number(source, f"{field}.curve.k0", spec.get("k0", 0.0)),
                _number(source, f"{field}.curve.k1", spec.get("k1", 0.0)),
            ])
    n = len(parsed)
    for i, p in enumerate(parsed):
        if p[1] is None:
            prev, nxt = parsed[(i - 1) % n], parsed[(i + 1) % n]
            if prev[2] is None or nxt[1] is None:
                raise DataFileError(source, f"layout[{i}]", "a clothoid must sit between two other pieces")
            p[1], p[2] = prev[2], nxt[1]
    s = [0.0]
    kappa = [parsed[0][1]]
    for length, k0, k1 in parsed:
        # a jump in curvature between pieces is a zero-length knot pair
        if k0 != kappa[-1]:
            s.append(s[-1])
            kappa.append(k0)
        s.append(s[-1] + length)
        kappa.append(k1)
    return CurvatureProfile(np.asarray(s), np.asarray(kappa))


def integrate_centre_line(profile: CurvatureProfile, ds: float, start_xy=(0.0, 0.0),
                          start_heading: float = 0.0, source: str = "<layout>",
                          close_tol_m: float = CLOSE_TOL_M, close_tol_deg: float = CLOSE_TOL_DEG):
    """Integrate a curvature profile into a closed centre line sampled every ~ds metres.

    Returns (s, x, y, heading, kappa), the arrays excluding the closing point (s < length).
    Raises DataFileError if the layout misses closing by more than the tolerances.
    """
    length = profile.length
    n = max(8, int(round(length / ds)))
    s = np.linspace(0.0, length, n + 1)
    # fine integration with the trapezoid rule on heading, then exact closure correction
    fine = np.linspace(0.0, length, 8 * n + 1)
    k_f = profile.at(fine)
    dsf = fine[1] - fine[0]
    psi_f = start_heading + np.r_[0.0, np.cumsum(0.5 * (k_f[1:] + k_f[:-1]) * dsf)]
    turn = psi_f[-1] - start_heading
    turns = round(turn / (2 * math.pi))
    heading_err = turn - 2 * math.pi * turns
    if abs(turns) != 1:
        raise DataFileError(source, "layout", f"total turning is {math.degrees(turn):.1f} deg; a closed lap turns +-360 deg")
    if abs(math.degrees(heading_err)) > close_tol_deg:
        raise DataFileError(source, "layout", f"does not close: end heading is off by {math.degrees(heading_err):.2f} deg "
                                              f"(tolerance {close_tol_deg} deg)")
    # spread the heading error as a constant curvature offset
    k_f = k_f - heading_err / length
    psi_f = start_heading + np.r_[0.0, np.cumsum(0.5 * (k_f[1:] + k_f[:-1]) * dsf)]
    cx = np.cos(psi_f)
    cy = np.sin(psi_f)
    x_f = start_xy[0] + np.r_[0.0, np.cumsum(0.5 * (cx[1:] + cx[:-1]) * dsf)]
    y_f = start_xy[1] + np.r_[0.0, np.cumsum(0.5 * (cy[1:] + cy[:-1]) * dsf)]
    gap = math.hypot(x_f[-1] - x_f[0], y_f[-1] - y_f[0])
    if gap > close_tol_m:
        raise DataFileError(source, "layout", f"does not close: the end is {gap:.2f} m from the start "
                                              f"(tolerance {close_tol_m} m)")
    # spread the position error linearly along the lap
    w = fine / length
    x_f -= w * (x_f[-1] - x_f[0])
    y_f -= w * (y_f[-1] - y_f[0])
    idx = np.arange(0, 8 * n + 1, 8)
    x, y, psi = x_f[idx], y_f[idx], psi_f[idx]
    # geometric curvature of the corrected line, by finite differences of the heading
    kap = profile.at(s) - heading_err / length
    return s[:-1], x[:-1], y[:-1], psi[:-1], kap[:-1]
