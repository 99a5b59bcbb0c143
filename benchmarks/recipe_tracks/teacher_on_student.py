"""The teacher's action on every state a student visits in its own ten-lap evaluation.

    python benchmarks/recipe_tracks/teacher_on_student.py STUDENT --teacher TEACHER [--bin 100] [--out F.json]

drives STUDENT's evaluation as `pixelracer eval --laps 10 --cars 10` does (the same starts, seed --seed) and,
on every control step, also asks TEACHER (a privileged policy: it reads the course points the student's env
computes for its critic) what it would do there. It prints where along the lap the two disagree most (mean
absolute steering and pedal difference per --bin metres, over the steps above 20 km/h before each car
stops) and, for each car that does not finish, both actions through the --before seconds before it stopped.
A student that drives the teacher's line but misses its action in one place shows there; one that goes
wrong earlier, where the teacher's own labels are off its line, shows as a rising disagreement before it.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np
import torch

from pixelracer.analysis.evaluate import as_batch_driver, batched_flying_laps
from pixelracer.train.checkpoint import atomic_json, env_config_from_checkpoint, policy_from_checkpoint

TEACHER_KEYS = ("course", "proprio")


def drive_beside(student: str, teacher: str, seed: int) -> tuple[dict, list[np.ndarray]]:
    """The student's ten-lap summary and, per car, rows (s, speed km/h, lateral, student steer, pedal,
    teacher steer, pedal, tyres off) for every control step."""
    pol, ck = policy_from_checkpoint(student)
    cfg = env_config_from_checkpoint(ck)
    tpol, tck = policy_from_checkpoint(teacher)
    if "image" in tck["obs_shapes"]:
        raise SystemExit(f"--teacher must be a privileged policy (course points, no image); {teacher} reads images")
    inner = as_batch_driver(pol, 10)
    log: list[list[tuple]] = [[] for _ in range(10)]

    def drive(obs, infos):
        a = np.asarray(inner(obs, infos))
        missing = [k for k in TEACHER_KEYS if k not in obs]
        if missing:
            raise SystemExit(f"the student's env gives no {missing}: its checkpoint's env has no course points")
        ta = tpol.act({k: obs[k] for k in TEACHER_KEYS}, deterministic=True)
        for c, info in enumerate(infos):
            log[c].append((float(info["s"]), float(info["speed"]) * 3.6, float(info["lateral_offset"]),
                           float(a[c][0]), float(a[c][1]), float(ta[c][0]), float(ta[c][1]), int(info["tyres_off"])))
        return a

    if hasattr(inner, "reset"):
        drive.reset = inner.reset
    summary = batched_flying_laps(cfg, drive, 10, 10, seed=seed).summary()
    return summary, [np.array(rows) for rows in log]


def _before_stop(rows: np.ndarray) -> tuple[np.ndarray, int | None]:
    """The rows up to the first step below 1 km/h after the first second (the car stopped), and its index."""
    slow = np.where(rows[:, 1] < 1.0)[0]
    slow = slow[slow > 10]
    stop = int(slow[0]) if len(slow) else None
    return (rows[:stop] if stop is not None else rows), stop


def disagreement_by_bin(logs: list[np.ndarray], bin_m: float, length_m: float) -> list[dict]:
    """Mean |student - teacher| steering and pedal per bin of track, over moving steps before each stop."""
    edges = np.arange(0.0, length_m + bin_m, bin_m)
    n, ds, dp = (np.zeros(len(edges)) for _ in range(3))
    for rows in logs:
        rows, _ = _before_stop(rows)
        rows = rows[rows[:, 1] > 20.0]
        b = np.clip(np.digitize(rows[:, 0], edges) - 1, 0, len(edges) - 1)
        np.add.at(n, b, 1)
        np.add.at(ds, b, np.abs(rows[:, 3] - rows[:, 5]))
        np.add.at(dp, b, np.abs(rows[:, 4] - rows[:, 6]))
    return [{"from_m": float(edges[i]), "steps": int(n[i]), "steer": round(float(ds[i] / n[i]), 3),
             "pedal": round(float(dp[i] / n[i]), 3)} for i in range(len(edges)) if n[i] > 0]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("student")
    ap.add_argument("--teacher", required=True, help="the privileged policy whose actions to compare")
    ap.add_argument("--seed", type=int, default=0, help="the evaluation's seed (default 0, pixelracer eval's)")
    ap.add_argument("--bin", type=float, default=100.0, help="metres of track per bin (default 100)")
    ap.add_argument("--before", type=float, default=4.0, help="seconds before a stop to print (default 4)")
    ap.add_argument("--top", type=int, default=8, help="bins to print, most disagreement first (default 8)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    if args.bin <= 0 or args.before <= 0:
        raise SystemExit(f"--bin and --before must be positive, got {args.bin} and {args.before}")
    torch.set_num_threads(args.threads)
    summary, logs = drive_beside(args.student, args.teacher, args.seed)
    length = max(float(r[:, 0].max()) for r in logs if len(r))
    bins = disagreement_by_bin(logs, args.bin, length)
    moving = [r[r[:, 1] > 20.0] for r in (_before_stop(x)[0] for x in logs)]
    allrows = np.concatenate(moving)
    print(f"{args.student}: {summary['valid_laps']}/10 valid, {summary['laps_completed']} completed; mean "
          f"|steer diff| {np.mean(np.abs(allrows[:, 3] - allrows[:, 5])):.3f}, |pedal diff| "
          f"{np.mean(np.abs(allrows[:, 4] - allrows[:, 6])):.3f} (teacher {args.teacher})")
    for b in sorted(bins, key=lambda b: -b["steer"])[:args.top]:
        print(f"  {b['from_m']:6.0f}-{b['from_m'] + args.bin:6.0f} m: steer {b['steer']:.3f} pedal {b['pedal']:.3f} "
              f"({b['steps']} steps)")
    stops = []
    for car in summary["cars"]:
        if car["stop_reason"] == "laps done":
            continue
        rows, stop = _before_stop(logs[car["car"]])
        if stop is None:
            continue
        window = rows[max(0, stop - int(args.before * 10)):]
        stops.append({"car": car["car"], "stopped_at_m": round(float(logs[car["car"]][stop, 0]), 1),
                      "rows": [{"s_m": round(float(x[0]), 1), "speed_kmh": round(float(x[1]), 1),
                                "lateral_m": round(float(x[2]), 2), "student": [round(float(x[3]), 2),
                                round(float(x[4]), 2)], "teacher": [round(float(x[5]), 2), round(float(x[6]), 2)],
                                "tyres_off": int(x[7])} for x in window]})
        print(f"  car {car['car']} stopped at {stops[-1]['stopped_at_m']:.1f} m; steering / pedal, student | teacher:")
        for x in window[::4]:
            print(f"    {x[0]:7.1f} m {x[1]:5.1f} km/h lat {x[2]:+5.2f}  {x[3]:+.2f} {x[4]:+.2f} | {x[5]:+.2f} {x[6]:+.2f}"
                  f"  off {int(x[7])}")
    if args.out:
        atomic_json({"student": args.student, "teacher": args.teacher, "seed": args.seed,
                     "valid_laps": summary["valid_laps"], "laps_completed": summary["laps_completed"],
                     "bin_m": args.bin, "bins": bins, "stops": stops}, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
