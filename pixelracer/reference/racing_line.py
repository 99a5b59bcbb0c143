"""Minimum-curvature racing line: a bounded linear least-squares problem in the lateral offsets.

The line is a closed polygon of points p_i = c_i + n_i * u_i, where c_i are centre-line points at
equally spaced stations s_i, u_i the unit left normals and n_i the lateral offsets (+ left). Its
discrete curvature at point i is the second difference p_{i-1} - 2 p_i + p_{i+1} divided by the
squared local spacing h_i^2; the second difference is linear in n, so

    minimise  sum_i w_i |D2 p_i|^2     subject to  n_min_i <= n_i <= n_max_i

is a bounded linear least-squares problem (`scipy.optimize.lsq_linear`, sparse TRF). The weights
w_i = (h / h_i)^4 re-linearise the curvature around the previous solution (the racing line is shorter
than the centre line on the inside of corners); a few iterations converge. This is the minimum
curvature formulation of TUM's global_racetrajectory_optimization, without its spline
parametrisation. The limits are the track limits less half the car's body width and a margin.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.interpolate import CubicSpline
from scipy.optimize import lsq_linear
from scipy.sparse.linalg import spsolve

from ..sim import Track
from .solved_lines import stored_offsets

DEFAULT_STEP_M = 3.0
DEFAULT_MARGIN_M = 0.3
DEFAULT_ITERATIONS = 6


@dataclass(frozen=True)
class Path:
    """A closed path along a track with what a speed profile needs at each of its points.

    u: arc length along the path (m, from 0, increasing); length: closed length (m);
    curvature: horizontal curvature (1/m, + left); slope, vertical_curvature, banking: of the road
    under each point (dz/ds, d2z/ds2 in 1/m, rad); xy: (N, 2) world points; s: centre-line stations.
    """

    u: np.ndarray
    length: float
    xy: np.ndarray
    s: np.ndarray
    curvature: np.ndarray
    slope: np.ndarray
    vertical_curvature: np.ndarray
    banking: np.ndarray

    @property
    def ds(self) -> np.ndarray:
        """Length of the segment from each point to the next (m), closing the loop."""
        return np.diff(np.r_[self.u, self.length])


@dataclass(frozen=True)
class RacingLine(Path):
    """A racing line: a `Path` plus its lateral offsets n (m, + left) and the bounds it kept to."""

    n: np.ndarray = None
    n_min: np.ndarray = None
    n_max: np.ndarray = None
    margin: float = DEFAULT_MARGIN_M

    def offset_at(self, s) -> np.ndarray:
        """Lateral offset of the line at centre-line stations s (periodic linear interpolation)."""
        return _periodic_interp(s, self.s, self.n, self.s[0] + _track_length(self))

    def heading(self) -> np.ndarray:
        """Heading of the line at its points (rad)."""
        d = np.roll(self.xy, -1, axis=0) - np.roll(self.xy, 1, axis=0)
        return np.arctan2(d[:, 1], d[:, 0])


def _track_length(line: RacingLine) -> float:
    # stations are equally spaced: the track length is N * spacing
    return float(len(line.s) * (line.s[1] - line.s[0]))


def _periodic_interp(x, xp, fp, period_end):
    x = np.asarray(x, dtype=np.float64)
    period = period_end - xp[0]
    return np.interp(np.mod(x - xp[0], period) + xp[0], np.r_[xp, period_end], np.r_[fp, fp[0]])


def line_bounds(track: Track, s: np.ndarray, half_width: float, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """(n_min, n_max): the track limits less half the car width and the margin at stations s.

    Where the track is too narrow for the car and margin, both bounds meet at the middle.
    """
    wl, wr = track.width(s)
    hi = wl - half_width - margin
    lo = -(wr - half_width - margin)
    mid = 0.5 * (wl - wr)
    narrow = lo > hi
    return np.where(narrow, mid, lo), np.where(narrow, mid, hi)


def discrete_curvature(p: np.ndarray) -> np.ndarray:
    """Signed Menger curvature (1/m, + left) of a closed polygon at each vertex."""
    a = p - np.roll(p, 1, axis=0)
    b = np.roll(p, -1, axis=0) - p
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    denom = np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1) * np.linalg.norm(a + b, axis=1)
    return 2.0 * cross / np.maximum(denom, 1e-12)


def _local_spacing(p: np.ndarray) -> np.ndarray:
    seg = np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1)
    return 0.5 * (seg + np.roll(seg, 1))


def _curvature_jacobian(c: np.ndarray, nrm: np.ndarray, n_off: np.ndarray, eps: float = 1e-4):
    """Curvature at n_off and its sparse Jacobian d kappa_i / d n_j (j = i-1, i, i+1).

    Central differences with three colours: the offsets j = k (mod 3) are perturbed together, which
    is exact because the number of stations is a multiple of 3 and kappa_i sees only i-1, i, i+1.
    """
    m = len(c)
    kappa = discrete_curvature(c + n_off[:, None] * nrm)
    i = np.arange(m)
    rows, cols, vals = [], [], []
    for colour in range(3):
        d = np.where(i % 3 == colour, eps, 0.0)
        dk = (discrete_curvature(c + (n_off + d)[:, None] * nrm)
              - discrete_curvature(c + (n_off - d)[:, None] * nrm)) / (2.0 * eps)
        for shift in (-1, 0, 1):
            j = (i + shift) % m
            sel = j % 3 == colour
            rows.append(i[sel])
            cols.append(j[sel])
            vals.append(dk[sel])
    jac = sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(m, m))
    return kappa, jac


def box_qp(q_mat: sparse.spmatrix, q_vec: np.ndarray, lo: np.ndarray, hi: np.ndarray,
           x0: np.ndarray | None = None, max_iter: int = 200, tol: float = 1e-7) -> tuple[np.ndarray, bool]:
    """min f(x) = 0.5 x'Qx + q'x subject to lo <= x <= hi, Q sparse symmetric positive definite.

    Bertsekas' projected Newton method (1982): a Newton step on the variables not held at a bound
    (SciPy's sparse direct solver), a scaled gradient step on the others, projected on the box,
    with an Armijo search along the projection arc. It identifies the active bounds in a few
    iterations and then converges like Newton. Returns (x, converged).
    """
    q_mat = sparse.csr_matrix(q_mat)
    x = np.clip(np.zeros_like(q_vec) if x0 is None else np.asarray(x0, dtype=np.float64), lo, hi)
    scale = 1.0 / max(float(q_mat.diagonal().mean()), 1e-300)

    def f(v):
        return 0.5 * v @ (q_mat @ v) + q_vec @ v

    fx = f(x)
    for _ in range(max_iter):
        g = q_mat @ x + q_vec
        pg = x - np.clip(x - scale * g, lo, hi)
        if np.max(np.abs(pg)) < tol:
            return x, True
        eps = min(1e-3, float(np.linalg.norm(pg)))
        held = ((x <= lo + eps) & (g > 0)) | ((x >= hi - eps) & (g < 0))
        free = ~held
        d = scale * g
        if free.any():
            d[free] = spsolve(q_mat[free][:, free].tocsc(), g[free])
        alpha = 1.0
        while True:
            xn = np.clip(x - alpha * d, lo, hi)
            fn = f(xn)
            if fn <= fx - 1e-4 * (g @ (x - xn)) or alpha < 1e-10:
                break
            alpha *= 0.5
        if np.max(np.abs(xn - x)) < 1e-10:
            return xn, True
        x, fx = xn, fn
    return x, False


def _bounded_least_squares(a: sparse.spmatrix, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """min |a x - b|^2 within [lo, hi]: the active-set QP on the normal equations, with
    `scipy.optimize.lsq_linear` (slower, but never cycles) as the fallback."""
    x, ok = box_qp(a.T @ a, -(a.T @ b), lo, hi)
    if not ok:
        x = lsq_linear(a, b, bounds=(lo, hi + 1e-12), method="trf", lsmr_tol="auto", tol=1e-8).x
    return np.clip(x, lo, hi)


def _objective(c, nrm, n_off, h0):
    p = c + n_off[:, None] * nrm
    return float(np.sum(discrete_curvature(p) ** 2 * _local_spacing(p) / h0))


def solve_min_curvature(c: np.ndarray, nrm: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                        iterations: int = DEFAULT_ITERATIONS, regularisation: float = 1e-9) -> np.ndarray:
    """Offsets n minimising sum_i kappa_i^2 h_i of the polygon c + n * nrm within [lo, hi].

    Gauss-Newton: each iteration linearises the discrete curvature kappa(n) around the current
    line and solves the bounded linear least-squares problem min |W (kappa + J dn)|^2 over dn, with
    a trust region that halves when a step does not lower the true objective. `len(c)` must be a
    multiple of 3 (see `_curvature_jacobian`).
    """
    m = len(c)
    if m % 3:
        raise ValueError(f"the number of stations must be a multiple of 3, got {m}")
    h0 = float(np.mean(_local_spacing(c)))
    n_off = np.clip(np.zeros(m), lo, hi)
    best = _objective(c, nrm, n_off, h0)
    radius = float(np.max(hi - lo)) + 1.0
    reg = sparse.identity(m, format="csr") * math.sqrt(regularisation)
    for _ in range(max(1, int(iterations))):
        kappa, jac = _curvature_jacobian(c, nrm, n_off)
        w = np.sqrt(_local_spacing(c + n_off[:, None] * nrm) / h0)
        a = sparse.vstack([sparse.diags(w) @ jac, reg], format="csr")
        b = np.r_[-w * kappa, np.zeros(m)]
        while radius > 1e-3:
            step = _bounded_least_squares(a, b, np.maximum(lo - n_off, -radius), np.minimum(hi - n_off, radius))
            trial = np.clip(n_off + step, lo, hi)
            value = _objective(c, nrm, trial, h0)
            if value <= best:
                break
            radius *= 0.5
        else:
            break
        moved = float(np.max(np.abs(trial - n_off)))
        n_off, best = trial, value
        if moved < 1e-3:
            break
    return n_off


def path_from_points(track: Track, s: np.ndarray, xy: np.ndarray) -> dict:
    """Arc length, curvature (from a periodic spline through the points) and road data of a path."""
    seg = np.linalg.norm(np.roll(xy, -1, axis=0) - xy, axis=1)
    u = np.r_[0.0, np.cumsum(seg)[:-1]]
    length = float(seg.sum())
    knots = np.r_[u, length]
    spx = CubicSpline(knots, np.r_[xy[:, 0], xy[0, 0]], bc_type="periodic")
    spy = CubicSpline(knots, np.r_[xy[:, 1], xy[0, 1]], bc_type="periodic")
    dx, dy, ddx, ddy = spx(u, 1), spy(u, 1), spx(u, 2), spy(u, 2)
    kappa = (dx * ddy - dy * ddx) / np.power(dx * dx + dy * dy, 1.5)
    return {"u": u, "length": length, "xy": xy, "s": s, "curvature": kappa, "slope": track.slope(s),
            "vertical_curvature": track.vertical_curvature(s), "banking": track.banking(s)}


def centre_line_path(track: Track, step_m: float = DEFAULT_STEP_M) -> Path:
    """The track's centre line as a `Path` (for tests and comparisons)."""
    s = _stations(track, step_m)
    return Path(**path_from_points(track, s, track.sample(s)[:, :2]))


def _stations(track: Track, step_m: float) -> np.ndarray:
    m = 3 * max(6, int(round(track.length / float(step_m) / 3.0)))
    return np.arange(m) * (track.length / m)


def line_problem(track: Track, car_width: float, margin: float = DEFAULT_MARGIN_M,
                 step_m: float = DEFAULT_STEP_M) -> tuple[np.ndarray, ...]:
    """(s, c, nrm, lo, hi): the stations, centre-line points, left normals and offset bounds of the
    minimum-curvature problem of `track` for a car `car_width` metres wide (`solve_min_curvature`'s inputs)."""
    if step_m <= 0:
        raise ValueError(f"step_m must be > 0, got {step_m}")
    s = _stations(track, step_m)
    lo, hi = line_bounds(track, s, 0.5 * float(car_width), float(margin))
    return s, track.sample(s)[:, :2], track.normal(s), lo, hi


def min_curvature_line(track: Track, car_width: float, margin: float = DEFAULT_MARGIN_M,
                       step_m: float = DEFAULT_STEP_M, iterations: int = DEFAULT_ITERATIONS,
                       use_store: bool = True) -> RacingLine:
    """The minimum-curvature racing line of `track` for a car `car_width` metres wide.

    margin: extra clearance (m) between the car's side and the track limit.
    step_m: spacing of the line's stations along the centre line.
    use_store: take the offsets from the package's solved lines when they hold this exact problem
    (every shipped track with every shipped car at the defaults; `solved_lines.py` says why), so the
    line is the same on every CPU; otherwise, or with False, solve it here.
    """
    s, c, nrm, lo, hi = line_problem(track, car_width, margin, step_m)
    n_off = stored_offsets(c, nrm, lo, hi, iterations) if use_store else None
    if n_off is None:
        n_off = solve_min_curvature(c, nrm, lo, hi, iterations)
    xy = c + n_off[:, None] * nrm
    return RacingLine(**path_from_points(track, s, xy), n=n_off, n_min=lo, n_max=hi, margin=float(margin))


def line_inside_limits(track: Track, line: RacingLine, half_width: float, tol: float = 1e-6) -> bool:
    """Whether every point of the line keeps the car's body (half_width each side) inside the limits."""
    s, n, _ = track.locate(line.xy[:, 0], line.xy[:, 1])
    wl, wr = track.width(s)
    return bool(np.all(n + half_width <= wl + tol) and np.all(n - half_width >= -wr - tol))


__all__ = ["Path", "RacingLine", "min_curvature_line", "line_problem", "centre_line_path", "line_bounds", "solve_min_curvature",
           "line_inside_limits"]
