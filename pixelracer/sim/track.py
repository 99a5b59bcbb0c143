"""Tracks: a closed 3D centre line by arc length, with track limits, curbs, run-off and walls.

Tracks are YAML files in `pixelracer/sim/data/tracks/` (see `docs/tracks.md` for the format).
`load_track(name)` returns a `Track` whose sampled arrays feed the numba kernels in
`track_kernels`; the Python methods here are convenience wrappers for users, tests, rendering and
plots. A user's own track is a file (`.yaml`, or a racetrack-database `.csv`) given by its path
wherever a track name is taken; `Track.origin` and `track_argument` are how configs record it.
"""
from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
import yaml
from scipy.interpolate import CubicSpline

from . import track_kernels as tk
from .errors import DataFileError, UnknownNameError
from .layout import curvature_profile, integrate_centre_line

SURFACE_CODES = {"asphalt": tk.SURF_ASPHALT, "curb": tk.SURF_CURB, "grass": tk.SURF_GRASS,
                 "gravel": tk.SURF_GRAVEL, "asphalt_runoff": tk.SURF_RUNOFF_ASPHALT}
RUNOFF_SURFACES = ("grass", "gravel", "asphalt_runoff")
SURFACE_NAMES = {v: k for k, v in SURFACE_CODES.items()} | {tk.SURF_WALL: "wall"}
DEFAULT_DS = 1.0
TRACK_FILE_SUFFIXES = (".yaml", ".yml", ".csv")
# what a racetrack-database CSV gets beyond its limits (Track.from_csv's defaults, load_track's)
CSV_RUNOFF, CSV_RUNOFF_WIDTH_M, CSV_CURB_WIDTH_M = "grass", 12.0, 1.0

_TRACK_DIR = "data/tracks"


@dataclass(frozen=True)
class Section:
    """A stretch [start, end) of the lap on one side (wraps over the line when end < start)."""

    start: float
    end: float
    side: str  # 'left' or 'right'
    values: dict = field(default_factory=dict)

    def mask(self, s: np.ndarray) -> np.ndarray:
        if self.start <= self.end:
            return (s >= self.start) & (s < self.end)
        return (s >= self.start) | (s < self.end)


@dataclass(frozen=True)
class Track:
    """A closed circuit sampled every `ds` metres of centre line.

    Attributes:
        name: short name (file stem).
        full_name: display name.
        length: lap length along the centre line (m).
        ds: sample spacing (m); `geom[i]` is at s = i * ds.
        geom: (N, tk.NCOL) float64 array, columns as in `track_kernels`.
        sectors: arc lengths (m) where sectors 2 and 3 start.
        clockwise: driving direction seen from above.
        meta: everything else in the file (tunnels, scenery hints, source notes), for renderers.
        origin: what `load_track` rebuilds this track from: a shipped name, or the absolute path of
            the file it was read from with the loader's defaults; None for a track built in memory
            (or read with other options), which a saved config cannot name.
    """

    name: str
    full_name: str
    length: float
    ds: float
    geom: np.ndarray
    sectors: tuple[float, float]
    clockwise: bool
    meta: dict
    origin: str | None = None

    # ---- queries (vectorised wrappers around the numba kernels) ----
    def _col(self, s, col: int) -> np.ndarray:
        s = np.asarray(s, dtype=np.float64)
        u = np.mod(s, self.length) / self.ds
        i = np.floor(u).astype(np.int64) % len(self.geom)
        f = u - np.floor(u)
        j = (i + 1) % len(self.geom)
        return self.geom[i, col] * (1.0 - f) + self.geom[j, col] * f

    def sample(self, s) -> np.ndarray:
        """Centre-line points (len(s), 3) in world coordinates (m)."""
        return np.stack([self._col(s, tk.X), self._col(s, tk.Y), self._col(s, tk.Z)], axis=-1)

    def tangent(self, s) -> np.ndarray:
        """Unit tangent (len(s), 2) in the driving direction (horizontal plane)."""
        t = np.stack([self._col(s, tk.TX), self._col(s, tk.TY)], axis=-1)
        return t / np.linalg.norm(t, axis=-1, keepdims=True)

    def normal(self, s) -> np.ndarray:
        """Unit normal (len(s), 2) pointing to the left of the driving direction."""
        t = self.tangent(s)
        return np.stack([-t[..., 1], t[..., 0]], axis=-1)

    def heading(self, s) -> np.ndarray:
        """Heading of the centre line (rad, counter-clockwise from east)."""
        t = self.tangent(s)
        return np.arctan2(t[..., 1], t[..., 0])

    def curvature(self, s) -> np.ndarray:
        """Horizontal curvature (1/m), positive for a left-hand bend."""
        return self._col(s, tk.KAPPA)

    def elevation(self, s) -> np.ndarray:
        return self._col(s, tk.Z)

    def slope(self, s) -> np.ndarray:
        """dz/ds (positive uphill)."""
        return self._col(s, tk.SLOPE)

    def vertical_curvature(self, s) -> np.ndarray:
        """d2z/ds2 (1/m): positive in a compression (dip), negative over a crest."""
        return self._col(s, tk.VCURV)

    def banking(self, s) -> np.ndarray:
        """Bank angle (rad), positive when the left side is higher."""
        return self._col(s, tk.BANK)

    def width(self, s) -> tuple[np.ndarray, np.ndarray]:
        """Distances (m) from the centre line to the left and right track limits."""
        return self._col(s, tk.WIDTH_L), self._col(s, tk.WIDTH_R)

    def outer_limits(self, s) -> tuple[np.ndarray, np.ndarray]:
        """Distances (m) from the centre line to the outer edges of the left and right curbs: a tyre
        beyond them is off the track (with no curb, the track limits)."""
        return (self._col(s, tk.WIDTH_L) + self._col(s, tk.CURB_L),
                self._col(s, tk.WIDTH_R) + self._col(s, tk.CURB_R))

    def tyre_edge_clearance(self, s, n, dpsi, xw, yw) -> np.ndarray:
        """Per car and tyre (shape (cars, tyres)), the distance (m) from each tyre's contact point to
        the outer edge of the curb on its side (negative: the tyre is off the track), as the
        simulator's tyre count places the tyres.

        s, n, dpsi: the car's track position and yaw against the centre line's heading (per car);
        xw, yw: the tyres' positions in the body frame (m, forward and left of the centre of mass)."""
        s, n, dpsi = (np.asarray(x, dtype=np.float64)[..., None] for x in (s, n, dpsi))
        xw, yw = np.asarray(xw, dtype=np.float64), np.asarray(yw, dtype=np.float64)
        sd, cd = np.sin(dpsi), np.cos(dpsi)
        n_w = n + xw * sd + yw * cd
        left, right = self.outer_limits(s + xw * cd - yw * sd)
        return np.where(n_w >= 0.0, left - n_w, right + n_w)

    def walls(self, s) -> tuple[np.ndarray, np.ndarray]:
        """Lateral offsets (m) of the left and right walls (tk.NO_WALL where there is none)."""
        return self._col(s, tk.WALL_L), self._col(s, tk.WALL_R)

    def body_wall_clearance(self, s, n, dpsi, length_m: float, width_m: float) -> np.ndarray:
        """The smallest distance (m) from a car body's four corners to a wall, per car (negative: in
        the wall; about tk.NO_WALL where there is none), as the simulator's wall contact measures it.

        s, n: the car's track position; dpsi: its yaw against the centre line's heading (rad);
        length_m, width_m: the body's size."""
        s, n, dpsi = (np.asarray(x, dtype=np.float64) for x in (s, n, dpsi))
        sd, cd = np.sin(dpsi), np.cos(dpsi)
        clearance = np.full(np.broadcast(s, n, dpsi).shape, np.inf)
        for cx in (0.5 * length_m, -0.5 * length_m):
            for cy in (0.5 * width_m, -0.5 * width_m):
                n_c = n + cx * sd + cy * cd
                wall_l, wall_r = self.walls(s + cx * cd - cy * sd)
                clearance = np.minimum(clearance, np.minimum(wall_l - n_c, wall_r + n_c))
        return clearance

    def to_world(self, s, n) -> np.ndarray:
        """World points (len, 3) of track coordinates (s, lateral offset n, + = left)."""
        s = np.asarray(s, dtype=np.float64)
        n = np.broadcast_to(np.asarray(n, dtype=np.float64), s.shape)
        p = self.sample(s)
        nrm = self.normal(s)
        z = p[..., 2] + n * np.tan(self.banking(s))
        return np.stack([p[..., 0] + n * nrm[..., 0], p[..., 1] + n * nrm[..., 1], z], axis=-1)

    def edges(self, s) -> tuple[np.ndarray, np.ndarray]:
        """World points (len, 3) of the left and right track limits at s."""
        wl, wr = self.width(s)
        return self.to_world(s, wl), self.to_world(s, -wr)

    def locate(self, x, y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World points -> (s, lateral offset, surface code) by a global search."""
        xs = np.atleast_1d(np.asarray(x, dtype=np.float64)).ravel()
        ys = np.atleast_1d(np.asarray(y, dtype=np.float64)).ravel()
        return tk.locate_many(self.geom, self.ds, self.length, xs, ys)

    def surface(self, s, n) -> np.ndarray:
        """Surface codes at track coordinates (see SURFACE_NAMES)."""
        s = np.atleast_1d(np.asarray(s, dtype=np.float64))
        n = np.broadcast_to(np.asarray(n, dtype=np.float64), s.shape)
        return np.array([tk.surface_at(self.geom, self.ds, self.length, a, b) for a, b in zip(s, n)])

    def sector_of(self, s) -> np.ndarray:
        """Sector index 0, 1 or 2 of arc lengths s."""
        s = np.mod(np.asarray(s, dtype=np.float64), self.length)
        return (s >= self.sectors[0]).astype(int) + (s >= self.sectors[1]).astype(int)

    @property
    def elevation_range(self) -> tuple[float, float]:
        z = self.geom[:, tk.Z]
        return float(z.min()), float(z.max())

    def summary(self) -> dict:
        """Key figures for `pixelracer info`."""
        zmin, zmax = self.elevation_range
        wl, wr = self.geom[:, tk.WIDTH_L], self.geom[:, tk.WIDTH_R]
        slope = self.geom[:, tk.SLOPE]
        return {"name": self.name, "full_name": self.full_name, "length_m": round(self.length, 1),
                "direction": "clockwise" if self.clockwise else "counter-clockwise",
                "elevation_min_m": round(zmin, 1), "elevation_max_m": round(zmax, 1),
                "max_grade_pct": round(100 * float(np.abs(slope).max()), 1),
                "width_min_m": round(float((wl + wr).min()), 1), "width_max_m": round(float((wl + wr).max()), 1)}

    # ---- construction ----
    @classmethod
    def from_description(cls, desc: dict, source: str = "<track>", ds: float = DEFAULT_DS) -> "Track":
        """Build a track from a parsed YAML description (see docs/tracks.md)."""
        return _build_track(desc, source, ds)

    @classmethod
    def from_file(cls, path: str | Path, ds: float = DEFAULT_DS) -> "Track":
        """Load a track file: YAML (docs/tracks.md) or racetrack-database CSV (by the `.csv` suffix)."""
        path = Path(path)
        if path.suffix.lower() == ".csv":
            return cls.from_csv(path, ds=ds)
        desc = dict(_read_track_yaml(path))
        desc.setdefault("name", path.stem)
        track = _build_track(desc, str(path), ds)
        return dataclasses.replace(track, origin=_absolute(path)) if ds == DEFAULT_DS else track

    @classmethod
    def from_csv(cls, path: str | Path, name: str | None = None, ds: float = DEFAULT_DS,
                 runoff: str = CSV_RUNOFF, runoff_width: float = CSV_RUNOFF_WIDTH_M,
                 curb_width: float = CSV_CURB_WIDTH_M) -> "Track":
        """Import a closed loop in racetrack-database format (`x_m,y_m,w_tr_right_m,w_tr_left_m`).

        The track is flat, with curbs of `curb_width` along both limits everywhere, `runoff` of
        `runoff_width` metres beyond them and a wall at the end of the run-off.
        """
        track = _track_from_centre_points(_read_racetrack_csv(Path(path)), str(path), name or Path(path).stem,
                                          ds, runoff, runoff_width, curb_width)
        defaults = (name in (None, Path(path).stem) and ds == DEFAULT_DS and runoff == CSV_RUNOFF
                    and runoff_width == CSV_RUNOFF_WIDTH_M and curb_width == CSV_CURB_WIDTH_M)
        return dataclasses.replace(track, origin=_absolute(Path(path))) if defaults else track


TRACK_YAML_EXPECTED = ("a YAML mapping of track fields (name, full_name, layout, width, elevation, curbs, "
                       "runoff, walls, ...; see docs/tracks.md)")


def _read_track_yaml(path: Path) -> dict:
    """The parsed top-level mapping of a track YAML file; DataFileError naming the file otherwise."""
    source = str(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise DataFileError(source, "<file>", "file not found") from None
    except UnicodeDecodeError as exc:
        raise DataFileError(source, "<file>", f"not UTF-8 text (byte {exc.start}: {exc.reason}); expected "
                                              f"{TRACK_YAML_EXPECTED}") from None
    try:
        desc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise DataFileError(source, "<yaml>", f"not valid YAML: {exc}") from None
    if desc is None:
        raise DataFileError(source, "<root>", f"the file is empty; expected {TRACK_YAML_EXPECTED}")
    if not isinstance(desc, dict):
        raise DataFileError(source, "<root>", f"the top level is a {type(desc).__name__}; expected "
                                              f"{TRACK_YAML_EXPECTED}")
    return desc


def _read_racetrack_csv(path: Path) -> np.ndarray:
    try:
        data = np.loadtxt(path, delimiter=",", comments="#", ndmin=2)
    except (OSError, ValueError) as exc:
        raise DataFileError(str(path), "<csv>", f"cannot read as x_m,y_m,w_tr_right_m,w_tr_left_m rows: {exc}") from None
    if data.shape[1] < 4:
        raise DataFileError(str(path), "<csv>", f"needs 4 columns x_m,y_m,w_tr_right_m,w_tr_left_m, found {data.shape[1]}")
    if len(data) < 10:
        raise DataFileError(str(path), "<csv>", f"needs at least 10 points for a closed loop, found {len(data)}")
    if not np.all(np.isfinite(data[:, :4])):
        raise DataFileError(str(path), "<csv>", "contains NaN or infinite values")
    if np.any(data[:, 2:4] <= 0):
        row = int(np.argwhere(data[:, 2:4] <= 0)[0, 0])
        raise DataFileError(str(path), f"row {row} width", "track widths must be > 0")
    return data[:, :4]


def _track_from_centre_points(data: np.ndarray, source: str, name: str, ds: float, runoff: str,
                              runoff_width: float, curb_width: float) -> "Track":
    xy = data[:, :2]
    if np.linalg.norm(xy[0] - xy[-1]) < 1e-6:
        xy, data = xy[:-1], data[:-1]
    seg = np.linalg.norm(np.diff(np.vstack([xy, xy[:1]]), axis=0), axis=1)
    if np.any(seg <= 1e-9):
        raise DataFileError(source, "<csv>", "contains repeated consecutive points")
    closing = seg[-1]
    if closing > 10 * np.median(seg) + 5.0:
        raise DataFileError(source, "<csv>", f"the loop does not close: last point is {closing:.1f} m from the first")
    s_knots = np.r_[0.0, np.cumsum(seg)]
    length = float(s_knots[-1])
    # periodic smoothing spline through the points gives tangents and curvature
    spx = CubicSpline(s_knots, np.r_[xy[:, 0], xy[0, 0]], bc_type="periodic")
    spy = CubicSpline(s_knots, np.r_[xy[:, 1], xy[0, 1]], bc_type="periodic")
    n = max(8, int(round(length / ds)))
    s = np.linspace(0.0, length, n, endpoint=False)
    x, y = spx(s), spy(s)
    dx, dy = spx(s, 1), spy(s, 1)
    ddx, ddy = spx(s, 2), spy(s, 2)
    kappa = (dx * ddy - dy * ddx) / np.power(dx * dx + dy * dy, 1.5)
    heading = np.unwrap(np.arctan2(dy, dx))
    wr = np.interp(s, s_knots, np.r_[data[:, 2], data[0, 2]])
    wl = np.interp(s, s_knots, np.r_[data[:, 3], data[0, 3]])
    # re-measure length on the resampled line for a consistent s
    pts = np.c_[x, y]
    length = float(np.linalg.norm(np.diff(np.vstack([pts, pts[:1]]), axis=0), axis=1).sum())
    desc = {"name": name, "full_name": name, "width": None,
            "curbs": [{"from": 0.0, "to": 0.0, "side": "both", "width": curb_width}],
            "runoff": {"surface": runoff, "width": runoff_width}}
    return _assemble(desc, source, length, length / n, x, y, heading, kappa, wl, wr)


def _build_track(desc: dict, source: str, ds: float) -> Track:
    if not isinstance(desc, dict):
        raise DataFileError(source, "<root>", "a track file must be a mapping")
    start = desc.get("start", {}) or {}
    heading0 = math.radians(float(start.get("heading_deg", 0.0)))
    profile = curvature_profile(desc.get("layout"), source)
    tol = desc.get("close_tolerance", {}) or {}
    s, x, y, psi, kappa = integrate_centre_line(
        profile, ds, (float(start.get("x", 0.0)), float(start.get("y", 0.0))), heading0, source,
        float(tol.get("m", 25.0)), float(tol.get("deg", 5.0)))
    length = profile.length
    n = len(s)
    ds_eff = length / n
    width = desc.get("width")
    if width is None:
        raise DataFileError(source, "width", "required: {left: m, right: m} or a list of [s, left, right]")
    wl, wr = _width_profile(width, s, length, source)
    return _assemble(desc, source, length, ds_eff, x, y, psi, kappa, wl, wr)


def _assemble(desc: dict, source: str, length: float, ds: float, x, y, psi, kappa, wl, wr) -> Track:
    n = len(x)
    s = np.arange(n) * ds
    z, slope, vcurv = _elevation_profile(desc.get("elevation"), s, length, source)
    bank = np.radians(_periodic_linear(desc.get("banking"), s, length, source, "banking", 0.0))
    curb_l, curb_r = _side_values(desc.get("curbs"), s, source, "curbs", "width", default=0.0)
    runoff_default = desc.get("runoff", {"surface": "grass", "width": 15.0})
    if not isinstance(runoff_default, dict):
        raise DataFileError(source, "runoff", "must be a mapping {surface, width, sections}")
    surf_l, surf_r, run_w_l, run_w_r = _runoff(runoff_default, s, source)
    wall_l = wl + run_w_l
    wall_r = wr + run_w_r
    _apply_wall_sections(desc.get("walls"), s, source, wall_l, wall_r, wl, wr)
    if np.any(wl <= 0) or np.any(wr <= 0):
        raise DataFileError(source, "width", "track widths must be > 0 everywhere")
    if np.any(wall_l < wl + curb_l - 1e-9) or np.any(wall_r < wr + curb_r - 1e-9):
        raise DataFileError(source, "runoff", "a wall cannot stand inside the track or its curbs (run-off width < curb width)")
    _check_drivable(kappa, wl, wr, ds, source, "layout" if "layout" in desc else "<csv>")
    geom = np.zeros((n, tk.NCOL))
    geom[:, tk.X], geom[:, tk.Y], geom[:, tk.Z] = x, y, z
    geom[:, tk.HEAD], geom[:, tk.KAPPA] = psi, kappa
    geom[:, tk.SLOPE], geom[:, tk.VCURV], geom[:, tk.BANK] = slope, vcurv, bank
    geom[:, tk.WIDTH_L], geom[:, tk.WIDTH_R] = wl, wr
    geom[:, tk.CURB_L], geom[:, tk.CURB_R] = curb_l, curb_r
    geom[:, tk.RUNOFF_L], geom[:, tk.RUNOFF_R] = surf_l, surf_r
    geom[:, tk.WALL_L], geom[:, tk.WALL_R] = wall_l, wall_r
    # chord tangents: consistent with the polyline the projection kernels use
    nxt = np.roll(np.c_[x, y], -1, axis=0)
    prv = np.roll(np.c_[x, y], 1, axis=0)
    t = nxt - prv
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    geom[:, tk.TX], geom[:, tk.TY] = t[:, 0], t[:, 1]
    sectors = desc.get("sectors") or [length / 3.0, 2.0 * length / 3.0]
    if len(sectors) != 2 or not (0 < sectors[0] < sectors[1] < length):
        raise DataFileError(source, "sectors", f"needs two increasing arc lengths inside (0, {length:.1f}), got {sectors!r}")
    turning = float(np.sum(kappa) * ds)
    meta = {k: v for k, v in desc.items() if k not in ("layout", "width", "elevation", "banking", "curbs",
                                                        "runoff", "walls", "sectors", "name", "full_name")}
    return Track(name=str(desc.get("name", Path(source).stem)), full_name=str(desc.get("full_name", desc.get("name", ""))),
                 length=float(length), ds=float(ds), geom=geom,
                 sectors=(float(sectors[0]), float(sectors[1])), clockwise=turning < 0, meta=meta)


FOLD_TOLERANCE_M = 0.5  # how far an inside track limit may run backwards (kinks in imported data)


def _check_drivable(kappa, wl, wr, ds: float, source: str, field_name: str) -> None:
    """DataFileError where a bend's radius is smaller than the half-width on its inside.

    There the inside track limit folds back on itself (its points run backwards along the lap), so
    the track cannot be driven and positions on it are ambiguous. Each stretch of samples with
    radius < inside half-width is measured by how far the limit runs backwards,
    sum((w * |kappa| - 1) * ds); up to FOLD_TOLERANCE_M per stretch is let through, for the sharp
    kinks of a few metres in imported centre lines (racetrack-database's Spa and Sochi).
    """
    kappa = np.asarray(kappa, dtype=np.float64)
    inside = np.where(kappa > 0, wl, wr)
    excess = np.abs(kappa) * inside - 1.0
    bad = excess > 0
    if not bad.any():
        return
    for start, end in _runs(bad):
        idx = np.arange(start, end) % len(kappa)
        fold = float(np.sum(excess[idx]) * ds)
        if fold <= FOLD_TOLERANCE_M:
            continue
        i = int(idx[np.argmax(excess[idx])])
        side = "left" if kappa[i] > 0 else "right"
        radius = 1.0 / abs(float(kappa[i]))
        span = f"{idx[0] * ds:.1f}-{idx[-1] * ds:.1f} m" if len(idx) > 1 else f"{idx[0] * ds:.1f} m"
        raise DataFileError(
            source, field_name,
            f"cannot be driven at {i * ds:.1f} m along the lap (stretch {span}): the turn radius there is "
            f"{radius:.1f} m, smaller than the {float(inside[i]):.1f} m half-width on the inside of the bend "
            f"({side}), so the {side} track limit folds back on itself; the radius must exceed the "
            f"half-width (widen the bend or narrow the track there)")


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index runs of True in a periodic mask (a run over the end continues past len)."""
    n = len(mask)
    if mask.all():
        return [(0, n)]
    shift = int(np.argmin(mask))          # start the scan on a False sample
    rolled = np.roll(mask, -shift)
    edges = np.diff(np.r_[0, rolled.astype(np.int8), 0])
    starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
    return [(int(a + shift), int(b + shift)) for a, b in zip(starts, ends)]


def _periodic_linear(points, s, length, source, field_name, default):
    if points is None:
        return np.full_like(s, float(default))
    if isinstance(points, (int, float)):
        return np.full_like(s, float(points))
    arr = _point_array(points, source, field_name, 2)
    order = np.argsort(arr[:, 0])
    arr = arr[order]
    ss = np.r_[arr[:, 0], arr[0, 0] + length]
    vv = np.r_[arr[:, 1], arr[0, 1]]
    return np.interp(np.where(s < arr[0, 0], s + length, s), ss, vv)


def _point_array(points, source, field_name, cols):
    try:
        arr = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError):
        raise DataFileError(source, field_name, f"must be a list of [s, value{', value' * (cols - 2)}] rows") from None
    if arr.ndim != 2 or arr.shape[1] != cols or len(arr) == 0:
        raise DataFileError(source, field_name, f"must be a list of rows with {cols} numbers each, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise DataFileError(source, field_name, "contains NaN or infinite values")
    return arr


def _width_profile(width, s, length, source):
    if isinstance(width, dict):
        try:
            left, right = float(width["left"]), float(width["right"])
        except (KeyError, TypeError, ValueError):
            raise DataFileError(source, "width", "needs numeric 'left' and 'right' (m)") from None
        if left <= 0 or right <= 0:
            raise DataFileError(source, "width", f"left and right must be > 0, got {left}, {right}")
        return np.full_like(s, left), np.full_like(s, right)
    arr = _point_array(width, source, "width", 3)
    if np.any(arr[:, 1:] <= 0):
        raise DataFileError(source, "width", "widths must be > 0")
    if np.any(arr[:, 0] < 0) or np.any(arr[:, 0] > length):
        raise DataFileError(source, "width", f"s values must lie in [0, {length:.1f}]")
    wl = _periodic_linear(arr[:, [0, 1]].tolist(), s, length, source, "width", 0.0)
    wr = _periodic_linear(arr[:, [0, 2]].tolist(), s, length, source, "width", 0.0)
    return wl, wr


def _elevation_profile(points, s, length, source):
    """Smooth periodic elevation z(s) with its first and second derivatives."""
    if points is None:
        zero = np.zeros_like(s)
        return zero, zero.copy(), zero.copy()
    arr = _point_array(points, source, "elevation", 2)
    arr = arr[np.argsort(arr[:, 0])]
    if np.any(np.diff(arr[:, 0]) <= 0):
        raise DataFileError(source, "elevation", "s values must be distinct")
    if arr[0, 0] < 0 or arr[-1, 0] >= length:
        raise DataFileError(source, "elevation", f"s values must lie in [0, {length:.1f})")
    if len(arr) < 3:
        return np.full_like(s, arr[0, 1]), np.zeros_like(s), np.zeros_like(s)
    knots = np.r_[arr[:, 0], arr[0, 0] + length]
    vals = np.r_[arr[:, 1], arr[0, 1]]
    spline = CubicSpline(knots, vals, bc_type="periodic")
    ss = np.where(s < arr[0, 0], s + length, s)
    return spline(ss), spline(ss, 1), spline(ss, 2)


def _sections(entries, source, field_name, length=None):
    """Parse a list of {from, to, side, ...} entries into Sections (side 'both' expands)."""
    out = []
    if entries is None:
        return out
    if not isinstance(entries, list):
        raise DataFileError(source, field_name, "must be a list of {from, to, side, ...}")
    for i, e in enumerate(entries):
        f = f"{field_name}[{i}]"
        if not isinstance(e, dict) or "from" not in e or "to" not in e:
            raise DataFileError(source, f, "needs 'from' and 'to' (m along the lap)")
        side = e.get("side", "both")
        if side not in ("left", "right", "both"):
            raise DataFileError(source, f"{f}.side", f"must be left, right or both, got {side!r}")
        vals = {k: v for k, v in e.items() if k not in ("from", "to", "side")}
        start, end = float(e["from"]), float(e["to"])
        if start == end:  # the whole lap
            start, end = 0.0, math.inf
        for sd in (("left", "right") if side == "both" else (side,)):
            out.append(Section(start, end, sd, vals))
    return out


def _side_values(entries, s, source, field_name, key, default):
    left = np.full_like(s, default)
    right = np.full_like(s, default)
    for sec in _sections(entries, source, field_name):
        try:
            v = float(sec.values[key])
        except (KeyError, TypeError, ValueError):
            raise DataFileError(source, field_name, f"each entry needs a numeric '{key}'") from None
        if v < 0:
            raise DataFileError(source, f"{field_name}.{key}", f"must be >= 0, got {v}")
        (left if sec.side == "left" else right)[sec.mask(s)] = v
    return left, right


def _runoff(spec, s, source):
    surface = spec.get("surface", "grass")
    width = spec.get("width", 15.0)
    if surface not in RUNOFF_SURFACES:
        raise DataFileError(source, "runoff.surface", f"unknown surface {surface!r}; allowed: {', '.join(RUNOFF_SURFACES)}")
    width = float(width)
    if width <= 0:
        raise DataFileError(source, "runoff.width", f"must be > 0, got {width}")
    code = SURFACE_CODES[surface]
    surf_l = np.full_like(s, code)
    surf_r = np.full_like(s, code)
    w_l = np.full_like(s, width)
    w_r = np.full_like(s, width)
    for sec in _sections(spec.get("sections"), source, "runoff.sections"):
        m = sec.mask(s)
        if "surface" in sec.values:
            name = sec.values["surface"]
            if name not in RUNOFF_SURFACES:
                raise DataFileError(source, "runoff.sections.surface", f"unknown surface {name!r}; allowed: {', '.join(RUNOFF_SURFACES)}")
            (surf_l if sec.side == "left" else surf_r)[m] = SURFACE_CODES[name]
        if "width" in sec.values:
            v = float(sec.values["width"])
            if v <= 0:
                raise DataFileError(source, "runoff.sections.width", f"must be > 0, got {v}")
            (w_l if sec.side == "left" else w_r)[m] = v
    return surf_l, surf_r, w_l, w_r


def _apply_wall_sections(entries, s, source, wall_l, wall_r, wl, wr):
    """Wall sections override the default wall (at the end of the run-off).

    Each entry: {from, to, side, offset} with offset (m) beyond the track limit, or `none: true`
    for no wall there.
    """
    for sec in _sections(entries, source, "walls"):
        m = sec.mask(s)
        target, base = (wall_l, wl) if sec.side == "left" else (wall_r, wr)
        if sec.values.get("none"):
            target[m] = tk.NO_WALL
            continue
        try:
            off = float(sec.values["offset"])
        except (KeyError, TypeError, ValueError):
            raise DataFileError(source, "walls", "each entry needs a numeric 'offset' (m beyond the limit) or 'none: true'") from None
        if off < 0:
            raise DataFileError(source, "walls.offset", f"must be >= 0, got {off}")
        target[m] = base[m] + off


# ---- registry ----
def track_names() -> list[str]:
    """Names of the tracks shipped with the package."""
    folder = resources.files("pixelracer.sim").joinpath(_TRACK_DIR)
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


_CACHE: dict[tuple, Track] = {}


def _absolute(path: Path) -> str:
    """The absolute, normalised form of a path (relative to the working directory now)."""
    return os.path.abspath(os.path.expanduser(str(path)))


def track_file(spec: str) -> Path | None:
    """The file a track argument names (absolute), or None when it is a name rather than a path.

    A path is anything ending in .yaml, .yml or .csv, or containing a path separator."""
    seps = {"/", os.sep} | ({os.altsep} if os.altsep else set())
    if Path(spec).suffix.lower() in TRACK_FILE_SUFFIXES or any(c in spec for c in seps):
        return Path(_absolute(Path(spec)))
    return None


def _missing_file(path: Path, given: str) -> DataFileError:
    given_note = "" if given == str(path) else f" (given as {given!r})"
    return DataFileError(str(path), "<file>", f"track file not found{given_note}; a track is a shipped name "
                                              f"({', '.join(track_names())}) or the path of a .yaml or "
                                              "racetrack-database .csv file (configs record it by absolute path: "
                                              "it must stay where it was)")


def _check_suffix(path: Path) -> None:
    """DataFileError unless path ends in one of TRACK_FILE_SUFFIXES."""
    if path.suffix.lower() not in TRACK_FILE_SUFFIXES:
        raise DataFileError(str(path), "<file>", f"not a track file: expected a .yaml, .yml or racetrack-database "
                                                 f".csv file, got {repr(path.suffix) if path.suffix else 'no suffix'}")


def track_argument(track: "str | os.PathLike | Track") -> "str | Track":
    """What a config records for a track: a shipped name as it is, a file path made absolute (a
    DataFileError when the file is not there), a `Track` by its `origin` (the Track itself when it
    was built in memory)."""
    if isinstance(track, Track):
        return track.origin or track
    if isinstance(track, os.PathLike):
        track = os.fspath(track)
    if not isinstance(track, str):
        raise TypeError(f"a track is a name, a file path or a Track, got {type(track).__name__}")
    path = track_file(track)
    if path is None:
        return track
    if not path.is_file():
        raise _missing_file(path, track)
    _check_suffix(path)
    return str(path)


def load_track(name: "str | os.PathLike | Track", ds: float = DEFAULT_DS) -> Track:
    """Load a shipped track by name, or any track file by path (.yaml or racetrack-database .csv).

    A `Track` is returned as it is, so every caller takes a name, a path or a Track alike. Files are
    cached by absolute path and modification time (an edited file is read again)."""
    if isinstance(name, Track):
        return name
    name = os.fspath(name)
    path = track_file(name)
    if path is not None:
        return _load_track_file(path, name, ds)
    key = (name, ds)
    if key not in _CACHE:
        names = track_names()
        if name not in names:
            raise UnknownNameError("track", name, names)
        ref = resources.files("pixelracer.sim").joinpath(f"{_TRACK_DIR}/{name}.yaml")
        with resources.as_file(ref) as p:
            _CACHE[key] = dataclasses.replace(Track.from_file(p, ds=ds), origin=name if ds == DEFAULT_DS else None)
    return _CACHE[key]


def _load_track_file(path: Path, given: str, ds: float) -> Track:
    """A track file by absolute path, cached by path, modification time and ds."""
    try:
        mtime = path.stat().st_mtime_ns
    except FileNotFoundError:
        raise _missing_file(path, given) from None
    _check_suffix(path)
    key = (str(path), mtime, ds)
    if key not in _CACHE:
        _CACHE[key] = Track.from_file(path, ds=ds)
    return _CACHE[key]
