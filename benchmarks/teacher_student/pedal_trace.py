"""Where does the policy lose time to the built-in AI? Speed, pedal, steering and the policy's scale by distance.

    python benchmarks/teacher_student/pedal_trace.py policies/monza_vision.pt --ranges 1100-1950 3500-4000 \
        --every 50 --out trace.json

The checkpoint's policy (deterministic actions, the averaged actor as in evaluations) and the built-in AI
(the scenario's tuning) each drive one flying lap from the evaluations' start (`pixelracer eval`'s first
car; the same start as reward_audit.py). Every `--every` metres inside each range it prints both drivers'
speed (km/h), steering and pedal (pedal > 0 throttle, < 0 brake) and the policy's scale on both actions
(what collection's sampling noise is there). `pixelracer compare` gives the time per segment; this says
what the pedal does where the time goes.

    python benchmarks/teacher_student/pedal_trace.py policies/monza_vision.pt --force-throttle 1150-1950 3400-3760

With `--force-throttle FROM-TO ...` it also drives the policy's lap once per range with the pedal held at
full throttle over that range (the policy steering throughout, and driving alone after the range), and
reports the lap time and validity against the policy's own lap: whether staying on the throttle there
is safe, and what it is worth.
"""
from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from pixelracer.reference.reference import builtin_driver, compute_reference, driver_config_for
from pixelracer.train.checkpoint import policy_from_checkpoint
from reward_audit import evaluation_start_env

COLUMNS = ("distance_m", "speed_kmh", "steer", "pedal", "scale_steer", "scale_pedal")


def drive_policy(pol, ck: dict, force: tuple[float, float] | None = None) -> np.ndarray:
    """(steps, 6) rows of one flying lap of the policy, COLUMNS order; with `force`, full throttle held
    from force[0] to force[1] metres."""
    env, obs, info, run_up = evaluation_start_env(ck, 300.0)
    rows = []
    for _ in range(3000):
        with torch.no_grad():
            dist = pol.actor({k: torch.as_tensor(np.asarray(obs[k])[None]) for k in pol.keys})
        a = dist.mode[0].numpy().copy()
        if force is not None and force[0] <= info["progress"] - run_up < force[1]:
            a[1] = 1.0
        obs, _, term, trunc, info = env.step(a)
        rows.append([info["progress"] - run_up, info["speed"] * 3.6, a[0], a[1], *dist.scale[0].numpy()])
        if info["lap_count"] >= 1 or term or trunc:
            break
    return np.array(rows), info


def drive_builtin(ck: dict) -> np.ndarray:
    """(steps, 6) rows of one flying lap of the built-in AI (no scale: NaN)."""
    env, obs, info, run_up = evaluation_start_env(ck, 300.0)
    names = env.cfg.resolved()
    ref = compute_reference(names["track"], names["car"], names["tyre"])
    drv = builtin_driver(ref, driver_config_for(env.cfg.scenario), proprio=env.proprio_names)
    drv.reset(obs, info)
    rows = []
    for _ in range(3000):
        a = np.asarray(drv(obs, info), dtype=float)
        obs, _, term, trunc, info = env.step(a)
        rows.append([info["progress"] - run_up, info["speed"] * 3.6, a[0], a[1], np.nan, np.nan])
        if info["lap_count"] >= 1 or term or trunc:
            break
    return np.array(rows), info


def parse_range(text: str) -> tuple[float, float]:
    try:
        a, b = (float(x) for x in text.split("-"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"a range is FROM-TO in metres (e.g. 1100-1950), got {text!r}") from None
    if not 0 <= a < b:
        raise argparse.ArgumentTypeError(f"need 0 <= FROM < TO, got {text!r}")
    return a, b


def sample(rows: np.ndarray, at: np.ndarray) -> np.ndarray:
    """The rows nearest each distance in `at`."""
    idx = np.abs(rows[:, :1] - at[None, :]).argmin(axis=0)
    return rows[idx]


def as_json(rows: np.ndarray) -> list[list[float | None]]:
    """Rows rounded to 4 decimals, NaN (the built-in AI has no scale) as null."""
    return [[None if np.isnan(v) else round(float(v), 4) for v in row] for row in rows]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("checkpoint", help="a policy checkpoint or exported policy file")
    ap.add_argument("--ranges", nargs="+", type=parse_range, default=[(0.0, 5800.0)], help="FROM-TO metres")
    ap.add_argument("--every", type=float, default=50.0, help="metres between printed rows (default 50)")
    ap.add_argument("--force-throttle", nargs="+", type=parse_range, default=[], metavar="FROM-TO",
                    help="also drive the lap with full throttle held over each range (metres)")
    ap.add_argument("--out", help="write the sampled rows as JSON here")
    args = ap.parse_args()
    if args.every <= 0:
        ap.error(f"--every must be > 0 metres, got {args.every}")
    pol, ck = policy_from_checkpoint(args.checkpoint)
    (p_rows, p_info), (b_rows, b_info) = drive_policy(pol, ck), drive_builtin(ck)
    laps = {"policy": (p_info["lap_times"][:1], p_info["lap_valid"][:1]),
            "builtin": (b_info["lap_times"][:1], b_info["lap_valid"][:1])}
    print("laps (time, valid):", json.dumps(laps))
    out = {"checkpoint": args.checkpoint, "columns": COLUMNS, "laps": laps, "ranges": []}
    for a, b in args.ranges:
        at = np.arange(a, b + 1e-9, args.every)
        p, q = sample(p_rows, at), sample(b_rows, at)
        print(f"--- {a:.0f}-{b:.0f} m   policy: speed steer pedal (scale steer/pedal)  |  built-in AI: speed steer pedal")
        for x, r, s in zip(at, p, q):
            print(f"{x:6.0f}  {r[1]:6.1f} {r[2]:+.2f} {r[3]:+.2f} ({r[4]:.3f}/{r[5]:.3f})  |  {s[1]:6.1f} {s[2]:+.2f} {s[3]:+.2f}")
        out["ranges"].append({"from_m": a, "to_m": b, "policy": as_json(p), "builtin": as_json(q)})
    out["forced"] = []
    for a, b in args.force_throttle:
        _, f_info = drive_policy(pol, ck, force=(a, b))
        lap, valid = (f_info["lap_times"][:1] or [None]), (f_info["lap_valid"][:1] or [False])
        gain = None if lap[0] is None else round(p_info["lap_times"][0] - lap[0], 3)
        print(f"full throttle {a:.0f}-{b:.0f} m: lap {lap[0]} valid {valid[0]} "
              f"(policy's own {p_info['lap_times'][0]:.3f} s; gain {gain} s)")
        out["forced"].append({"from_m": a, "to_m": b, "lap_s": lap[0], "valid": bool(valid[0]), "gain_s": gain})
    if args.out:
        with open(args.out, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
