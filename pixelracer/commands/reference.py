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
    p.add_argument("--no-ai", action="store_true", help="only the reference lap")
    p.add_argument("--min-time", action="store_true",
                   help="refine the minimum-curvature line toward minimum lap time first (a pattern search; "
                        "about a minute for Spa, progress on stderr)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="PNG", help="draw the racing line coloured by speed and the speed trace")
    p.set_defaults(func=run)


def collect(args: argparse.Namespace) -> tuple[dict, object]:
    """The reference and the built-in AI's laps as plain data (and the Reference)."""
    from ..reference import driver_config_for, run_builtin_ai, scenario_reference
    from ..reference.reference import practice_result
    if args.laps < 1:
        raise ValueError(f"--laps must be >= 1, got {args.laps}")
    ref = scenario_reference(args.scenario, track=args.track, car=args.car, tyre=args.tyre)
    refined = None
    if getattr(args, "min_time", False):
        from ..reference.min_time import refine_reference
        ref, refined = refine_reference(ref, progress=True)
    out = {"scenario": args.scenario, **ref.summary()}
    if refined is not None:
        out["min_time"] = {"min_curvature_lap_s": round(refined.start_lap_time, 3),
                           "gain_s": round(refined.start_lap_time - refined.lap_time, 3),
                           "profile_evaluations": refined.evaluations}
    if not args.no_ai:
        overridden = any((args.track, args.car, args.tyre))
        cfg = driver_config_for(None if overridden else args.scenario, args.speed_factor)
        res = run_builtin_ai(ref, laps=args.laps, config=cfg)
        best = res.best_lap
        out.update({"builtin_ai_speed_factor": cfg.speed_factor,
                    "builtin_ai_laps_s": [round(t, 3) for t in res.lap_times], "builtin_ai_valid_laps": res.valid,
                    "builtin_ai_best_lap_s": None if best is None else round(best, 3),
                    "builtin_ai_gap_s": None if best is None else round(best - ref.lap_time, 3),
                    "builtin_ai_gap_pct": None if best is None else round(100 * (best / ref.lap_time - 1), 2),
                    "builtin_ai_completed": res.completed})
        practice = practice_result(ref, cfg)
        if practice is not None:
            out["builtin_ai_practice"] = {"runs": practice.runs, "clean": practice.clean,
                                          "incidents_per_run": [len(x) for x in practice.incidents],
                                          "min_local_factor": round(float(practice.local_factor.min()), 3),
                                          "slowed_share": round(float((practice.local_factor < 1.0).mean()), 3)}
    return out, ref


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
