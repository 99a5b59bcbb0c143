"""`pixelracer report`: one static HTML file of a run, a study or a scenario (figures embedded, no
external resources: it opens offline in any browser, and can be sent as one file).

    pixelracer report runs/monza_vision --out report.html          # a training run
    pixelracer report eval/ --out eval.html                        # a study: pixelracer eval/perturb/gradcam --out
    pixelracer report monza --out monza.html                       # a scenario: reference, built-in AI, leaderboard

A run's report: summary and configuration (config.json), training curves (history.json), the
evaluation laps against the built-in AI and the reference lap (eval.json files in the folder,
else the epochs' evaluations), the leaderboard of its course from the lap store (--db), a short
GIF of its best checkpoint driving a flying lap, and every figure in the folder. See docs/report.md.
"""
from __future__ import annotations

import argparse
import os
import sys

from .options import positive_float


def add_parser(sub) -> None:
    p = sub.add_parser("report", help="one static HTML report of a run, a study or a scenario",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("target", metavar="RUN_OR_STUDY_OR_SCENARIO",
                   help="a run folder (pixelracer train --out), a study folder (eval/perturb/gradcam --out) or a scenario")
    p.add_argument("--out", required=True, metavar="FILE.html", help="the report")
    p.add_argument("--db", metavar="FILE", help="the lap store (default: the user's data folder)")
    p.add_argument("--no-gif", action="store_true", help="leave out the GIF of the best lap")
    p.add_argument("--gif-size", type=int, default=96, help="the GIF's ego view in pixels (32-256; default 96)")
    p.add_argument("--gif-seconds", type=positive_float, default=5.0, help="the GIF's length (default 5 s)")
    p.add_argument("--no-reference", action="store_true",
                   help="do not compute the reference lap and the built-in AI (about 15 s for a scenario)")
    p.set_defaults(func=run)


def check_out(path: str) -> None:
    """--out must be an .html file in an existing folder (checked before anything is computed)."""
    if not path.lower().endswith((".html", ".htm")):
        raise ValueError(f"--out must end in .html, got {path!r}")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise FileNotFoundError(f"--out {path!r}: the folder {folder!r} does not exist")


def run(args: argparse.Namespace) -> int:
    from ..report.build import Options, build_report, classify, write_report
    check_out(args.out)
    if not 32 <= args.gif_size <= 256:
        raise ValueError(f"--gif-size must lie in [32, 256], got {args.gif_size}")
    target = classify(args.target)
    options = Options(gif=not args.no_gif, gif_size=args.gif_size, gif_seconds=args.gif_seconds,
                      reference=not args.no_reference)
    page = build_report(args.target, db=args.db, options=options,
                        progress=lambda msg: print(msg, file=sys.stderr, flush=True))
    out = write_report(page, args.out)
    size = os.path.getsize(out)
    print(f"wrote {out} ({size / 1e6:.2f} MB): report of the {target.kind} {args.target} "
          f"({', '.join(t for _, t, _ in page.sections)})")
    return 0
