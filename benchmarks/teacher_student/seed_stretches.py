"""Median 2-lap valid evaluation lap of each Monza teacher seed by stretch of gradient steps.

Asks whether a teacher's final pace can be told from its early laps (a screen of seeds at,
say, 80k steps). Reads the committed histories of the README command's teacher seeds (6 and 7 from `--teachers 2`)
(seeds 0 and 1 ran as a run to 100k and a branch of its snapshot: their two histories are
joined, each epoch counted once) and prints, per seed, its 10-lap best-epoch figure and the
median of its epochs' best valid 2-lap lap in each stretch, with how many epochs had one.

    python benchmarks/teacher_student/seed_stretches.py [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from pixelracer.train.checkpoint import atomic_json

HERE = Path(__file__).parent
SEEDS = {  # seed: (history files, best epoch's 10-lap mean in s, from the *_best_eval.json files)
    0: (["monza_p_ls50_s0_history.json", "monza_p_ls50br_pn25_s0_history.json"], 109.35),
    1: (["monza_p_ls50_s1_history.json", "monza_p_ls50br_pn25_s1_history.json"], 113.12),
    2: (["monza_v2_s2_teacher_history.json"], 112.16),
    3: (["monza_v2_s3_teacher_history.json"], 113.53),
    4: (["monza_v2_s4_teacher_history.json"], 112.81),
    5: (["monza_hold_s5_teacher_history.json"], 114.19),
    6: (["monza_v2_t2_s6_teacher_history.json"], 114.85),      # --teachers 2, side by side with seed 7
    7: (["monza_v2_t2_s7_teacher_history.json"], 112.24),      # its 10 laps: only 4 valid (teacher_choice.json)
}
STRETCHES_K = [(20, 40), (40, 60), (60, 80), (80, 100), (100, 120), (120, 140), (140, 160), (160, 173)]


def epochs_by_step(files: list[str]) -> dict[int, dict]:
    """The epochs of one seed keyed by gradient step; a later file's epoch replaces an earlier one's."""
    epochs: dict[int, dict] = {}
    for name in files:
        for epoch in json.loads((HERE / name).read_text())["history"]:
            epochs[int(epoch["grad_steps"])] = epoch
    return epochs


def stretch_medians(epochs: dict[int, dict]) -> list[dict]:
    """Median best valid 2-lap lap and counts of the epochs in each stretch of STRETCHES_K."""
    rows = []
    for lo, hi in STRETCHES_K:
        inside = [e for step, e in epochs.items() if lo * 1000 < step <= hi * 1000]
        laps = [e["eval_best_valid_lap_s"] for e in inside if e.get("eval_best_valid_lap_s")]
        rows.append({"from_k": lo, "to_k": hi, "epochs": len(inside), "epochs_with_valid_lap": len(laps),
                     "median_valid_lap_s": statistics.median(laps) if laps else None})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, help="also write the table to this JSON file")
    args = parser.parse_args()
    table = {str(seed): {"teacher_10_lap_mean_s": final, "stretches": stretch_medians(epochs_by_step(files))}
             for seed, (files, final) in SEEDS.items()}
    print("seed  10 laps  " + "  ".join(f"{lo:>3}-{hi}k" for lo, hi in STRETCHES_K))
    for seed, row in table.items():
        cells = [f"{s['median_valid_lap_s']:7.1f}" if s["median_valid_lap_s"] else "      -"
                 for s in row["stretches"]]
        print(f"{seed:>4}  {row['teacher_10_lap_mean_s']:7.2f}  " + "  ".join(cells))
    if args.json:
        atomic_json(table, str(args.json))


if __name__ == "__main__":
    main()
