"""A policy's run-up and first metres of its flying lap, from the starts of a 10-car evaluation.

    python benchmarks/teacher_student/lap_start_trace.py runs/x/best.pt \
        --eval-json benchmarks/teacher_student/monza_p_scaled_s0_best_eval.json --cars 0 1 3 --every 3

For each car of `pixelracer eval --json`'s `per_car` list (its start: run-up before the line, lateral
offset, speed), drives the policy deterministically from that start and prints every --every control
steps (0.1 s each) its position relative to the line (m, negative before it), speed (km/h), lateral
offset (m, + left), steering change and pedal, and tyres off, until --seconds have passed.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from line_vs_ai import record_lap  # noqa: E402

from pixelracer.env import RacingEnv  # noqa: E402
from pixelracer.env.flying_lap import FlyingLapProtocol, FlyingStart, flying_lap_config, policy_driver  # noqa: E402
from pixelracer.train.checkpoint import env_config_from_checkpoint, policy_from_checkpoint  # noqa: E402
from pixelracer.reference.reference import scenario_reference  # noqa: E402


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--eval-json", required=True, help="a `pixelracer eval --json` result with per_car starts")
    ap.add_argument("--cars", type=int, nargs="+", default=[0], help="which cars' starts (default 0)")
    ap.add_argument("--every", type=int, default=3, help="print every N control steps (default 3)")
    ap.add_argument("--seconds", type=float, default=12.0, help="how long to drive each start (default 12)")
    args = ap.parse_args(argv)
    with open(args.eval_json) as f:
        per_car = {c["car"]: c for c in json.load(f)["checkpoints"][0]["per_car"]}
    missing = [c for c in args.cars if c not in per_car]
    if missing:
        ap.error(f"cars {missing} are not in {args.eval_json} (it has {sorted(per_car)})")
    pol, ck = policy_from_checkpoint(args.checkpoint, weights="average")
    cfg = env_config_from_checkpoint(ck)
    length = float(scenario_reference(cfg.scenario or "monza").track.length)
    for car in args.cars:
        st = FlyingStart(**per_car[car]["start"])
        prot = FlyingLapProtocol(laps=1, start=st, max_lap_s=args.seconds)
        _, rows = record_lap(RacingEnv(flying_lap_config(cfg, prot, length)),
                             policy_driver(pol.driver(deterministic=True)), prot)
        print(f"car {car}: start {st.run_up_m:.1f} m before the line, offset {st.offset:+.2f} m, {st.speed * 3.6:.0f} km/h")
        for r in rows[: int(args.seconds / 0.1): args.every]:
            s = r[0] - length if r[0] > length / 2 else r[0]
            print(f"  {s:7.1f} m  {r[1]:6.1f} km/h  lat {r[2]:+6.2f}  steer {r[3]:+.2f}  pedal {r[4]:+.2f}  off {r[5]:.0f}")


if __name__ == "__main__":
    main()
