"""Median of each run's best valid 2-lap evaluation lap by stretch of gradient steps.

Compares training runs step for step where single epochs are noisy: per run, the median of its
epochs' best valid lap in each stretch, and how many epochs had a valid lap at all.

    python benchmarks/recipe_tracks/stretch_medians.py "flat s0=spa_v2_em05_s0_teacher_history.json" \
        "rising s0=spa_v2_em05r_s0_teacher_history.json" [--stretch-k 20] [--json OUT]

Paths are read as given, then relative to this folder.
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from pixelracer.train.checkpoint import atomic_json

HERE = Path(__file__).parent


def read_epochs(path: str) -> list[dict]:
    """The epoch list of a history.json (a dict with 'history', or a bare list)."""
    p = Path(path)
    if not p.exists():
        p = HERE / path
    data = json.loads(p.read_text())
    return data["history"] if isinstance(data, dict) else data


def stretch_medians(epochs: list[dict], stretch: int, last_step: int) -> list[dict]:
    """Median best valid lap and counts of the epochs in each stretch (lo, lo + stretch] of steps."""
    rows = []
    for lo in range(0, last_step, stretch):
        hi = min(lo + stretch, last_step)
        inside = [e for e in epochs if lo < e["grad_steps"] <= hi]
        laps = [e["eval_best_valid_lap_s"] for e in inside if e.get("eval_best_valid_lap_s")]
        rows.append({"from_step": lo, "to_step": hi, "epochs": len(inside), "epochs_with_valid_lap": len(laps),
                     "median_valid_lap_s": statistics.median(laps) if laps else None})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", metavar="LABEL=HISTORY", help="a label and a history.json")
    parser.add_argument("--stretch-k", type=int, default=20, help="stretch length in thousands of steps (default 20)")
    parser.add_argument("--json", type=Path, help="also write the table to this JSON file")
    args = parser.parse_args()
    if args.stretch_k <= 0:
        parser.error(f"--stretch-k must be a positive number of thousands of steps, got {args.stretch_k}")
    runs = {}
    for item in args.runs:
        label, sep, path = item.partition("=")
        if not sep or not label or not path:
            parser.error(f"each run is LABEL=HISTORY (for example 'flat s0=history.json'), got {item!r}")
        runs[label] = read_epochs(path)
    last = max(e["grad_steps"] for epochs in runs.values() for e in epochs)
    table = {label: stretch_medians(epochs, args.stretch_k * 1000, last) for label, epochs in runs.items()}
    width = max(len(label) for label in table)
    heads = [f"{r['from_step'] // 1000}-{r['to_step'] // 1000}k" for r in next(iter(table.values()))]
    print(" " * width + "  " + "  ".join(f"{h:>8}" for h in heads))
    for label, rows in table.items():
        cells = [f"{r['median_valid_lap_s']:8.1f}" if r["median_valid_lap_s"] else "       -" for r in rows]
        print(f"{label:<{width}}  " + "  ".join(cells))
    if args.json:
        atomic_json(table, str(args.json))


if __name__ == "__main__":
    main()
