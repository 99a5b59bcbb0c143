"""Trajectory comparison: two or more drivers' laps of one track, where their lines differ and where
time is won and lost (`pixelracer compare`).

    from pixelracer.analysis.compare import (DriverSpec, compare_drivers, write_outputs)
    report, traces = compare_drivers([DriverSpec("checkpoint", "runs/x/best.pt"), DriverSpec("builtin"),
                                      DriverSpec("reference")], scenario="monza")
    write_outputs(report, traces, "cmp/")             # cmp/compare.json and cmp/compare.png, atomically

A driver is a policy checkpoint (training checkpoint or exported policy, driven deterministically
with the flying-lap protocol's recorded trace), the built-in AI (the scenario's tuning), the
reference lap (the speed profile along the racing line) or a lap of the lap store with its
trajectory. Each gives one lap as a `LapTrace`: the lap clock t (s) against the distance d (m from
the line along the centre line), speed and position. On a common distance grid the lap clocks
give each driver's time gap to the first driver (the delta-time trace: t_i(d) - t_0(d), positive
= behind), their differences over segments (between named corners, else the track's sectors) the
table of where time is won and lost.
"""
from __future__ import annotations

import math
import os
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .checkpoint_eval import atomic_write_json, prepare_out_dir

COMPARE_JSON = "compare.json"
COMPARE_PLOT = "compare.png"
GRID_STEP_M = 5.0
STEP_S = 0.1          # a control step
DRIVER_KINDS = ("checkpoint", "builtin", "reference", "lap")


@dataclass(frozen=True)
class DriverSpec:
    """One driver to compare: kind 'checkpoint' (value: its file), 'builtin', 'reference' or 'lap'
    (value: the lap store id)."""

    kind: str
    value: str | None = None

    def __post_init__(self):
        if self.kind not in DRIVER_KINDS:
            raise ValueError(f"unknown driver kind {self.kind!r}; allowed: {', '.join(DRIVER_KINDS)}")


@dataclass
class LapTrace:
    """One driver's lap: distance d (m from the line, increasing), lap clock t (s), speed v (m/s), x, y (m).

    lap_s is None for a driver that did not complete a lap: its trace then ends where it got to
    (reach_m) and its times beyond are unknown (NaN)."""

    label: str
    kind: str
    d: np.ndarray
    t: np.ndarray
    v: np.ndarray
    x: np.ndarray
    y: np.ndarray
    lap_s: float | None
    valid: bool
    length: float
    meta: dict = field(default_factory=dict)

    @property
    def reach_m(self) -> float:
        return self.length if self.lap_s is not None else (float(self.d[-1]) if len(self.d) else 0.0)

    def time_at(self, grid: np.ndarray) -> np.ndarray:
        """The lap clock (s) at distances `grid`: 0 at the line, lap_s at the finish; NaN past reach_m."""
        d, t = np.r_[0.0, self.d], np.r_[0.0, self.t]
        if self.lap_s is not None:
            d, t = np.r_[d, self.length], np.r_[t, self.lap_s]
        out = np.interp(grid, d, t)
        return np.where(np.asarray(grid) <= self.reach_m + 1e-9, out, np.nan)

    def speed_at(self, grid: np.ndarray) -> np.ndarray:
        if not len(self.d):
            return np.full(len(grid), np.nan)
        out = np.interp(grid, self.d, self.v)
        return np.where(np.asarray(grid) <= self.reach_m + 1e-9, out, np.nan)

    def xy_at(self, grid: np.ndarray) -> np.ndarray:
        if not len(self.d):
            return np.full((len(grid), 2), np.nan)
        xy = np.stack([np.interp(grid, self.d, self.x), np.interp(grid, self.d, self.y)], axis=1)
        xy[np.asarray(grid) > self.reach_m + 1e-9] = np.nan
        return xy


# ---------------------------------------------------------------------------------------------
# the laps: from a recorded flying-lap run, from the reference, from the lap store


def _monotone(d: np.ndarray) -> np.ndarray:
    """Mask of the samples whose distance is beyond every earlier one (for interpolation)."""
    if not len(d):
        return np.zeros(0, dtype=bool)
    prev = np.maximum.accumulate(np.r_[-np.inf, d[:-1]])
    return d > prev


def lap_from_flying(result, length: float, label: str, kind: str, meta: dict | None = None) -> LapTrace:
    """The fastest valid lap (else the fastest; else the incomplete first lap) of a flying-lap run
    driven with `record=True`."""
    tr = result.trace
    if tr is None:
        raise ValueError("the flying-lap run was not recorded (record=True)")
    lap_col, s_all, t_all = np.asarray(tr["lap"]), np.asarray(tr["s"], dtype=float), np.asarray(tr["t"], dtype=float)
    if result.lap_times:
        k = sorted(range(len(result.lap_times)), key=lambda i: (not result.valid[i], result.lap_times[i]))[0]
        lap_s, valid = float(result.lap_times[k]), bool(result.valid[k])
    else:
        k, lap_s, valid = 0, None, False
    # lap_count counts the completed timed laps: timed lap k runs while it equals k (lap 0 shares
    # that with the untimed run-up, which ends where s wraps past the line)
    sel = np.nonzero(lap_col == k)[0]
    if k == 0:
        wraps = np.nonzero(np.diff(s_all[sel]) < -0.5 * length)[0]
        sel = sel[wraps[0] + 1:] if len(wraps) else sel[:0]
    t0 = float(t_all[sel[0]]) if len(sel) else 0.0
    # the line was crossed between the sample before the lap's first and that one: place it by distance
    if len(sel) and sel[0] > 0:
        s_prev = float(s_all[sel[0] - 1]) - length
        s_first = float(s_all[sel[0]]) % length
        frac = (0.0 - s_prev) / max(s_first - s_prev, 1e-9)
        t0 = float(t_all[sel[0] - 1]) + frac * (float(t_all[sel[0]]) - float(t_all[sel[0] - 1]))
    d = np.mod(s_all[sel], length)
    keep = _monotone(d)
    cols = {c: np.asarray(tr[c], dtype=float)[sel][keep] for c in ("speed", "x", "y")}
    t = t_all[sel][keep] - t0
    m = dict(meta or {})
    m.update({"off_course_s": (result.off_course_s[k] if result.lap_times else None),
              "wall_s": (result.wall_s[k] if result.lap_times else None),
              "laps_driven": [round(float(x), 3) for x in result.lap_times],
              "two_tyres_off_s": (round(STEP_S * int((np.asarray(tr["tyres_off"])[sel] >= 2).sum()), 1)
                                  if "tyres_off" in tr and len(sel) else None),
              "stop": result.stop.get("reason")})
    return LapTrace(label, kind, d[keep], t, cols["speed"], cols["x"], cols["y"], lap_s, valid, length, m)


def reference_trace(ref, label: str = "reference lap") -> LapTrace:
    """The reference lap: the speed profile along the racing line, its clock from the start/finish line."""
    length = float(ref.track.length)
    prof, line = ref.profile, ref.line
    lap = float(prof.lap_time)
    u0 = float(ref.u_at(0.0))
    t_line = float(np.interp(u0, np.r_[line.u, line.length], np.r_[prof.t, lap]))
    t = np.mod(prof.t - t_line, lap)
    d = np.mod(np.asarray(line.s, dtype=float), length)
    order = np.argsort(d, kind="stable")
    d, t, v, xy = d[order], t[order], np.asarray(prof.v)[order], np.asarray(line.xy)[order]
    keep = _monotone(d) & (t < lap - 1e-9)
    return LapTrace(label, "reference", d[keep], t[keep], v[keep], xy[keep, 0], xy[keep, 1], lap, True, length,
                    {"line_length_m": round(float(line.length), 1)})


def stored_trace(store, lap_id: int, length: float, task: dict | None = None) -> LapTrace:
    """A lap of the lap store (`LapStore`) with its trajectory (columns t, s, x, y, speed)."""
    lap = store.lap(int(lap_id))
    tr = store.trajectory(int(lap_id))
    if tr is None:
        raise ValueError(f"lap {lap_id} in {store.path} was stored without a trajectory: nothing to compare")
    missing = [c for c in ("t", "s", "x", "y", "speed") if c not in tr]
    if missing:
        raise ValueError(f"lap {lap_id}'s trajectory has no column {', '.join(missing)}")
    if task is not None:
        track = task.get("track")
        name = track if isinstance(track, str) else getattr(track, "name", None)
        if name and os.path.splitext(os.path.basename(str(name)))[0] != os.path.splitext(os.path.basename(lap.track))[0]:
            raise ValueError(f"lap {lap_id} was driven on {lap.track!r}, the comparison is on {name!r}")
    d = np.mod(np.asarray(tr["s"], dtype=float), length)
    t = np.asarray(tr["t"], dtype=float)
    # a stored lap starts at the line; drop samples from before it (s near the end of the lap)
    start = np.nonzero(d < 0.5 * length)[0]
    first = int(start[0]) if len(start) else len(d)
    d, t = d[first:], t[first:]
    keep = _monotone(d)
    cols = {c: np.asarray(tr[c], dtype=float)[first:][keep] for c in ("speed", "x", "y")}
    meta = {"lap_id": int(lap_id), "driver_kind": lap.driver_kind, "driver_name": lap.driver_name,
            "car": lap.car, "tyre": lap.tyre, "recorded_at": lap.recorded_at}
    return LapTrace(f"lap {lap_id}: {lap.driver_name}", "lap", d[keep], t[keep], cols["speed"], cols["x"], cols["y"],
                    float(lap.lap_time_s), bool(lap.valid), length, meta)


# ---------------------------------------------------------------------------------------------
# the numbers: gaps on a common grid, segments, sections


def distance_grid(length: float, step_m: float = GRID_STEP_M) -> np.ndarray:
    """0, step, ..., and the finish (length)."""
    grid = np.arange(0.0, length, step_m)
    return np.r_[grid, length]


def gap_traces(traces: Sequence[LapTrace], grid: np.ndarray) -> np.ndarray:
    """(drivers, len(grid)): each driver's lap clock minus the first driver's at the same distance (s;
    positive = behind the first). NaN where either has no time."""
    times = np.stack([tr.time_at(grid) for tr in traces])
    return times - times[0]


def segment_times(traces: Sequence[LapTrace], edges: Sequence[float]) -> np.ndarray:
    """(drivers, segments): time each driver took from edges[i] to edges[i+1] (s)."""
    e = np.asarray(edges, dtype=float)
    times = np.stack([tr.time_at(e) for tr in traces])
    return np.diff(times, axis=1)


def track_segments(track) -> list[tuple[str, float, float]]:
    """The lap split for the table: one segment per named corner of the track file (from halfway
    after the previous corner to halfway to the next; the first from the line, the last to the
    finish), else the track's three sectors."""
    length = float(track.length)
    corners = sorted(((float(c["s"]), str(c["name"])) for c in (track.meta.get("corners") or [])
                      if isinstance(c, dict) and "s" in c and "name" in c and 0.0 <= float(c["s"]) < length))
    if len(corners) >= 2:
        cuts = [0.0] + [0.5 * (a[0] + b[0]) for a, b in zip(corners[:-1], corners[1:])] + [length]
        return [(name, cuts[i], cuts[i + 1]) for i, (_, name) in enumerate(corners)]
    a, b = (float(x) for x in track.sectors)
    return [("sector 1", 0.0, a), ("sector 2", a, b), ("sector 3", b, length)]


def sector_segments(track) -> list[tuple[str, float, float]]:
    a, b = (float(x) for x in track.sectors)
    return [("sector 1", 0.0, a), ("sector 2", a, b), ("sector 3", b, float(track.length))]


_RANGE = re.compile(r"^\s*(\d+(?:\.\d*)?)\s*-\s*(\d+(?:\.\d*)?)\s*$")


def parse_sections(texts: Sequence[str], length: float) -> list[tuple[float, float]]:
    """--sections FROM-TO ... (metres along the lap) as (from, to) pairs inside the lap."""
    out = []
    for text in texts:
        m = _RANGE.match(text)
        if not m:
            raise ValueError(f"section {text!r}: give FROM-TO in metres along the lap, e.g. 800-1100")
        a, b = float(m.group(1)), float(m.group(2))
        if not a < b:
            raise ValueError(f"section {text!r}: FROM must be smaller than TO")
        if b > length + 1e-6:
            raise ValueError(f"section {text!r} ends past the finish ({length:.0f} m)")
        out.append((a, b))
    return out


def line_spread(traces: Sequence[LapTrace], grid: np.ndarray) -> np.ndarray:
    """Per grid point the largest distance (m) between two drivers' positions there."""
    xy = np.stack([tr.xy_at(grid) for tr in traces])           # (drivers, grid, 2)
    spread = np.zeros(len(grid))
    for i in range(len(traces)):
        for j in range(i + 1, len(traces)):
            dist = np.linalg.norm(xy[i] - xy[j], axis=1)
            spread = np.fmax(spread, np.nan_to_num(dist, nan=0.0))
    return spread


def auto_sections(traces: Sequence[LapTrace], grid: np.ndarray, count: int = 3,
                  width_m: float | None = None) -> list[tuple[float, float]]:
    """`count` non-overlapping windows of the lap where the drivers' lines differ most (the largest
    mean spread between two drivers' positions), in lap order."""
    length = float(grid[-1])
    width = width_m or float(np.clip(length / 15.0, 80.0, 400.0))
    step = float(grid[1] - grid[0]) if len(grid) > 1 else GRID_STEP_M
    k = max(1, int(round(width / step)))
    spread = line_spread(traces, grid)
    smooth = np.convolve(spread, np.ones(k) / k, mode="same")
    chosen: list[tuple[float, float]] = []
    free = np.ones(len(grid), dtype=bool)
    for _ in range(count):
        if not free.any():
            break
        i = int(np.argmax(np.where(free, smooth, -1.0)))
        a = float(np.clip(grid[i] - width / 2, 0.0, max(0.0, length - width)))
        chosen.append((a, min(length, a + width)))
        free &= ~((grid > a - width / 2) & (grid < a + 1.5 * width))
    return sorted(chosen)


# ---------------------------------------------------------------------------------------------
# driving


def _label_for_checkpoint(path: str) -> str:
    p = Path(path)
    return f"{p.parent.name}/{p.stem}" if p.stem in ("best", "last") and p.parent.name else p.stem


def _unique(label: str, taken: set[str]) -> str:
    out, n = label, 2
    while out in taken:
        out, n = f"{label} #{n}", n + 1
    taken.add(out)
    return out


def resolve_task(specs: Sequence[DriverSpec], scenario: str | None = None, track: str | None = None,
                 car: str | None = None, tyre: str | None = None, condition: str | None = None,
                 weights: str = "average") -> tuple[dict, dict]:
    """The task every driver drives ({'scenario', 'track', 'car', 'tyre', 'condition'}) and the loaded
    checkpoints ({path: (policy, ck, env_cfg)}): the first checkpoint's task, else --scenario
    (default monza) with --track/--car/--tyre overriding it, else (no scenario, all three given) that
    track, car and tyre."""
    from ..scenarios import get_scenario
    loaded: dict[str, tuple] = {}
    for spec in specs:
        if spec.kind == "checkpoint" and spec.value not in loaded:
            from ..train.checkpoint import env_config_from_checkpoint, policy_from_checkpoint
            pol, ck = policy_from_checkpoint(spec.value, weights=weights)
            loaded[spec.value] = (pol, ck, env_config_from_checkpoint(ck))
    if loaded:
        first_path, (_, _, cfg) = next(iter(loaded.items()))
        res = cfg.resolved()
        task = {"scenario": cfg.scenario, "track": res["track"], "car": res["car"], "tyre": res["tyre"],
                "condition": res["condition"], "overrides": {k: getattr(cfg, k) for k in ("track", "car", "tyre")}}
        for path, (_, _, c) in loaded.items():
            r = c.resolved()
            if (c.scenario, r["track"], r["car"], r["tyre"]) != (task["scenario"], task["track"], task["car"], task["tyre"]):
                raise ValueError(f"{path}: trained on {c.scenario or r['track']} / {r['car']} / {r['tyre']}, "
                                 f"{first_path} on {task['scenario'] or task['track']} / {task['car']} / {task['tyre']}: "
                                 "compare like with like")
        asked = {"scenario": scenario, "track": track, "car": car, "tyre": tyre}
        for k, v in asked.items():
            if v is not None and v != task[k] and not (k == "scenario" and v == task["scenario"]):
                raise ValueError(f"--{k} {v}: the checkpoints drive the task they were trained on "
                                 f"({k} {task[k]}); drop --{k}")
        if condition:
            task["condition"] = condition
        return task, loaded
    if scenario is None and not all((track, car, tyre)):
        scenario = "monza"
    if scenario:
        sc = get_scenario(scenario)
        task = {"scenario": scenario, "track": track or sc.track, "car": car or sc.car, "tyre": tyre or sc.tyre,
                "condition": condition or sc.condition, "overrides": {"track": track, "car": car, "tyre": tyre}}
    else:
        task = {"scenario": None, "track": track, "car": car, "tyre": tyre, "condition": condition or "day_clear",
                "overrides": {"track": track, "car": car, "tyre": tyre}}
    return task, loaded


def drive_traces(specs: Sequence[DriverSpec], task: dict, loaded: dict, ref, laps: int = 1,
                 max_lap_s: float = 300.0, db: str | None = None, progress=None) -> list[LapTrace]:
    """Each driver's lap, in the order given."""
    from ..env import RacingEnv
    from ..env.flying_lap import FlyingLapProtocol, flying_lap_config, policy_driver, run_flying_laps
    from ..reference import driver_config_for, run_builtin_ai
    length = float(ref.track.length)
    taken: set[str] = set()
    out: list[LapTrace] = []
    store = None
    try:
        for spec in specs:
            t0 = time.perf_counter()
            if spec.kind == "checkpoint":
                pol, ck, cfg = loaded[spec.value]
                if task.get("condition") and task["condition"] != cfg.resolved()["condition"]:
                    cfg = cfg.replace(condition=task["condition"])
                protocol = FlyingLapProtocol(laps=laps, max_lap_s=max_lap_s)
                env = RacingEnv(flying_lap_config(cfg, protocol, length))
                res = run_flying_laps(env, policy_driver(pol.driver(deterministic=True)), protocol, record=True)
                meta = {"checkpoint": spec.value, "variant": ck["agent_config"].get("variant"),
                        "weights": getattr(pol, "weights", None)}
                tr = lap_from_flying(res, length, _unique(_label_for_checkpoint(spec.value), taken), "checkpoint", meta)
            elif spec.kind == "builtin":
                overridden = task["scenario"] is None or any(task["overrides"].values())
                cfg = driver_config_for(None if overridden else task["scenario"])
                res = run_builtin_ai(ref, laps=laps, config=cfg, record=True)
                tr = lap_from_flying(res, length, _unique("built-in AI", taken), "builtin",
                                     {"speed_factor": cfg.speed_factor, "practice_runs": cfg.practice_runs})
            elif spec.kind == "reference":
                tr = reference_trace(ref, _unique("reference lap", taken))
            else:
                from .lapstore import LapStore
                if store is None:
                    if db is not None and not os.path.exists(db):
                        raise FileNotFoundError(f"--db {db!r}: no such lap store")
                    store = LapStore(db, create=False)
                tr = stored_trace(store, int(spec.value), length, task)
                tr.label = _unique(tr.label, taken)
            tr.meta["wall_s"] = tr.meta.get("wall_s")
            tr.meta["seconds_to_drive"] = round(time.perf_counter() - t0, 2)
            if progress:
                progress(tr)
            out.append(tr)
    finally:
        if store is not None:
            store.close()
    return out


def _r(x, nd=3):
    return None if x is None or not math.isfinite(float(x)) else round(float(x), nd)


def _rl(a, nd=3):
    return [_r(v, nd) for v in np.asarray(a, dtype=float)]


def build_report(traces: Sequence[LapTrace], ref, task: dict, sections: Sequence[tuple[float, float]] | None = None,
                 step_m: float = GRID_STEP_M) -> dict:
    """compare.json: the drivers, the traces on a common distance grid, the sections and the tables."""
    if len(traces) < 2:
        raise ValueError("compare needs two or more drivers (--checkpoint, --builtin, --reference, --lap)")
    track = ref.track
    length = float(track.length)
    grid = distance_grid(length, step_m)
    gaps = gap_traces(traces, grid)
    if not sections:
        sections = auto_sections(traces, grid, count=3 if length >= 2000.0 else 2)
    spread = line_spread(traces, grid)

    def table(segs):
        times = segment_times(traces, [segs[0][1]] + [b for _, _, b in segs]) if segs else np.zeros((len(traces), 0))
        rows = []
        for j, (name, a, b) in enumerate(segs):
            rows.append({"name": name, "from_m": round(a, 1), "to_m": round(b, 1),
                         "time_s": {tr.label: _r(times[i, j]) for i, tr in enumerate(traces)},
                         "delta_s": {tr.label: _r(times[i, j] - times[0, j]) for i, tr in enumerate(traces)}})
        return rows

    segs = track_segments(track)
    seg_rows = table(segs)
    drivers = []
    for i, tr in enumerate(traces):
        deltas = [(row["delta_s"][tr.label], row["name"]) for row in seg_rows if row["delta_s"][tr.label] is not None]
        drivers.append({"label": tr.label, "kind": tr.kind, "lap_s": _r(tr.lap_s), "valid": bool(tr.valid),
                        "completed": tr.lap_s is not None, "reach_m": round(tr.reach_m, 1),
                        "gap_to_first_s": _r(gaps[i, -1]),
                        "mean_speed_kmh": _r(length / tr.lap_s * 3.6, 1) if tr.lap_s else None,
                        "max_speed_kmh": _r(float(np.max(tr.v)) * 3.6, 1) if len(tr.v) else None,
                        "most_gained": [{"segment": n, "delta_s": d} for d, n in sorted(deltas)[:3] if d < 0] if i else [],
                        "most_lost": [{"segment": n, "delta_s": d} for d, n in sorted(deltas, reverse=True)[:3] if d > 0]
                        if i else [],
                        **{k: v for k, v in tr.meta.items()}})
    return {"task": {k: (v if isinstance(v, (str, type(None))) else getattr(v, "name", str(v)))
                     for k, v in task.items() if k != "overrides"},
            "track_name": track.name, "track_length_m": round(length, 1),
            "reference_lap_s": round(float(ref.lap_time), 3),
            "first_driver": traces[0].label,
            "gap_convention": "time of the driver minus the first driver's at the same distance (s; positive = behind)",
            "drivers": drivers,
            "sections": [{"from_m": round(a, 1), "to_m": round(b, 1),
                          "max_line_spread_m": _r(float(np.max(spread[(grid >= a) & (grid <= b)], initial=0.0)), 2)}
                         for a, b in sections],
            "segments": seg_rows,
            "sectors": table(sector_segments(track)),
            "grid": {"step_m": step_m, "distance_m": _rl(grid, 1)},
            "traces": {tr.label: {"time_s": _rl(tr.time_at(grid)), "gap_s": _rl(gaps[i]),
                                  "speed_kmh": _rl(tr.speed_at(grid) * 3.6, 2)}
                       for i, tr in enumerate(traces)},
            "line_spread_m": _rl(spread, 2)}


def summary_of(report: dict) -> dict:
    """The report without its per-metre traces (what --json prints)."""
    return {k: v for k, v in report.items() if k not in ("traces", "grid", "line_spread_m")}


# ---------------------------------------------------------------------------------------------
# the figure


def plot_comparison(report: dict, traces: Sequence[LapTrace], ref, path: str | os.PathLike) -> str:
    """compare.png: the track map with each line and the zoomed sections, speed traces, the gap to the
    first driver and the segment table (written to a temporary file, then renamed into place)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    track = ref.track
    length = float(track.length)
    grid = np.asarray(report["grid"]["distance_m"], dtype=float)
    sections = [(s["from_m"], s["to_m"]) for s in report["sections"]]
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    segs = report["segments"]
    n_rows_table = len(traces) + 1
    fig = plt.figure(figsize=(15, 13 + 0.18 * n_rows_table))
    gs = fig.add_gridspec(4, 1 + max(1, len(sections)), height_ratios=[3.2, 1.6, 1.6, 0.35 + 0.22 * n_rows_table],
                          width_ratios=[1.6] + [1.0] * max(1, len(sections)), hspace=0.32, wspace=0.18)
    s_edge = np.linspace(0.0, length, max(400, int(length / 2.0)))
    left, right = track.edges(s_edge)

    def draw_map(ax, d_range=None):
        ax.plot(left[:, 0], left[:, 1], color="0.55", lw=0.8)
        ax.plot(right[:, 0], right[:, 1], color="0.55", lw=0.8)
        for i, tr in enumerate(traces):
            if d_range is None:
                ax.plot(tr.x, tr.y, color=colours[i % len(colours)], lw=1.0 if d_range is None else 1.6, label=tr.label)
            else:
                m = (tr.d >= d_range[0] - 30) & (tr.d <= d_range[1] + 30)
                ax.plot(tr.x[m], tr.y[m], color=colours[i % len(colours)], lw=1.6, marker=".", ms=2.5)
        ax.set_aspect("equal")
        ax.set_xticks([]), ax.set_yticks([])

    ax_map = fig.add_subplot(gs[0, 0])
    draw_map(ax_map)
    start = track.edges(np.array([0.0]))
    ax_map.plot([start[0][0, 0], start[1][0, 0]], [start[0][0, 1], start[1][0, 1]], color="k", lw=2)
    title_task = report["task"].get("scenario") or report["task"].get("track")
    ax_map.set_title(f"{report['track_name']} ({title_task}): {report['task'].get('car')}, {report['task'].get('tyre')}",
                     fontsize=9)
    ax_map.legend(fontsize=7, loc="best")
    for k, (a, b) in enumerate(sections):
        ax = fig.add_subplot(gs[0, 1 + k])
        m = (s_edge >= a) & (s_edge <= b)
        pts = np.r_[left[m, :2], right[m, :2]]
        draw_map(ax, (a, b))
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        pad = 0.08 * float(np.max(hi - lo)) + 5.0
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
        ax.set_title(f"section {k + 1}: {a:.0f}-{b:.0f} m", fontsize=9)
        ax_map.add_patch(Rectangle((lo[0] - pad, lo[1] - pad), hi[0] - lo[0] + 2 * pad, hi[1] - lo[1] + 2 * pad,
                                   fill=False, ec="k", lw=0.8))
        ax_map.annotate(str(k + 1), (hi[0] + pad, hi[1] + pad), fontsize=8)

    ax_v = fig.add_subplot(gs[1, :])
    ax_g = fig.add_subplot(gs[2, :], sharex=ax_v)
    for i, tr in enumerate(traces):
        c = colours[i % len(colours)]
        lap = f"{tr.lap_s:.3f} s" if tr.lap_s is not None else f"no lap (reached {tr.reach_m:.0f} m)"
        ax_v.plot(grid, np.asarray(report["traces"][tr.label]["speed_kmh"], dtype=float), color=c, lw=1.0,
                  label=f"{tr.label}: {lap}{'' if tr.valid else ' (invalid)'}")
        ax_g.plot(grid, np.asarray(report["traces"][tr.label]["gap_s"], dtype=float), color=c, lw=1.2)
    for ax in (ax_v, ax_g):
        for k, (a, b) in enumerate(sections):
            ax.axvspan(a, b, color="0.85", zorder=0)
        for row in segs[1:]:
            ax.axvline(row["from_m"], color="0.7", lw=0.6, ls=":")
        ax.grid(alpha=0.3)
    ax_v.set_ylabel("speed (km/h)")
    ax_v.legend(fontsize=8, loc="lower right", ncol=2)
    ax_g.axhline(0.0, color="k", lw=0.8)
    ax_g.set_ylabel(f"gap to {traces[0].label} (s)\n(+ = behind)")
    ax_g.set_xlabel("distance from the start/finish line (m); grey: the zoomed sections, dotted: segment bounds")
    ax_g.set_xlim(0.0, length)

    ax_t = fig.add_subplot(gs[3, :])
    ax_t.axis("off")
    names = [row["name"] if len(row["name"]) <= 18 else row["name"][:17] + "." for row in segs]
    cells, cell_colours = [], []
    for i, tr in enumerate(traces):
        row_cells, row_cols = [], []
        for row in segs:
            t, dl = row["time_s"][tr.label], row["delta_s"][tr.label]
            if t is None:
                row_cells.append("-")
                row_cols.append("white")
            elif i == 0 or dl is None:      # no delta where the first driver has no time for the segment
                row_cells.append(f"{t:.2f}")
                row_cols.append("white")
            else:
                row_cells.append(f"{t:.2f} ({dl:+.2f})")
                row_cols.append("#c8e6c9" if dl < -0.005 else ("#ffcdd2" if dl > 0.005 else "white"))
        total = report["drivers"][i]["lap_s"]
        gap = report["drivers"][i]["gap_to_first_s"]
        row_cells.append("-" if total is None else (f"{total:.3f}" if i == 0 or gap is None else f"{total:.3f} ({gap:+.3f})"))
        row_cols.append("white")
        cells.append(row_cells)
        cell_colours.append(row_cols)
    tab = ax_t.table(cellText=cells, cellColours=cell_colours, rowLabels=[tr.label for tr in traces],
                     colLabels=[f"{n}\n{row['from_m']:.0f}-{row['to_m']:.0f} m" for n, row in zip(names, segs)] + ["lap"],
                     loc="center", cellLoc="center")
    tab.auto_set_font_size(False)
    tab.set_fontsize(7)
    tab.scale(1.0, 1.9)
    ax_t.set_title(f"time per segment (s) and gain (green) / loss (red) against {traces[0].label}", fontsize=9)
    path = os.fspath(path)
    tmp = f"{path}.tmp.{os.getpid()}"
    try:
        fig.savefig(tmp, format="png", dpi=90, bbox_inches="tight")
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.remove(tmp)
    return path


def compare_drivers(specs: Sequence[DriverSpec], scenario: str | None = None, track: str | None = None,
                    car: str | None = None, tyre: str | None = None, condition: str | None = None,
                    sections: Sequence[str] = (), laps: int = 1, max_lap_s: float = 300.0, db: str | None = None,
                    weights: str = "average", progress=None) -> tuple[dict, list[LapTrace], Any]:
    """(report, traces, reference): every driver's lap on one task and the comparison's numbers."""
    from ..reference import compute_reference
    if len(specs) < 2:
        raise ValueError("compare needs two or more drivers (--checkpoint, --builtin, --reference, --lap)")
    if laps < 1:
        raise ValueError(f"--laps must be >= 1, got {laps}")
    t0 = time.perf_counter()
    task, loaded = resolve_task(specs, scenario, track, car, tyre, condition, weights)
    ref = compute_reference(task["track"], task["car"], task["tyre"])
    chosen = parse_sections(sections, float(ref.track.length)) if sections else None
    traces = drive_traces(specs, task, loaded, ref, laps=laps, max_lap_s=max_lap_s, db=db, progress=progress)
    report = build_report(traces, ref, task, chosen)
    report["sections_chosen"] = "given" if chosen else "auto (where the lines differ most)"
    report["wall_s"] = round(time.perf_counter() - t0, 2)
    return report, traces, ref


def write_outputs(report: dict, traces: Sequence[LapTrace], ref, out_dir: str | os.PathLike) -> dict:
    """compare.png and compare.json into out_dir (each atomically); adds and returns report['out']."""
    out = prepare_out_dir(out_dir)
    plot = plot_comparison(report, traces, ref, out / COMPARE_PLOT)
    report["out"] = {"json": str(out / COMPARE_JSON), "plot": plot}
    atomic_write_json(report, out / COMPARE_JSON)
    return report["out"]
