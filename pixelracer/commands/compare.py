"""`pixelracer compare`: two or more drivers' laps of one track: lines, time gap, speeds, where time goes.

    pixelracer compare --checkpoint runs/x/best.pt --builtin --reference --out cmp/
    pixelracer compare --scenario monza --reference --builtin --sections 800-1100 2000-2300 --out cmp/ --json
    pixelracer compare --builtin --lap 42 --db laps.sqlite --scenario monza --out cmp/

Drivers, in the order given (the first is the one the gaps are measured against): --checkpoint FILE
(one or several; a training checkpoint or an exported policy, driven deterministically),
--builtin (the built-in AI), --reference (the reference lap: the speed profile along the racing
line), --lap ID (a lap of the lap store --db, with its trajectory). Policies and the built-in AI
drive --laps flying laps (default 1; the fastest valid one is used). The task is the first
checkpoint's, else --scenario (default monza; --track/--car/--tyre override it, or name a task
without a scenario). Writes compare.png (track map with each line and zoomed sections, speed
traces, the gap to the first driver, the time per segment with gains and losses) and compare.json
(lap times, validity, the traces on a common distance grid) into --out. See docs/analysis.md.
"""
from __future__ import annotations

import argparse
import json
import sys

from .options import positive_float


class _AddDriver(argparse.Action):
    """Appends (kind, value) to args.drivers, so drivers keep their command-line order."""

    def __init__(self, option_strings, dest, kind: str, **kw):
        self.kind = kind
        super().__init__(option_strings, dest, **kw)

    def __call__(self, parser, namespace, values, option_string=None):
        drivers = list(getattr(namespace, "drivers", None) or [])
        if values is None or values == []:
            drivers.append((self.kind, None))
        else:
            for v in values if isinstance(values, list) else [values]:
                drivers.append((self.kind, str(v)))
        namespace.drivers = drivers


def add_parser(sub) -> None:
    p = sub.add_parser("compare", help="compare drivers' laps: lines, time gap, speed traces, time won and lost (PNG + JSON)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.set_defaults(drivers=[])
    p.add_argument("--checkpoint", action=_AddDriver, kind="checkpoint", nargs="+", metavar="FILE", dest="drivers",
                   help="a policy checkpoint or exported policy file; give several to compare several")
    p.add_argument("--builtin", action=_AddDriver, kind="builtin", nargs=0, dest="drivers", help="the built-in AI")
    p.add_argument("--reference", action=_AddDriver, kind="reference", nargs=0, dest="drivers",
                   help="the reference lap (speed profile along the racing line)")
    p.add_argument("--lap", action=_AddDriver, kind="lap", nargs="+", type=int, metavar="ID", dest="drivers",
                   help="a lap of the lap store (--db) by its id, with its stored trajectory")
    p.add_argument("--db", metavar="FILE", help="the lap store of --lap (default: the store's default file)")
    p.add_argument("--scenario", help="scenario name (default: the first checkpoint's, else monza)")
    p.add_argument("--track", help="override the scenario's track (name or .yaml/.csv path)")
    p.add_argument("--car", help="override the scenario's car")
    p.add_argument("--tyre", help="override the scenario's tyre compound")
    p.add_argument("--condition", help="time of day / weather (default: the task's)")
    p.add_argument("--sections", nargs="+", default=[], metavar="FROM-TO",
                   help="zoomed sections in metres along the lap (default: 2-3 where the lines differ most)")
    p.add_argument("--laps", type=int, default=1, help="flying laps each policy and the built-in AI drive (default 1)")
    p.add_argument("--max-lap-s", type=positive_float, default=300.0, help="a policy's lap longer than this ends its run (s)")
    p.add_argument("--weights", choices=("average", "current"), default="average",
                   help="the checkpoints' averaged actor (default) or the actor as last trained")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder for compare.png and compare.json")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..analysis.checkpoint_eval import prepare_out_dir
    from ..analysis.compare import DriverSpec, compare_drivers, summary_of, write_outputs
    specs = [DriverSpec(kind, value) for kind, value in args.drivers]
    if len(specs) < 2:
        raise ValueError("compare needs two or more drivers: --checkpoint FILE, --builtin, --reference, --lap ID")
    prepare_out_dir(args.out)

    def progress(tr):
        if not args.json:
            lap = f"{tr.lap_s:.3f} s" if tr.lap_s is not None else f"no lap (reached {tr.reach_m:.0f} m)"
            print(f"  {tr.label}: {lap}{'' if tr.valid else ' (invalid)'}", file=sys.stderr)

    report, traces, ref = compare_drivers(specs, args.scenario, args.track, args.car, args.tyre, args.condition,
                                          args.sections, args.laps, args.max_lap_s, args.db, args.weights, progress)
    out = write_outputs(report, traces, ref, args.out)
    if args.json:
        print(json.dumps(summary_of(report), indent=2))
        return 0
    task = report["task"]
    print(f"compare on {report['track_name']} ({task.get('scenario') or 'no scenario'}): {task['car']}, {task['tyre']}; "
          f"gaps to {report['first_driver']}")
    for d in report["drivers"]:
        lap = f"{d['lap_s']:.3f} s" if d["lap_s"] is not None else "no lap"
        gap = "" if d["gap_to_first_s"] is None or d is report["drivers"][0] else f"  gap {d['gap_to_first_s']:+.3f} s"
        grass = d.get("two_tyres_off_s")
        grass = f"  {grass:.1f} s with two or more tyres off" if grass else ""
        print(f"  {d['label']:<28} {lap}{'' if d['valid'] else ' (invalid)'}{gap}{grass}")
        for what in ("most_gained", "most_lost"):
            if d[what]:
                print(f"      {what.replace('_', ' ')}: " + ", ".join(f"{x['segment']} {x['delta_s']:+.3f} s" for x in d[what]))
    print("sections: " + ", ".join(f"{s['from_m']:.0f}-{s['to_m']:.0f} m" for s in report["sections"])
          + f" ({report['sections_chosen']})")
    print(f"wrote {out['plot']} and {out['json']} in {report['wall_s']:.1f} s")
    return 0
