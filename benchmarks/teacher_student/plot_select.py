"""Kept policies of several student runs side by side: each policy's ten-lap mean (from the runs'
`select.json`, written by `pixelracer select` or by a `--select-laps` training) against its gradient step,
filled where every lap was valid and hollow otherwise, labelled with valid/requested laps; the built-in AI
and the reference lap as lines.

    python benchmarks/teacher_student/plot_select.py LABEL=select.json [LABEL=select.json ...] \
        --out benchmarks/teacher_student/monza_session27_select.png [--builtin-ai 109.154] [--reference 104.101]
"""
from __future__ import annotations

import argparse
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def rows(path: str) -> list[dict]:
    """The ranking's rows sorted by gradient step; policies with no valid lap are dropped (no mean)."""
    with open(path) as f:
        data = json.load(f)
    kept = [r for r in data["rows"] if r.get("mean_valid_lap_s")]
    return sorted(kept, key=lambda r: r["grad_steps"])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="LABEL=path/to/select.json")
    p.add_argument("--out", required=True)
    p.add_argument("--builtin-ai", type=float)
    p.add_argument("--reference", type=float)
    p.add_argument("--title", default="kept policies, ten laps each")
    a = p.parse_args()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for i, spec in enumerate(a.runs):
        label, _, path = spec.partition("=")
        if not path:
            p.error(f"{spec!r}: expected LABEL=path/to/select.json")
        colour = f"C{i}"
        pts = rows(path)
        ax.plot([r["grad_steps"] for r in pts], [r["mean_valid_lap_s"] for r in pts], "-", color=colour, lw=0.8,
                alpha=0.5)
        for r in pts:
            full = r["valid_laps"] == r["laps_requested"]
            ax.plot(r["grad_steps"], r["mean_valid_lap_s"], "o", ms=6, color=colour, mfc=colour if full else "none")
            ax.annotate(f"{r['valid_laps']}/{r['laps_requested']}", (r["grad_steps"], r["mean_valid_lap_s"]),
                        textcoords="offset points", xytext=(4, 4), fontsize=7, color=colour)
        ax.plot([], [], "o", color=colour, label=label)
    if a.builtin_ai:
        ax.axhline(a.builtin_ai, color="k", ls="--", lw=1, label=f"built-in AI {a.builtin_ai:.2f} s")
    if a.reference:
        ax.axhline(a.reference, color="grey", ls=":", lw=1, label=f"reference {a.reference:.2f} s")
    ax.set_xlabel("gradient steps of the kept policy")
    ax.set_ylabel("mean valid lap (s); filled: every lap valid")
    ax.set_title(a.title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(a.out, dpi=120)
    print(a.out)


if __name__ == "__main__":
    main()
