"""A policy from flying starts that differ from the evaluations' in speed and offset: does it reach the line?

    python benchmarks/recipe_tracks/start_speeds.py policies/spa_vision.pt [more checkpoints] \\
        --out benchmarks/recipe_tracks/spa_start_speeds.json

For each checkpoint, drives the policy deterministically for --seconds from five starts --run-up metres before
the line: the reference lap's flying start (its racing line's offset and speed there, `ReferenceLap.flying_start`),
the same speed on the centre line, the reference offset at 30 m/s (the evaluations' speed) and at 29 m/s (about
the training resets' top speed, 104.6 km/h), and the evaluations' own start (the centre line, 30 m/s). Prints every
--every control steps the position relative to the line, speed, lateral offset, steering, pedal and tyres off, and
writes per start whether the car reached the line, its lowest speed and the most tyres off (JSON with --out).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "teacher_student"))
from line_vs_ai import record_lap  # noqa: E402

from pixelracer.env import RacingEnv  # noqa: E402
from pixelracer.env.flying_lap import FlyingLapProtocol, FlyingStart, flying_lap_config, policy_driver  # noqa: E402
from pixelracer.reference.reference import scenario_reference  # noqa: E402
from pixelracer.train.checkpoint import atomic_json, env_config_from_checkpoint, policy_from_checkpoint  # noqa: E402


def starts(reference: FlyingStart) -> dict[str, FlyingStart]:
    """The five starts, by name."""
    return {"reference": reference,
            "reference speed, centre line": dataclasses.replace(reference, offset=0.0, heading_offset=0.0),
            "reference offset, 30 m/s": dataclasses.replace(reference, speed=30.0),
            "reference offset, 29 m/s": dataclasses.replace(reference, speed=29.0),
            "centre line, 30 m/s (the evaluations')": FlyingStart(run_up_m=reference.run_up_m)}


def drive_from(checkpoint: str, seconds: float, run_up_m: float, every: int) -> list[dict]:
    pol, ck = policy_from_checkpoint(checkpoint, weights="average")
    cfg = env_config_from_checkpoint(ck)
    ref = scenario_reference(cfg.scenario or "monza")
    length = float(ref.track.length)
    out = []
    for name, st in starts(ref.flying_start(run_up_m)).items():
        prot = FlyingLapProtocol(laps=1, start=st, max_lap_s=seconds)
        _, rows = record_lap(RacingEnv(flying_lap_config(cfg, prot, length)),
                             policy_driver(pol.driver(deterministic=True)), prot)
        rows = rows[: int(seconds / 0.1)]
        pos = [r[0] - length if r[0] > length / 2 else r[0] for r in rows]
        print(f"{checkpoint}: {name}: {st.speed * 3.6:.0f} km/h, offset {st.offset:+.2f} m")
        for p, r in list(zip(pos, rows))[::every]:
            print(f"  {p:7.1f} m  {r[1]:6.1f} km/h  lat {r[2]:+6.2f}  steer {r[3]:+.2f}  pedal {r[4]:+.2f}  off {r[5]:.0f}")
        out.append({"checkpoint": checkpoint, "start": name, "speed_kmh": st.speed * 3.6, "offset_m": st.offset,
                    "reached_line": bool(max(pos) >= 0.0), "lowest_speed_kmh": float(min(r[1] for r in rows)),
                    "most_tyres_off": int(max(r[5] for r in rows)), "final_position_m": float(pos[-1])})
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("checkpoints", nargs="+")
    ap.add_argument("--seconds", type=float, default=15.0, help="how long to drive each start (default 15)")
    ap.add_argument("--run-up", type=float, default=300.0, help="metres before the line (default 300, the protocol's)")
    ap.add_argument("--every", type=int, default=10, help="print every N control steps (default 10)")
    ap.add_argument("--out", help="write the per-start summary as JSON here")
    args = ap.parse_args(argv)
    rows = [r for ck in args.checkpoints for r in drive_from(ck, args.seconds, args.run_up, args.every)]
    for r in rows:
        print(f"{r['checkpoint']}  {r['start']:42s} reached the line {r['reached_line']!s:5s}  "
              f"lowest {r['lowest_speed_kmh']:5.1f} km/h  tyres off up to {r['most_tyres_off']}")
    if args.out:
        atomic_json({"seconds": args.seconds, "run_up_m": args.run_up, "rows": rows}, args.out)


if __name__ == "__main__":
    main()
