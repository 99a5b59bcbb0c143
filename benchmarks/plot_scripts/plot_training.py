"""Plot evaluation curves over wall-clock time from run folders (their history.json) or history files.

    python benchmarks/plot_scripts/plot_training.py runs/monza_privileged runs/monza_vision \
        -o benchmarks/monza_issue6/monza_training.png [--builtin-ai S] [--reference S]
    python benchmarks/plot_scripts/plot_training.py benchmarks/monza_issue6/monza_r2_vision_history.json ...   # committed histories

Top: the best valid flying lap of each epoch's evaluation (s); bottom: the evaluation's progress (m).
`--chain`: each curve starts where the one before it ended (a two-stage run's teacher, then its
student, whose own clock and step counter start at zero), so the axis is the whole budget.
`--title` names the figure (a scenario).
"""
from __future__ import annotations

import argparse
import json
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="run folders, or history files (*_history.json, history.json)")
    p.add_argument("-o", "--out", required=True, help="the figure")
    p.add_argument("--builtin-ai", type=float, default=None, help="built-in AI best lap (s), drawn as a line")
    p.add_argument("--reference", type=float, default=None, help="reference lap (s), drawn as a line")
    p.add_argument("--x", choices=("wall", "grad"), default="wall",
                   help="horizontal axis: wall-clock minutes (default) or thousands of gradient steps "
                        "(compares runs on machines of different speed)")
    p.add_argument("--chain", action="store_true",
                   help="start each curve where the previous one ended (teacher, then student)")
    p.add_argument("--title", default=None, help="the figure's title")
    a = p.parse_args()
    start = 0.0
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for run in a.runs:
        path = run if os.path.isfile(run) else os.path.join(run, "history.json")
        with open(path) as f:
            hist = json.load(f)["history"]
        label = os.path.basename(os.path.normpath(run))
        if os.path.isfile(run):
            label = label.removesuffix(".json").removesuffix("_history").removesuffix("history").rstrip("_") or run
        t = [start + (h["wall_s"] / 60 if a.x == "wall" else h["grad_steps"] / 1000) for h in hist]
        if a.chain and t:
            start = t[-1]
        laps = [h.get("eval_best_valid_lap_s") for h in hist]
        ax1.plot([x for x, y in zip(t, laps) if y is not None], [y for y in laps if y is not None], "o-", label=label)
        ax2.plot(t, [h.get("eval_progress_m", 0) for h in hist], "o-", label=label)
    for v, name, style in ((a.builtin_ai, "built-in AI", "--"), (a.reference, "reference lap", ":")):
        if v is not None:
            ax1.axhline(v, color="k", linestyle=style, label=name)
    ax1.set_ylabel("best valid flying lap (s)")
    ax2.set_ylabel("evaluation progress (m)")
    ax2.set_xlabel("wall-clock time (min)" if a.x == "wall" else "gradient steps (thousands)")
    ax1.legend()
    ax2.legend()
    if a.title:
        ax1.set_title(a.title)
    fig.tight_layout()
    fig.savefig(a.out, dpi=120)
    print(a.out)


if __name__ == "__main__":
    main()
