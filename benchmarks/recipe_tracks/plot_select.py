"""Valid and completed laps of each kept policy of several runs' ten-lap choices, against gradient steps.

    python benchmarks/recipe_tracks/plot_select.py "label=select.json" ... --out F.png [--title T]

One panel per run group (the label's text before ' s', e.g. 'control s2' and 'control s3' share 'control'), one line
per run: the valid laps (solid) and the completed ones (dashed) of each kept policy (`pixelracer select`'s rows).
"""
from __future__ import annotations

import argparse
import json
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", help="label=path/to/select.json")
    ap.add_argument("--out", required=True)
    ap.add_argument("--title", default=None)
    args = ap.parse_args(argv)
    groups: dict[str, list[tuple[str, list[dict]]]] = {}
    for item in args.runs:
        if "=" not in item:
            ap.error(f"each run is label=select.json, got {item!r}")
        label, path = item.split("=", 1)
        rows = sorted(json.load(open(path))["rows"], key=lambda r: r["grad_steps"])
        groups.setdefault(label.rsplit(" s", 1)[0], []).append((label, rows))
    fig, axes = plt.subplots(1, len(groups), figsize=(4.2 * len(groups), 3.4), sharey=True, squeeze=False)
    for ax, (group, runs) in zip(axes[0], groups.items()):
        for i, (label, rows) in enumerate(runs):
            steps = [r["grad_steps"] / 1000 for r in rows]
            line, = ax.plot(steps, [r["valid_laps"] for r in rows], "o-", label=f"{label}: valid")
            ax.plot(steps, [r["laps_completed"] for r in rows], "x--", color=line.get_color(), alpha=0.6,
                    label=f"{label}: completed")
        ax.set_title(group)
        ax.set_xlabel("gradient steps (thousands)")
        ax.set_ylim(-0.3, 10.3)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[0][0].set_ylabel("laps of 10")
    if args.title:
        fig.suptitle(args.title)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
