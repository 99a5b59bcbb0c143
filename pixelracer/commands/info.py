"""`pixelracer info [--json]`: the shipped tracks, cars, tyres, conditions and scenarios."""
from __future__ import annotations

import argparse
import json


def add_parser(sub) -> None:
    p = sub.add_parser("info", help="list tracks, cars, tyres, conditions and scenarios with their key figures")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def collect() -> dict:
    """Everything `info` shows, as plain data."""
    from ..scenarios import SCENARIOS
    from ..sim import car_names, load_car, load_track, load_tyre, track_names, tyre_names
    out = {
        "tracks": [load_track(n).summary() for n in track_names()],
        "cars": [load_car(n).summary() for n in car_names()],
        "tyres": [load_tyre(n).summary() for n in tyre_names()],
        "conditions": _conditions(),
        "scenarios": {k: vars(v) for k, v in SCENARIOS.items()},
    }
    return out


def _conditions() -> list[dict]:
    try:
        from ..render import CONDITIONS
    except ImportError:  # the renderer layer is optional for the simulator alone
        return []
    return [{"name": name, "sun_elevation_deg": c.sun_elevation_deg, "sun_azimuth_deg": c.sun_azimuth_deg,
             "clouds": c.clouds, "fog_m": c.fog_m, "headlights": c.headlights, "lamps": c.lamps}
            for name, c in CONDITIONS.items()]


def _table(rows: list[dict], cols: list[str]) -> str:
    widths = [max(len(c), *(len(str(r.get(c, ""))) for r in rows)) for c in cols]
    line = lambda vals: "  ".join(str(v).ljust(w) for v, w in zip(vals, widths))  # noqa: E731
    return "\n".join([line(cols), line(["-" * w for w in widths])] + [line([r.get(c, "") for c in cols]) for r in rows])


def run(args: argparse.Namespace) -> int:
    data = collect()
    if args.json:
        print(json.dumps(data, indent=2))
        return 0
    print("TRACKS")
    print(_table(data["tracks"], ["name", "full_name", "length_m", "direction", "elevation_min_m",
                                  "elevation_max_m", "max_grade_pct", "width_min_m", "width_max_m"]))
    print("\nCARS")
    print(_table(data["cars"], ["name", "full_name", "mass_kg", "power_ps", "peak_torque_nm", "layout", "gears",
                                "weight_front"]))
    print("\nTYRES")
    print(_table(data["tyres"], ["name", "full_name", "peak_mu", "peak_slip_ratio", "peak_slip_angle_deg"]))
    print("\nCONDITIONS")
    if data["conditions"]:
        print(_table(data["conditions"], list(data["conditions"][0].keys())))
    else:
        print("(renderer not installed)")
    print("\nSCENARIOS")
    print(_table([{"name": k, **v} for k, v in data["scenarios"].items()], ["name", "track", "car", "tyre", "condition"]))
    return 0
