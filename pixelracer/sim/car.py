"""Cars and tyre compounds: YAML data files -> validated parameters -> packed arrays for numba.

Cars live in `pixelracer/sim/data/cars/NAME.yaml`, tyre compounds in `data/tyres.yaml`, surfaces in
`data/surfaces.yaml`. Every field is documented in `docs/cars.md`; values that are not published
figures are listed under each car's `estimates`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from .errors import DataFileError, UnknownNameError

MAX_GEARS = 8
MAX_CURVE = 16
LAYOUTS = {"RWD": 0, "FWD": 1, "AWD": 2}

# ---- indices into the packed car parameter vector (see `pack`) ----
(P_MASS, P_A, P_B, P_H, P_TF, P_TR, P_IZ, P_LEN, P_WID, P_IDLE, P_REDLINE, P_ENG_I, P_ENG_BRAKE,
 P_FINAL, P_EFF, P_SHIFT_T, P_UP, P_DOWN, P_NGEARS, P_LAYOUT, P_FRONT_SHARE, P_LSD, P_BRAKE_F,
 P_BRAKE_BIAS, P_ABS, P_LOCK, P_CDA, P_CLA, P_AERO_FRONT, P_RF, P_RR, P_WHEEL_I, P_ROLL_FRONT,
 P_LOAD_LAG, P_NCURVE, P_TCS) = range(36)
NPARAM = 36

# ---- indices into the packed tyre vector ----
T_MU, T_B, T_C, T_E, T_KP, T_AP, T_LS, T_FZ0, T_RR = range(9)
NTYRE = 9

# ---- surfaces table columns ----
S_GRIP, S_ROLL, S_DRAG = range(3)


def _data_file(rel: str):
    return resources.files("pixelracer.sim").joinpath(f"data/{rel}")


def _load_yaml(path, source: str) -> dict:
    try:
        with resources.as_file(path) if not isinstance(path, Path) else _nullctx(path) as p:
            data = yaml.safe_load(Path(p).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise DataFileError(source, "<file>", "file not found") from None
    except UnicodeDecodeError as exc:
        raise DataFileError(source, "<file>", f"not UTF-8 text (byte {exc.start}: {exc.reason}); expected a YAML "
                                              "mapping of fields") from None
    except yaml.YAMLError as exc:
        raise DataFileError(source, "<yaml>", f"not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise DataFileError(source, "<root>", "must be a mapping of fields")
    return data


class _nullctx:
    def __init__(self, v):
        self.v = v

    def __enter__(self):
        return self.v

    def __exit__(self, *a):
        return False


def _get(d: dict, dotted: str, source: str, lo: float | None = None, hi: float | None = None,
         default=None) -> float:
    cur = d
    for part in dotted.split("."):
        if not isinstance(cur, dict) or part not in cur:
            if default is not None:
                return float(default)
            raise DataFileError(source, dotted, "missing")
        cur = cur[part]
    if isinstance(cur, bool) or not isinstance(cur, (int, float)):
        raise DataFileError(source, dotted, f"expected a number, got {cur!r}")
    v = float(cur)
    if not math.isfinite(v):
        raise DataFileError(source, dotted, f"must be finite, got {v}")
    if lo is not None and v < lo or hi is not None and v > hi:
        raise DataFileError(source, dotted, f"must lie in [{lo}, {hi}], got {v}")
    return v


@dataclass(frozen=True)
class Tyre:
    """A tyre compound's Magic Formula parameters (see data/tyres.yaml for the model)."""

    name: str
    full_name: str
    mu: float
    C: float
    E: float
    peak_slip_ratio: float
    peak_slip_angle_deg: float
    load_sensitivity: float
    nominal_load: float
    rolling_resistance: float

    @property
    def B(self) -> float:
        """Stiffness factor placing the peak of the normalised curve at rho = 1."""
        # peak where B*x - E*(B*x - atan(B*x)) = tan(pi / (2C)) at x = 1
        target = math.tan(math.pi / (2.0 * self.C))
        lo, hi = 1e-3, 100.0
        for _ in range(100):
            mid = 0.5 * (lo + hi)
            if mid - self.E * (mid - math.atan(mid)) < target:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    def pack(self) -> np.ndarray:
        p = np.zeros(NTYRE)
        p[T_MU], p[T_B], p[T_C], p[T_E] = self.mu, self.B, self.C, self.E
        p[T_KP], p[T_AP] = self.peak_slip_ratio, math.tan(math.radians(self.peak_slip_angle_deg))
        p[T_LS], p[T_FZ0], p[T_RR] = self.load_sensitivity, self.nominal_load, self.rolling_resistance
        return p

    def summary(self) -> dict:
        return {"name": self.name, "full_name": self.full_name, "peak_mu": self.mu,
                "peak_slip_ratio": self.peak_slip_ratio, "peak_slip_angle_deg": self.peak_slip_angle_deg}


@dataclass(frozen=True)
class Car:
    """A car's parameters, validated from its data file. SI units; `raw` keeps the file's mapping."""

    name: str
    full_name: str
    raw: dict
    params: np.ndarray  # packed vector, see P_* indices
    curve_rpm: np.ndarray
    curve_nm: np.ndarray
    gears: np.ndarray  # ratios, padded with zeros to MAX_GEARS
    estimates: tuple

    @property
    def mass(self) -> float:
        return float(self.params[P_MASS])

    @property
    def n_gears(self) -> int:
        return int(self.params[P_NGEARS])

    @property
    def lock_rad(self) -> float:
        return float(self.params[P_LOCK])

    @property
    def peak_power_kw(self) -> float:
        rpm = np.linspace(self.curve_rpm[0], self.params[P_REDLINE], 400)
        tq = np.interp(rpm, self.curve_rpm, self.curve_nm)
        return float((tq * rpm * 2 * math.pi / 60).max() / 1000)

    def summary(self) -> dict:
        layout = {v: k for k, v in LAYOUTS.items()}[int(self.params[P_LAYOUT])]
        return {"name": self.name, "full_name": self.full_name, "mass_kg": self.mass,
                "power_ps": round(self.peak_power_kw * 1000 / 735.499), "peak_torque_nm": float(self.curve_nm.max()),
                "layout": layout, "gears": self.n_gears,
                "weight_front": self.raw.get("weight_front")}


def parse_car(data: dict, name: str, source: str) -> Car:
    """Validate a car mapping and pack it; errors name the file and field."""
    g = lambda f, lo=None, hi=None, default=None: _get(data, f, source, lo, hi, default)  # noqa: E731
    mass = g("mass_kg", 100, 10000)
    wf = g("weight_front", 0.05, 0.95)
    wb = g("wheelbase_m", 1.0, 5.0)
    p = np.zeros(NPARAM)
    p[P_MASS] = mass
    p[P_A] = wb * (1.0 - wf)  # CG to front axle
    p[P_B] = wb * wf          # CG to rear axle
    p[P_H] = g("cg_height_m", 0.1, 1.5)
    p[P_TF] = g("track_front_m", 0.8, 2.5)
    p[P_TR] = g("track_rear_m", 0.8, 2.5)
    p[P_IZ] = g("yaw_inertia_kgm2", 10, 20000)
    p[P_LEN] = g("body.length_m", 1.0, 8.0)
    p[P_WID] = g("body.width_m", 0.5, 3.0)
    p[P_IDLE] = g("engine.idle_rpm", 300, 5000)
    p[P_REDLINE] = g("engine.redline_rpm", 1000, 25000)
    if p[P_REDLINE] <= p[P_IDLE]:
        raise DataFileError(source, "engine.redline_rpm", "must exceed engine.idle_rpm")
    p[P_ENG_I] = g("engine.inertia_kgm2", 0.0, 5.0)
    p[P_ENG_BRAKE] = g("engine.engine_brake_nm", 0.0, 2000)
    p[P_FINAL] = g("gearbox.final_drive", 0.5, 20)
    p[P_EFF] = g("gearbox.efficiency", 0.5, 1.0)
    p[P_SHIFT_T] = g("gearbox.shift_time_s", 0.0, 2.0)
    p[P_UP] = g("gearbox.shift_up_rpm", 500, 25000)
    p[P_DOWN] = g("gearbox.shift_down_rpm", 300, 25000)
    if not p[P_DOWN] < p[P_UP] <= p[P_REDLINE]:
        raise DataFileError(source, "gearbox.shift_up_rpm", "needs shift_down_rpm < shift_up_rpm <= engine.redline_rpm")
    ratios = data.get("gearbox", {}).get("ratios") if isinstance(data.get("gearbox"), dict) else None
    if not isinstance(ratios, list) or not 1 <= len(ratios) <= MAX_GEARS:
        raise DataFileError(source, "gearbox.ratios", f"needs a list of 1 to {MAX_GEARS} gear ratios")
    try:
        ratios = [float(r) for r in ratios]
    except (TypeError, ValueError):
        raise DataFileError(source, "gearbox.ratios", "must be numbers") from None
    if any(not math.isfinite(r) or r <= 0 for r in ratios) or any(b >= a for a, b in zip(ratios, ratios[1:])):
        raise DataFileError(source, "gearbox.ratios", "must be positive and strictly decreasing")
    gears = np.zeros(MAX_GEARS)
    gears[: len(ratios)] = ratios
    p[P_NGEARS] = len(ratios)
    layout = data.get("drivetrain", {}).get("layout") if isinstance(data.get("drivetrain"), dict) else None
    if layout not in LAYOUTS:
        raise DataFileError(source, "drivetrain.layout", f"must be one of {', '.join(LAYOUTS)}, got {layout!r}")
    p[P_LAYOUT] = LAYOUTS[layout]
    p[P_FRONT_SHARE] = {"RWD": 0.0, "FWD": 1.0}.get(layout) if layout != "AWD" else g("drivetrain.front_share", 0.0, 1.0)
    p[P_LSD] = g("drivetrain.lsd_nm_per_rad_s", 0.0, 5000, default=0.0)
    p[P_BRAKE_F] = g("brakes.max_force_n", 100, 200000)
    p[P_BRAKE_BIAS] = g("brakes.front_bias", 0.0, 1.0)
    abs_on = data.get("brakes", {}).get("abs", True)
    if not isinstance(abs_on, bool):
        raise DataFileError(source, "brakes.abs", f"must be true or false, got {abs_on!r}")
    p[P_ABS] = 1.0 if abs_on else 0.0
    tcs_on = data.get("drivetrain", {}).get("tcs", True)
    if not isinstance(tcs_on, bool):
        raise DataFileError(source, "drivetrain.tcs", f"must be true or false, got {tcs_on!r}")
    p[P_TCS] = 1.0 if tcs_on else 0.0
    p[P_LOCK] = math.radians(g("steering.lock_deg", 5, 60))
    p[P_CDA] = g("aero.cda_m2", 0.05, 5.0)
    p[P_CLA] = g("aero.cla_m2", -1.0, 10.0)
    p[P_AERO_FRONT] = g("aero.front_balance", 0.0, 1.0)
    p[P_RF] = g("wheels.radius_front_m", 0.15, 0.6)
    p[P_RR] = g("wheels.radius_rear_m", 0.15, 0.6)
    p[P_WHEEL_I] = g("wheels.inertia_kgm2", 0.1, 20)
    p[P_ROLL_FRONT] = g("suspension.roll_front_share", 0.0, 1.0)
    p[P_LOAD_LAG] = g("suspension.load_lag_s", 0.0, 1.0)
    curve = data.get("engine", {}).get("torque_curve") if isinstance(data.get("engine"), dict) else None
    try:
        arr = np.asarray(curve, dtype=np.float64)
    except (TypeError, ValueError):
        arr = np.zeros((0, 0))
    if arr.ndim != 2 or arr.shape[1] != 2 or not 2 <= len(arr) <= MAX_CURVE:
        raise DataFileError(source, "engine.torque_curve", f"needs 2 to {MAX_CURVE} [rpm, N m] rows")
    if not np.all(np.isfinite(arr)) or np.any(np.diff(arr[:, 0]) <= 0) or np.any(arr[:, 1] < 0):
        raise DataFileError(source, "engine.torque_curve", "rpm must increase and torques be finite and >= 0")
    curve_rpm = np.full(MAX_CURVE, arr[-1, 0])
    curve_nm = np.full(MAX_CURVE, arr[-1, 1])
    curve_rpm[: len(arr)] = arr[:, 0]
    curve_nm[: len(arr)] = arr[:, 1]
    p[P_NCURVE] = len(arr)
    full_name = data.get("full_name", name)
    return Car(name=name, full_name=str(full_name), raw=data, params=p, curve_rpm=curve_rpm,
               curve_nm=curve_nm, gears=gears, estimates=tuple(data.get("estimates", []) or []))


def parse_tyre(data: dict, name: str, source: str) -> Tyre:
    if not isinstance(data, dict):
        raise DataFileError(source, name, "must be a mapping of fields")
    g = lambda f, lo, hi: _get(data, f, source + f" [{name}]", lo, hi)  # noqa: E731
    return Tyre(name=name, full_name=str(data.get("full_name", name)), mu=g("mu", 0.1, 3.0), C=g("C", 1.05, 2.5),
                E=g("E", -2.0, 0.99), peak_slip_ratio=g("peak_slip_ratio", 0.01, 0.5),
                peak_slip_angle_deg=g("peak_slip_angle_deg", 1.0, 20.0),
                load_sensitivity=g("load_sensitivity", 0.0, 0.5), nominal_load=g("nominal_load", 100, 20000),
                rolling_resistance=g("rolling_resistance", 0.0, 0.1))


def car_names() -> list[str]:
    folder = _data_file("cars")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def load_car(name: str) -> Car:
    """A shipped car by name, or a car file by path."""
    path = Path(name)
    if path.suffix.lower() in (".yaml", ".yml") and path.exists():
        return parse_car(_load_yaml(path, str(path)), path.stem, str(path))
    names = car_names()
    if name not in names:
        raise UnknownNameError("car", name, names)
    return parse_car(_load_yaml(_data_file(f"cars/{name}.yaml"), f"cars/{name}.yaml"), name, f"cars/{name}.yaml")


def _tyre_table() -> dict:
    return _load_yaml(_data_file("tyres.yaml"), "tyres.yaml")


def tyre_names() -> list[str]:
    return sorted(_tyre_table())


def load_tyre(name: str) -> Tyre:
    """A shipped tyre compound by name (see `tyre_names()`), or a tyre file by path: a YAML mapping of
    one compound's fields, as an entry of data/tyres.yaml has them."""
    path = Path(name)
    if path.suffix.lower() in (".yaml", ".yml") and path.exists():
        return parse_tyre(_load_yaml(path, str(path)), path.stem, str(path))
    table = _tyre_table()
    if name not in table:
        raise UnknownNameError("tyre", name, list(table))
    return parse_tyre(table[name], name, "tyres.yaml")


def surface_table() -> tuple[np.ndarray, list[str]]:
    """(codes x 3 array of grip, rolling, drag; names by code) from data/surfaces.yaml."""
    data = _load_yaml(_data_file("surfaces.yaml"), "surfaces.yaml")
    n = max(int(v["code"]) for v in data.values()) + 2  # + the wall code
    table = np.zeros((n, 3))
    names = [""] * n
    for name, v in data.items():
        c = int(v["code"])
        table[c] = (float(v["grip"]), float(v["rolling"]), float(v["drag"]))
        names[c] = name
    table[n - 1] = table[0]  # a tyre 'inside' a wall (momentarily) behaves as on asphalt
    names[n - 1] = "wall"
    return table, names
