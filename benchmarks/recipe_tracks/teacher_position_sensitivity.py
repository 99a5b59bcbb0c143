"""How sharply a privileged teacher's action depends on where exactly the car is, on a student's own states.

    python benchmarks/recipe_tracks/teacher_position_sensitivity.py STUDENT --teachers T1 T2 ... \
        [--lat 0.5] [--long 3] [--bin 100] [--out F.json]

drives STUDENT's ten-lap evaluation (as `pixelracer eval --laps 10 --cars 10`, seed --seed) and, on every
control step above 20 km/h before a car stops, asks each teacher for its action on the course points as
seen from the car moved --lat metres left and right, and --long metres forward and back
(`pixelracer.agent.course_noise.displace_course`). It reports, per teacher, the mean absolute change of
steering and pedal between the two lateral and between the two longitudinal displacements, over the lap
and per --bin metres. A vision student places the car from 64x64 pixels only to within about such
errors: where a teacher's action changes a lot within them, the student cannot tell which action is
right. All teachers are asked on the same states, so they compare with each other.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np
import torch

from pixelracer.agent.course_noise import displace_course
from pixelracer.analysis.evaluate import as_batch_driver, batched_flying_laps
from pixelracer.train.checkpoint import atomic_json, env_config_from_checkpoint, policy_from_checkpoint

TEACHER_KEYS = ("course", "proprio")
# (name, dx, dy) pairs of displacements whose actions are compared
PAIRS = (("lateral", (0.0, 1.0), (0.0, -1.0)), ("longitudinal", (1.0, 0.0), (-1.0, 0.0)))


def _displaced(course: np.ndarray, dx: float, dy: float) -> np.ndarray:
    c = torch.as_tensor(course, dtype=torch.float32)
    col = torch.ones(c.shape[0], 1)
    return displace_course(c, dx * col, dy * col, 0.0 * col).numpy()


def drive_and_probe(student: str, teachers: list[str], lat: float, long: float, seed: int):
    """The student's summary and, per car, rows (s, speed km/h, then per teacher and pair: d steer, d pedal)."""
    pol, ck = policy_from_checkpoint(student)
    cfg = env_config_from_checkpoint(ck)
    tpols = [policy_from_checkpoint(t)[0] for t in teachers]
    inner = as_batch_driver(pol, 10)
    log: list[list[list[float]]] = [[] for _ in range(10)]
    scale = {"lateral": lat, "longitudinal": long}

    def drive(obs, infos):
        a = np.asarray(inner(obs, infos))
        missing = [k for k in TEACHER_KEYS if k not in obs]
        if missing:
            raise SystemExit(f"the student's env gives no {missing}: its checkpoint's env has no course points")
        diffs = []
        for tpol in tpols:
            for name, (ax, ay), (bx, by) in PAIRS:
                m = scale[name]
                acts = [tpol.act({"proprio": obs["proprio"], "course": _displaced(obs["course"], m * x, m * y)},
                                 deterministic=True) for x, y in ((ax, ay), (bx, by))]
                diffs.append(np.abs(np.asarray(acts[0]) - np.asarray(acts[1])))
        for c, info in enumerate(infos):
            row = [float(info["s"]), float(info["speed"]) * 3.6]
            for d in diffs:
                row += [float(d[c][0]), float(d[c][1])]
            log[c].append(row)
        return a

    if hasattr(inner, "reset"):
        drive.reset = inner.reset
    summary = batched_flying_laps(cfg, drive, 10, 10, seed=seed).summary()
    return summary, [np.array(rows) for rows in log]


def moving_rows(rows: np.ndarray) -> np.ndarray:
    """The steps above 20 km/h before the car first stops (below 1 km/h after its first second)."""
    slow = np.where(rows[:, 1] < 1.0)[0]
    slow = slow[slow > 10]
    rows = rows[:int(slow[0])] if len(slow) else rows
    return rows[rows[:, 1] > 20.0]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("student")
    ap.add_argument("--teachers", nargs="+", required=True, help="privileged policies to probe")
    ap.add_argument("--lat", type=float, default=0.5, help="metres left and right (default 0.5)")
    ap.add_argument("--long", type=float, default=3.0, help="metres forward and back (default 3)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--bin", type=float, default=100.0)
    ap.add_argument("--top", type=int, default=6, help="bins to print per teacher, most sensitive first")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    if args.lat <= 0 or args.long <= 0 or args.bin <= 0:
        raise SystemExit("--lat, --long and --bin must be positive")
    torch.set_num_threads(args.threads)
    summary, logs = drive_and_probe(args.student, args.teachers, args.lat, args.long, args.seed)
    rows = np.concatenate([moving_rows(r) for r in logs if len(r)])
    edges = np.arange(0.0, rows[:, 0].max() + args.bin, args.bin)
    b = np.clip(np.digitize(rows[:, 0], edges) - 1, 0, len(edges) - 1)
    print(f"states: {len(rows)} steps of {args.student} ({summary['valid_laps']}/10 valid); "
          f"displacements +-{args.lat} m across, +-{args.long} m along")
    result = {"student": args.student, "seed": args.seed, "lat_m": args.lat, "long_m": args.long, "bin_m": args.bin,
              "steps": int(len(rows)), "teachers": []}
    for t, teacher in enumerate(args.teachers):
        entry = {"teacher": teacher}
        for p, (name, _, _) in enumerate(PAIRS):
            col = 2 + 4 * t + 2 * p
            steer, pedal = rows[:, col], rows[:, col + 1]
            per_bin = []
            for i in range(len(edges)):
                sel = b == i
                if sel.any():
                    per_bin.append({"from_m": float(edges[i]), "steps": int(sel.sum()),
                                    "steer": round(float(steer[sel].mean()), 3), "pedal": round(float(pedal[sel].mean()), 3)})
            entry[name] = {"steer": round(float(steer.mean()), 4), "pedal": round(float(pedal.mean()), 4), "bins": per_bin}
            top = sorted(per_bin, key=lambda x: -x["steer"])[:args.top]
            print(f"{teacher} {name}: mean |d steer| {steer.mean():.4f}, |d pedal| {pedal.mean():.4f}; most: "
                  + ", ".join(f"{x['from_m']:.0f} m {x['steer']:.3f}" for x in top))
        result["teachers"].append(entry)
    if args.out:
        atomic_json(result, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
