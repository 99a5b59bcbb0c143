"""`pixelracer reference --scenario monza [--json] [--plot out.png] [--laps 4]`: the optimal-lap
reference (racing line + speed profile) and the built-in AI's flying laps."""
from __future__ import annotations

import argparse
import json

from .options import positive_float


def add_parser(sub) -> None:
    p = sub.add_parser("reference", help="reference lap (racing line + speed profile) and the built-in AI's laps")
    p.add_argument("--scenario", default="monza", help="scenario name (monza, tokyo, spa)")
    p.add_argument("--track", help="override the scenario's track (name or .yaml/.csv path)")
    p.add_argument("--car", help="override the scenario's car")
    p.add_argument("--tyre", help="override the scenario's tyre compound")
    p.add_argument("--laps", type=int, default=4, help="built-in AI flying laps (best of them is reported)")
    p.add_argument("--speed-factor", type=positive_float, default=None, help="built-in AI's share of the profile speed")
    p.add_argument("--practice-runs", type=int, default=None, metavar="N",
                   help="practice runs of the built-in AI before its laps (default: the scenario's tuning; "
                        "none on another track, car or tyre)")
    p.add_argument("--no-ai", action="store_true", help="only the reference lap")
    p.add_argument("--min-time", action="store_true",
                   help="refine the minimum-curvature line toward minimum lap time first (a pattern search; "
                        "about a minute for Spa, progress on stderr)")
    p.add_argument("--db", default=None, help="lap store to record the reference lap and the AI's laps in "
                                               "(default: the user's store, docs/laps.md)")
    p.add_argument("--no-store", action="store_true", help="do not record the laps in the lap store")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="PNG", help="draw the racing line coloured by speed and the speed trace")
    p.set_defaults(func=run)


def collect(args: argparse.Namespace) -> tuple[dict, object]:
    """The reference and the built-in AI's laps as plain data (and the Reference)."""
    from ..reference import reference_summary
    return reference_summary(args.scenario, track=args.track, car=args.car, tyre=args.tyre, laps=args.laps,
                             speed_factor=args.speed_factor, builtin_ai=not args.no_ai,
                             min_time=getattr(args, "min_time", False), progress=True,
                             practice_runs=getattr(args, "practice_runs", None))


def store_laps(data: dict, db: str | None) -> dict:
    """Record the reference lap and the built-in AI's laps in the lap store, so that leaderboards
    (`pixelracer laps`, reports) show them next to policies and people. Returns {db, lap_ids}."""
    from ..analysis.lapstore import LapStore
    from ..analysis.recording import DriverInfo, record_flying_laps
    task = {k: data.get(k) for k in ("scenario", "track", "car", "tyre")}
    ids = record_flying_laps(db, {"lap_times": [data["reference_lap_s"]], "valid": [True]}, DriverInfo.reference(), task)
    if data.get("builtin_ai_laps_s"):
        ids += record_flying_laps(db, {"lap_times": data["builtin_ai_laps_s"], "valid": data["builtin_ai_valid_laps"]},
                                  DriverInfo.builtin(), task)
    with LapStore(db) as store:
        path = str(store.path)
    return {"db": path, "lap_ids": ids}


def check_plot_path(path: str) -> None:
    """Check --plot before the (minutes long) computation: a format matplotlib writes, in an existing folder."""
    from pathlib import Path

    from matplotlib.backend_bases import FigureCanvasBase
    formats = sorted(FigureCanvasBase.get_supported_filetypes())
    p = Path(path)
    if p.suffix.lower().lstrip(".") not in formats:
        raise ValueError(f"--plot {path!r}: unknown image format {p.suffix or '(none)'!r}; allowed: {', '.join(formats)}")
    if not p.parent.is_dir():
        raise FileNotFoundError(f"--plot {path!r}: the folder {str(p.parent)!r} does not exist")


def run(args: argparse.Namespace) -> int:
    if args.plot:
        check_plot_path(args.plot)
    data, ref = collect(args)
    if not args.no_store:
        data["store"] = store_laps(data, args.db)
    if args.plot:
        from ..reference.plot import plot_reference
        plot_reference(ref, args.plot)
        data["plot"] = args.plot
    if args.json:
        print(json.dumps(data, indent=2))
        return 0
    print(f"{data['scenario']}: {data['track']} / {data['car']} / {data['tyre']}")
    print(f"  track length        {data['track_length_m']:.1f} m (racing line {data['line_length_m']:.1f} m)")
    print(f"  reference lap       {data['reference_lap_s']:.3f} s  (mean {data['mean_speed_kmh']} km/h, "
          f"max {data['max_speed_kmh']} km/h)")
    if "builtin_ai_laps_s" in data:
        laps = ", ".join(f"{t:.3f}{'' if ok else ' (invalid)'}" for t, ok in
                         zip(data["builtin_ai_laps_s"], data["builtin_ai_valid_laps"]))
        print(f"  built-in AI laps    {laps or 'none completed'}")
        if data["builtin_ai_best_lap_s"] is None:
            print("  built-in AI best    no valid lap")
        else:
            print(f"  built-in AI best    {data['builtin_ai_best_lap_s']:.3f} s  (+{data['builtin_ai_gap_s']:.3f} s, "
                  f"{data['builtin_ai_gap_pct']:+.2f} % on the reference)")
    if "builtin_ai_practice" in data:
        pr = data["builtin_ai_practice"]
        print(f"  practice            {pr['runs']} run{'s' if pr['runs'] != 1 else ''} ({'clean' if pr['clean'] else 'NOT clean'} at the end), "
              f"{100 * pr['slowed_share']:.0f} % of the line slowed, local factor down to {pr['min_local_factor']}")
    if args.plot:
        print(f"  plot                {args.plot}")
    return 0
