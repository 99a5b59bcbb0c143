"""Training runs side by side: each epoch's 2-lap evaluation (filled: valid laps, hollow: completed but
invalid) against wall clock and against gradient steps, with the built-in AI and the reference lap as lines.

    python benchmarks/teacher_student/plot_pair.py LABEL=history.json [LABEL=history.json ...] \
        --out-prefix benchmarks/teacher_student/monza_session17 [--builtin-ai 109.154] [--reference 104.101]

Writes PREFIX_wall.png and PREFIX_grad.png.
"""
from __future__ import annotations

import argparse
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def epochs(path: str) -> list[dict]:
    with open(path) as f:
        h = json.load(f)
    return h["history"] if isinstance(h, dict) else h


def draw(ax, runs: list[tuple[str, list[dict]]], x_of, xlabel: str, ai: float | None, ref: float | None) -> None:
    for i, (label, hist) in enumerate(runs):
        colour = f"C{i}"
        xv, yv, xi, yi = [], [], [], []
        for e in hist:
            laps = e.get("eval_lap_times") or []
            valid = e.get("eval_valid") or [False] * len(laps)
            for t, ok in zip(laps, valid):
                (xv if ok else xi).append(x_of(e))
                (yv if ok else yi).append(t)
        ax.plot(xv, yv, "o", ms=3, color=colour, label=f"{label} (valid)")
        ax.plot(xi, yi, "o", ms=3, mfc="none", color=colour, alpha=0.6, label=f"{label} (invalid)")
    if ai:
        ax.axhline(ai, color="k", ls="--", lw=1, label=f"built-in AI {ai:.2f} s")
    if ref:
        ax.axhline(ref, color="grey", ls=":", lw=1, label=f"reference {ref:.2f} s")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("evaluation lap (s)")
    lo = min([ref or 1e9, ai or 1e9]) - 2
    ax.set_ylim(lo, lo + 30)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", help="LABEL=path/to/history.json")
    ap.add_argument("--out-prefix", required=True)
    ap.add_argument("--builtin-ai", type=float)
    ap.add_argument("--reference", type=float)
    ap.add_argument("--title", default="")
    args = ap.parse_args()
    runs = []
    for spec in args.runs:
        label, sep, path = spec.partition("=")
        if not sep:
            raise SystemExit(f"expected LABEL=history.json, got {spec!r}")
        runs.append((label, epochs(path)))
    for name, x_of, xlabel in (("wall", lambda e: e["wall_s"] / 3600.0, "wall clock (h)"),
                               ("grad", lambda e: e["grad_steps"] / 1000.0, "gradient steps (thousands)")):
        fig, ax = plt.subplots(figsize=(8, 4.5))
        draw(ax, runs, x_of, xlabel, args.builtin_ai, args.reference)
        ax.set_title(args.title, fontsize=9)
        fig.tight_layout()
        fig.savefig(f"{args.out_prefix}_{name}.png", dpi=110)
        plt.close(fig)
        print(f"{args.out_prefix}_{name}.png")


if __name__ == "__main__":
    main()
