"""`pixelracer gradcam`: Guided Grad-CAM of a vision policy at track positions (the paper's appendix).

    pixelracer gradcam --checkpoint runs/x/best.pt --sections 150-539 "Rettifilo" --out gradcam/
    pixelracer gradcam --checkpoint runs/x/best.pt --s 100 900 2000 --line centre --out gradcam/ --json

For each strip (the --s positions; each --sections section, FROM-TO metres or a named corner of the
track, --frames frames across it; with neither, --frames frames around the lap) it renders the
policy's ego frames on the racing line (or the centre line) at the reference speed, explains the
steering and pedal actions with Captum's Guided Grad-CAM, and writes gradcam_<strip>.png (the
frames and, in pink, the top --top of each action's map) and gradcam.json (per-frame numbers).
Needs Captum: pip install 'pixelracer[analysis]'. See docs/analysis.md.
"""
from __future__ import annotations

import argparse
import json

from .options import finite_float


def add_parser(sub) -> None:
    p = sub.add_parser("gradcam", help="Guided Grad-CAM pictures of where a vision policy looks (PNG + JSON)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True, help="a checkpoint of a vision (or symmetric) agent")
    p.add_argument("--s", type=finite_float, nargs="+", default=[], metavar="M",
                   help="arc lengths along the lap (m): one strip of these frames")
    p.add_argument("--sections", nargs="+", default=[], metavar="NAME",
                   help="sections, one strip each: FROM-TO in metres (e.g. 899-993) or a named corner of the track")
    p.add_argument("--frames", type=int, default=5, help="frames per section (default 5)")
    p.add_argument("--line", choices=("racing", "centre"), default="racing",
                   help="where the car stands: on the racing line (default) or the centre line")
    p.add_argument("--speed", type=finite_float, default=None,
                   help="speed of the car (m/s; default: the reference speed profile's there)")
    p.add_argument("--top", type=finite_float, default=0.8,
                   help="share of each map's range shown (default 0.8: the paper's top 80 %%)")
    p.add_argument("--explain", choices=("value", "magnitude"), default="value",
                   help="value: what raises the action (the paper); magnitude: what pushes it further the way it goes")
    p.add_argument("--weights", choices=("average", "current"), default="average",
                   help="the averaged actor (default) or the actor as last trained")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder for the PNGs and gradcam.json")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..analysis.gradcam import CaptumMissing, gradcam_study, require_captum
    try:
        require_captum()
    except CaptumMissing as exc:
        raise ValueError(str(exc)) from None
    study = gradcam_study(args.checkpoint, args.out, args.s, args.sections, args.frames, args.line, args.speed,
                          args.top, args.explain, args.weights)
    if args.json:
        print(json.dumps({**study.summary, "figures": study.figures, "json": study.json_path}, indent=2))
        return 0
    s = study.summary
    print(f"Guided Grad-CAM of {s['agent']} ({s['weights']} actor) on {s['task']}, layer {s['layer']}, "
          f"{s['line']} line, explain {s['explain']}")
    for strip in s["strips"]:
        print(f"  {strip['label']}: {len(strip['frames'])} frames -> {strip['figure']}")
        for fr in strip["frames"]:
            parts = [f"{a} {fr['action'][a]:+.3f} (marked {fr['attribution'][a]['marked_share']:.1%})"
                     for a in fr["action"]]
            print(f"    s = {fr['s_m']:7.1f} m, {fr['speed_mps'] * 3.6:5.0f} km/h: " + ", ".join(parts))
    print(f"wrote {len(study.figures)} figures and {study.json_path} in {s['wall_s']:.1f} s")
    return 0
