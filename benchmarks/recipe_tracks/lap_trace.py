"""A policy's lap from one of the ten-lap evaluation's car starts, printed between two track positions.

    python benchmarks/recipe_tracks/lap_trace.py CKPT --car 3 --from 2380 --to 2530 [--every 3] [--out F.json]

drives CKPT deterministically in one env (`line_vs_ai.record_lap`) from car --car's start of
`analysis.evaluate.car_starts` (seed 0, as `pixelracer eval` places ten cars) and prints every --every control
steps between --from and --to metres: position, speed, lateral offset, steering, pedal and tyres off. To set a
student's trace beside its teacher's at the place where the student fails.
"""
from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "teacher_student"))
from line_vs_ai import record_lap  # noqa: E402

from pixelracer.analysis.evaluate import car_starts  # noqa: E402
from pixelracer.env import RacingEnv  # noqa: E402
from pixelracer.env.flying_lap import FlyingLapProtocol, FlyingStart, flying_lap_config, policy_driver  # noqa: E402
from pixelracer.reference.reference import scenario_reference  # noqa: E402
from pixelracer.train.checkpoint import atomic_json, env_config_from_checkpoint, policy_from_checkpoint  # noqa: E402


def trace(checkpoint: str, car: int, lo: float, hi: float, every: int) -> list[dict]:
    pol, ck = policy_from_checkpoint(checkpoint)
    cfg = env_config_from_checkpoint(ck)
    ref = scenario_reference(cfg.scenario or "monza")
    length = float(ref.track.length)
    if not 0 <= car < 10:
        raise SystemExit(f"--car must be one of the evaluation's cars 0-9, got {car}")
    prot = FlyingLapProtocol(laps=1, start=car_starts(FlyingStart(), 10, ref.track, seed=0)[car], max_lap_s=300.0)
    _, rows = record_lap(RacingEnv(flying_lap_config(cfg, prot, length)), policy_driver(pol.driver(deterministic=True)),
                         prot)
    keep = [r for r in rows if lo <= r[0] <= hi][::every]
    return [{"s_m": round(float(r[0]), 1), "speed_kmh": round(float(r[1]), 1), "lateral_m": round(float(r[2]), 2),
             "steer": round(float(r[3]), 3), "pedal": round(float(r[4]), 2), "tyres_off": int(r[5])} for r in keep]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkpoints", nargs="+")
    ap.add_argument("--car", type=int, default=0)
    ap.add_argument("--from", dest="lo", type=float, required=True, help="metres along the track")
    ap.add_argument("--to", dest="hi", type=float, required=True)
    ap.add_argument("--every", type=int, default=3)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    out = {}
    for ckpt in args.checkpoints:
        rows = trace(ckpt, args.car, args.lo, args.hi, args.every)
        print(ckpt)
        for r in rows:
            print(f"  {r['s_m']:8.1f} m {r['speed_kmh']:6.1f} km/h lat {r['lateral_m']:+6.2f} steer {r['steer']:+.3f} "
                  f"pedal {r['pedal']:+.2f} off {r['tyres_off']}")
        out[ckpt] = rows
    if args.out:
        atomic_json({"car": args.car, "from_m": args.lo, "to_m": args.hi, "traces": out}, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
