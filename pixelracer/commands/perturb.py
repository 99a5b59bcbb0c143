"""`pixelracer perturb`: the paper's perturbation study of one or several policies.

    pixelracer perturb --checkpoint runs/x/best.pt --kind noise --levels 0 2 4 6 8 --laps 3 --out study/
    pixelracer perturb --checkpoint runs/s0/best.pt runs/s1/best.pt --kind dropout --laps 2 --out study/
    pixelracer perturb --checkpoint runs/x/best.pt --kind time-of-day --levels day_clear dusk night --out study/

Kinds and their levels: noise (% multiplicative Gaussian noise on the on-board values; default
0 2 4 6 8), dropout (% of pixels black at random; 0 5 10 20), gradcam-dropout (% of pixels with the
highest Guided Grad-CAM black; 0 1 2 5; needs Captum), time-of-day (conditions; default the
trained one and every other), cars (car models; default the trained car and the paper's four).
Other cars on track are not supported (the renderer draws no cars): --kind traffic says so.
Each level drives --laps flying laps per checkpoint and reports the completion share, the course
coverage and the completed lap times; perturb_<kind>.json and perturb_<kind>.png go to --out.
See docs/analysis.md.
"""
from __future__ import annotations

import argparse
import json
import sys

from .options import positive_float


def add_parser(sub) -> None:
    from ..analysis.perturb import DEFAULT_STUCK_S, KINDS
    p = sub.add_parser("perturb", help="perturbation study: noise, pixel dropout, Grad-CAM dropout, time of day, cars",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True, nargs="+", metavar="FILE",
                   help="one or several checkpoints (several: their runs are pooled per level, as the paper pools "
                        "seeds)")
    p.add_argument("--kind", required=True, choices=KINDS, help="what to perturb")
    p.add_argument("--levels", nargs="+", default=None, metavar="LEVEL",
                   help="percentages (noise, dropout, gradcam-dropout) or names (time-of-day, cars)")
    p.add_argument("--laps", type=int, default=1, help="flying laps per checkpoint and level (default 1)")
    p.add_argument("--max-lap-s", type=positive_float, default=None,
                   help="a lap longer than this ends the run (s; default: the lap length at 10 m/s)")
    p.add_argument("--stuck-s", type=positive_float, default=DEFAULT_STUCK_S,
                   help=f"a run ends when the car gains less than 1 m in this time (s; default {DEFAULT_STUCK_S:g})")
    p.add_argument("--seed", type=int, default=0, help="seed of the random perturbations")
    p.add_argument("--weights", choices=("average", "current"), default="average",
                   help="the averaged actor (default) or the actor as last trained")
    p.add_argument("--explain", choices=("value", "magnitude"), default="value",
                   help="gradcam-dropout: rank pixels by the Guided Grad-CAM of the actions (value, the paper) or of "
                        "their magnitudes (what pushes each action further the way it goes)")
    p.add_argument("--threads", type=int, default=1,
                   help="torch threads (default 1: the policy acts on one frame at a time, fastest on one thread)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder for perturb_<kind>.json and .png")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..analysis.perturb import check_kind, perturbation_study, write_study
    check_kind(args.kind)
    if args.kind == "gradcam-dropout":
        from ..analysis.gradcam import CaptumMissing, require_captum
        try:
            require_captum()
        except CaptumMissing as exc:
            raise ValueError(str(exc)) from None
    if args.threads < 1:
        raise ValueError(f"--threads must be >= 1, got {args.threads}")
    import torch
    torch.set_num_threads(args.threads)
    log = (lambda line: print(line, file=sys.stderr)) if args.json else print
    result = perturbation_study(args.checkpoint, args.kind, args.levels, args.laps, args.max_lap_s, args.stuck_s,
                                args.seed, args.weights, args.explain, progress=log)
    json_path, png_path = write_study(result, args.out)
    if args.json:
        print(json.dumps({**result, "json": json_path, "figure": png_path}, indent=2))
        return 0
    print(f"wrote {json_path} and {png_path} in {result['wall_s']:.1f} s")
    return 0
