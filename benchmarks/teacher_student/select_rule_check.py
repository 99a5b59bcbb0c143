"""Each kept policy of the twenty-seventh session's students (seeds 1-3) on three sets of starts: the ten-lap
selection's (start seed 0), ten laps from start seed 1 and twenty held-out laps from start seed 2.

    python benchmarks/teacher_student/select_rule_check.py      # from the repository root
"""
from __future__ import annotations

import json

B = "benchmarks/teacher_student"


def rows_by_step(path: str) -> dict[int, dict]:
    with open(path) as f:
        return {r["grad_steps"]: r for r in json.load(f)["rows"]}


def laps(row: dict) -> str:
    return f"{row['valid_laps']}/{row['laps_requested']} {row['mean_valid_lap_s'] or 0:.3f}"


def main() -> None:
    for seed in (1, 2, 3):
        first = f"{B}/monza_stu_pn25_s3_select.json" if seed == 3 else f"{B}/monza_stu_pn25_s{seed}_select_2threads.json"
        a = rows_by_step(first)
        b = rows_by_step(f"{B}/monza_stu_pn25_s{seed}_kept_starts1.json")
        c = rows_by_step(f"{B}/monza_stu_pn25_s{seed}_kept_starts2_20laps.json")
        print(f"seed {seed}")
        for step in sorted(a):
            both = a[step]["valid_laps"] + b[step]["valid_laps"]
            print(f"  {step:6d}  starts0 {laps(a[step])} | starts1 {laps(b[step])} | 20-lap {both}/20 | "
                  f"held-out starts2 {laps(c[step])}")


if __name__ == "__main__":
    main()
