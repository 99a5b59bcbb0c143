"""`pixelracer curves`: training curves over seeds (mean best valid lap per epoch, 95 % t band).

    pixelracer curves runs/s0 runs/s1 runs/s2 --out curves.png [--x wall|grad|env]
                      [--builtin-ai S] [--reference S] [--json]

Reads each run's history.json (a run folder, or a history file), aligns the runs by epoch and
draws the mean over runs of each epoch's best valid evaluation lap with its 95 % confidence band,
next to the built-in AI and reference laps when given. The figure's data goes into a JSON file
beside it (curves.png -> curves.json).
"""
from __future__ import annotations

import argparse
import json
import os

from .options import positive_float


def add_parser(sub) -> None:
    from ..analysis.curves import X_AXES
    p = sub.add_parser("curves", help="training curves over seeds with a 95 %% confidence band", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", metavar="RUN_DIR", help="run folders of `pixelracer train` (or history files)")
    p.add_argument("--out", required=True, metavar="FILE.png", help="the figure (any format matplotlib writes)")
    p.add_argument("--x", choices=tuple(X_AXES), default="wall",
                   help="horizontal axis: wall-clock minutes (default), thousands of gradient steps or of env steps")
    p.add_argument("--builtin-ai", type=positive_float, metavar="S", help="the built-in AI's lap (s), drawn as a line")
    p.add_argument("--reference", type=positive_float, metavar="S", help="the reference lap (s), drawn as a line")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..analysis.checkpoint_eval import atomic_write_json
    from ..analysis.curves import history_path, load_history, plot_seed_curve, seed_curve
    from .reference import check_plot_path
    check_plot_path(args.out)
    paths = [history_path(r) for r in args.runs]
    points = seed_curve([load_history(p) for p in paths], x=args.x)
    plot_seed_curve(points, args.out, x=args.x, builtin_ai_s=args.builtin_ai, reference_s=args.reference,
                    runs=len(paths))
    data_path = os.path.splitext(args.out)[0] + ".json"
    summary = {"runs": args.runs, "histories": paths, "x": args.x, "builtin_ai_s": args.builtin_ai,
               "reference_s": args.reference, "epochs": [p.to_dict() for p in points], "out": args.out,
               "data": data_path}
    atomic_write_json(summary, data_path)
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(f"{len(paths)} runs, {len(points)} epochs -> {args.out} (data: {data_path})")
    print(f"epoch  {args.x:>12}  runs  valid  mean lap (s)  95 % interval (s)")
    for p in points:
        mean = "-" if p.mean_s is None else f"{p.mean_s:.3f}"
        ci = "-" if p.ci_low_s is None else f"{p.ci_low_s:.3f}-{p.ci_high_s:.3f}"
        print(f"{p.epoch:5d}  {p.x:12.1f}  {p.runs:4d}  {p.valid_runs:5d}  {mean:>12}  {ci}")
    return 0
