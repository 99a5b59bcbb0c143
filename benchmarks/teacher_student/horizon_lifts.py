"""Where a privileged policy lifts on a straight, against how far ahead its course points reach.

    python benchmarks/teacher_student/horizon_lifts.py policies/monza_privileged.pt --out lifts.json

The course points (the privileged policy's and every critic's view of the road) reach
`course_horizon_s` (5.9 s) at the car's current speed, so a corner enters the far end of the view at
5.9 v metres ahead, and slowing down moves it back out. This drives the policy's deterministic flying
lap and, on every straight (from 100 m after a corner's slowest point to the reference's next braking
point), finds the first lift (pedal below 0.5, above 180 km/h); for each it prints the view's reach 5.9 max(v, floor) and the distance to the next
braking zone of the reference lap (its speed profile's pedal below -0.05) and to that corner's
slowest point. If the lifts start where the reach meets the corner, the policy reacts to the corner
coming into view, not to where braking is needed.
"""
from __future__ import annotations

import argparse
import json

import numpy as np

from pixelracer.reference.reference import compute_reference
from pixelracer.train.checkpoint import env_config_from_checkpoint, policy_from_checkpoint
from probe_straights import flying_start_env   # this folder's probe: the protocol's start


def reference_braking_zones(ref) -> list[tuple[float, float, float]]:
    """(braking start, slowest point, slowest speed km/h) of the reference lap, in centre-line metres."""
    s = np.asarray(ref.line.s, dtype=np.float64)
    pedal, v = np.asarray(ref.profile.pedal), np.asarray(ref.profile.v)
    braking = pedal < -0.05
    zones, i, n = [], 0, len(s)
    while i < n:
        if braking[i] and not braking[i - 1]:
            j = i
            while j < n - 1 and (braking[j] or v[j + 1] < v[j]):
                j += 1
            zones.append((float(s[i]), float(s[j]), float(v[j] * 3.6)))
            i = j
        i += 1
    return zones


def drive_lap(path: str):
    pol, ck = policy_from_checkpoint(path)
    env, obs, info, run_up = flying_start_env(ck, 300.0)
    rows = []
    for _ in range(3000):
        a = pol.act({k: v[None] for k, v in obs.items()}, True)[0]
        obs, _, _, _, info = env.step(a)
        rows.append((info["progress"] - run_up, info["speed"], float(a[1])))
        if info["lap_count"] >= 1:
            break
    return np.array(rows), ck, info


def early_lifts(rows: np.ndarray, zones, min_kmh: float = 180.0) -> list[tuple[int, tuple]]:
    """(step, zone) of the first lift (pedal < 0.5 above min_kmh) before each reference braking zone,
    searched from 100 m after the previous zone's slowest point."""
    out = []
    for k, zone in enumerate(zones):
        lo = zones[k - 1][1] + 100.0 if k > 0 else 0.0
        m = (rows[:, 0] > lo) & (rows[:, 0] < zone[0]) & (rows[:, 1] * 3.6 > min_kmh) & (rows[:, 2] < 0.5)
        if m.any():
            out.append((int(np.argmax(m)), zone))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoint")
    p.add_argument("--out", default=None)
    args = p.parse_args()
    rows, ck, info = drive_lap(args.checkpoint)
    env_cfg = env_config_from_checkpoint(ck)
    names = env_cfg.resolved()
    ref = compute_reference(names["track"], names["car"], names["tyre"])
    zones = reference_braking_zones(ref)
    floor = float(getattr(env_cfg, "course_min_speed", 10.0))
    found = []
    for i, zone in early_lifts(rows, zones):
        s, v = float(rows[i, 0]), float(rows[i, 1])
        reach = env_cfg.course_horizon_s * max(v, floor)
        found.append({"lift_at_m": round(s, 1), "speed_kmh": round(v * 3.6, 1), "view_reach_m": round(reach, 1),
                      "to_reference_braking_m": round(zone[0] - s, 1), "to_corner_slowest_m": round(zone[1] - s, 1),
                      "corner_slowest_kmh": round(zone[2], 1)})
        print(f"lift at {s:7.1f} m, {v * 3.6:5.1f} km/h: view reaches {reach:5.1f} m ahead; the reference brakes "
              f"{zone[0] - s:6.1f} m ahead, the corner's slowest point is {zone[1] - s:6.1f} m ahead ({zone[2]:.0f} km/h)")
    result = {"checkpoint": args.checkpoint, "lap_s": info["lap_times"], "lap_valid": info["lap_valid"],
              "course_horizon_s": env_cfg.course_horizon_s, "course_min_speed": floor, "lifts": found,
              "reference_braking_zones": [{"start_m": round(a, 1), "slowest_m": round(b, 1), "slowest_kmh": round(c, 1)}
                                          for a, b, c in zones]}
    if args.out:
        with open(args.out, "w") as f:
            json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
