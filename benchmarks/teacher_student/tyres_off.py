"""Where a policy drives with tyres off the track: one deterministic flying lap per policy (its run-up left out), the steps with
k tyres beyond the curbs (k = 1..4) and the stretches with two or more, with speed and pedal there.

    python benchmarks/teacher_student/tyres_off.py policies/monza_privileged.pt [more.pt ...] --out FILE.json

Two tyres off cost nothing in the paper's reward (its off-course term starts at three, and the lap stays
valid) but the grass's drag costs speed: this measures how much of a lap a policy spends there
(docs/env.md, 'Tyres off').
"""
from __future__ import annotations

import argparse
import json
import os
import tempfile

import numpy as np

from pixelracer.env import RacingEnv
from pixelracer.env.flying_lap import FlyingLapProtocol, flying_lap_config, run_flying_laps
from pixelracer.train.checkpoint import env_config_from_checkpoint, policy_from_checkpoint


def lap_tyres_off(path: str) -> dict:
    """One flying lap of the policy in `path` (averaged actor, deterministic): its tyres-off record."""
    pol, ck = policy_from_checkpoint(path, weights="average")
    cfg = env_config_from_checkpoint(ck)
    drive = pol.driver(deterministic=True)
    rows: list[tuple[float, int, float, float]] = []

    def driver(obs, info):
        a = drive(obs)
        rows.append((float(info["s"]), int(info["tyres_off"]), float(info["speed"]) * 3.6, float(a[1])))
        return a

    length = float(RacingEnv(cfg).core.track.length)
    protocol = FlyingLapProtocol(laps=1)
    res = run_flying_laps(RacingEnv(flying_lap_config(cfg, protocol, length)), driver, protocol)
    s, k, v, pedal = (np.array(c) for c in zip(*rows))
    wraps = np.nonzero(np.diff(s) < -0.5 * length)[0]        # the run-up ends where s wraps past the line
    first = int(wraps[0]) + 1 if len(wraps) else 0
    s, k, v, pedal = s[first:], k[first:], v[first:], pedal[first:]
    stretches, start = [], None
    for i in range(len(k) + 1):
        off = i < len(k) and k[i] >= 2
        if off and start is None:
            start = i
        elif not off and start is not None:
            sel = slice(start, i)
            stretches.append({"from_m": round(float(s[start]), 1), "to_m": round(float(s[i - 1]), 1), "steps": i - start,
                              "mean_speed_kmh": round(float(v[sel].mean()), 1),
                              "mean_pedal": round(float(pedal[sel].mean()), 2)})
            start = None
    return {"policy": path, "lap_s": [round(float(x), 3) for x in res.lap_times],
            "valid": [bool(x) for x in res.valid], "steps": int(len(k)),
            "steps_with_tyres_off": {str(n): int((k == n).sum()) for n in range(1, 5)},
            "share_of_steps_two_or_more": round(float((k >= 2).mean()), 4),
            "stretches_two_or_more": stretches}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("policies", nargs="+", help="checkpoints or exported policies")
    ap.add_argument("--out", help="write the records as JSON here (atomically)")
    args = ap.parse_args()
    records = [lap_tyres_off(p) for p in args.policies]
    for r in records:
        print(f"{r['policy']}: lap {r['lap_s']} valid {r['valid']}; steps with k tyres off {r['steps_with_tyres_off']} "
              f"of {r['steps']} ({100 * r['share_of_steps_two_or_more']:.1f} % with two or more)")
        for st in r["stretches_two_or_more"]:
            if st["steps"] >= 5:
                print(f"    {st['from_m']:7.0f}-{st['to_m']:.0f} m: {st['steps']} steps, {st['mean_speed_kmh']} km/h, "
                      f"pedal {st['mean_pedal']}")
    if args.out:
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(args.out)) or ".", suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            json.dump(records, f, indent=1)
        os.replace(tmp, args.out)


if __name__ == "__main__":
    main()
