"""Where and how a policy touches the walls: one flying lap of a checkpoint's averaged actor, and of
the built-in AI on the same track, with the car's place against the track edge and the wall.

    python benchmarks/recipe_tracks/wall_contacts.py runs/tokyo_ts_s0/teacher/last.pt \
        --out benchmarks/recipe_tracks/tokyo_wall_contacts.json

For every stretch of wall contact in the policy's lap: where it is (m from the line), on which
side and whether that is the outside of the corner, the car's speed, its heading against the
track's, how far beyond the track edge its centre is (and where the wall is), its steering and
pedal; and, at the same place, the built-in AI's lateral offset and speed. The lap's smallest
clearance between the body and a wall (`RaceCore.wall_clearance`) and its steps within 0.15 m of
one are given for both drivers (how close each drives to the walls where it does not touch them).
The lap starts from the evaluations' rolling start (`--start evaluation`, the default: what
`pixelracer eval` drives) or from the reference lap's flying start (`--start reference`, on its
racing line: the fourteenth session's Tokyo reports, `tokyo_ts_s0_*_wall_contacts.json`).
"""
from __future__ import annotations

import argparse
import json
import os

import numpy as np

from pixelracer.reference.reference import builtin_driver, compute_reference, driver_config_for
from pixelracer.sim import state as S
from pixelracer.train.checkpoint import env_config_from_checkpoint, policy_from_checkpoint
from pixelracer.env import RacingEnv
from pixelracer.env.flying_lap import FlyingLapProtocol, FlyingStart


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def drive_lap(env: RacingEnv, start: FlyingStart, act) -> dict:
    """One timed lap from `start`: per control step s, n, speed, yaw error, steering, pedal and
    wall contact (arrays)."""
    obs, info = env.reset(seed=0, options={"s": env.core.track.length - start.run_up_m, "offset": start.offset,
                                           "speed": start.speed, "heading_offset": start.heading_offset})
    if hasattr(act, "reset"):
        act.reset(obs, info)
    rows = []
    laps0 = info["lap_count"]
    for _ in range(20000):
        a = np.asarray(act(obs, info), dtype=np.float64)
        obs, _, term, trunc, info = env.step(a)
        st = env.core.world.state[0]
        if info["lap_count"] > laps0 or term or trunc:
            break
        if info.get("current_lap_time") is not None:
            rows.append((st[S.ST_S], st[S.ST_N], info["speed"], st[S.ST_YAW], st[S.ST_STEER], a[1],
                         st[S.ST_IN_WALL], st[S.ST_TYRES_OFF], env.core.wall_clearance()[0]))
    if not rows:
        raise SystemExit(f"the driver did not reach the line from the start {start} (it stopped or left the "
                         "track in the run-up): no lap to report")
    r = np.array(rows)
    track = env.core.track
    heading = track.heading(r[:, 0])
    return {"s": r[:, 0], "n": r[:, 1], "speed_kmh": r[:, 2] * 3.6, "yaw_err_deg": np.degrees(_wrap(r[:, 3] - heading)),
            "steer_deg": np.degrees(r[:, 4]), "pedal": r[:, 5], "in_wall": r[:, 6] > 0.5, "tyres_off": r[:, 7],
            "clearance_m": r[:, 8]}


def _stretches(mask: np.ndarray) -> list[tuple[int, int]]:
    out, i = [], 0
    while i < len(mask):
        if mask[i]:
            j = i
            while j + 1 < len(mask) and mask[j + 1]:
                j += 1
            out.append((i, j))
            i = j + 1
        else:
            i += 1
    return out


def beyond_edge(track, s: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(m of the car's centre beyond the edge on its side, the wall's m beyond that edge, side +1 left / -1 right)."""
    wl, wr = track.width(s)
    Wl, Wr = track.walls(s)
    side = np.where(n >= 0.0, 1.0, -1.0)
    edge = np.where(side > 0, wl, wr)
    wall = np.where(side > 0, Wl, Wr)
    return np.abs(n) - edge, wall - edge, side


def contact_rows(track, pol: dict, ai: dict) -> list[dict]:
    rows = []
    over, wall_gap, side = beyond_edge(track, pol["s"], pol["n"])
    kappa = track.curvature(pol["s"])
    for i, j in _stretches(pol["in_wall"]):
        k = i + int(np.argmax(over[i:j + 1]))
        s = float(pol["s"][k])
        turn = float(np.sign(kappa[k]))                   # +1 a left-hand bend, -1 right
        m = int(np.argmin(np.abs(ai["s"] - s)))
        rows.append({"from_m": round(float(pol["s"][i]), 1), "to_m": round(float(pol["s"][j]), 1),
                     "steps": j - i + 1, "side": "left" if side[k] > 0 else "right",
                     "outside_of_bend": bool(turn != 0 and side[k] != turn),
                     "bend_radius_m": round(float(1.0 / abs(kappa[k])), 0) if kappa[k] != 0 else None,
                     "speed_kmh": round(float(pol["speed_kmh"][k]), 1),
                     "yaw_err_deg": round(float(pol["yaw_err_deg"][k]), 2),
                     "centre_beyond_edge_m": round(float(over[k]), 3), "wall_beyond_edge_m": round(float(wall_gap[k]), 3),
                     "steer_deg": round(float(pol["steer_deg"][k]), 2), "pedal": round(float(pol["pedal"][k]), 2),
                     "ai_n_m": round(float(ai["n"][m]), 2), "policy_n_m": round(float(pol["n"][k]), 2),
                     "ai_speed_kmh": round(float(ai["speed_kmh"][m]), 1)})
    return rows


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("checkpoint")
    p.add_argument("--out", default=None, help="write the report here (JSON)")
    p.add_argument("--start", choices=("evaluation", "reference"), default="evaluation",
                   help="evaluation: the evaluations' rolling start (centre line, 30 m/s, as pixelracer eval); "
                        "reference: the reference lap's flying start (its racing line's offset and speed)")
    args = p.parse_args(argv)
    policy, ck = policy_from_checkpoint(args.checkpoint)
    cfg = env_config_from_checkpoint(ck).replace(episode_seconds=600.0, line_start_share=0.0)
    names = cfg.resolved()
    ref = compute_reference(names["track"], names["car"], names["tyre"])
    start = FlyingLapProtocol().start if args.start == "evaluation" else ref.flying_start()
    env = RacingEnv(cfg)
    pol = drive_lap(env, start, lambda obs, info: policy.act({k: v[None] for k, v in obs.items()}, True)[0])
    ai_env = RacingEnv(cfg.replace(image=False))
    ai = drive_lap(ai_env, start, builtin_driver(ref, driver_config_for(cfg.scenario), ai_env.proprio_names))
    track = env.core.track
    over, _, _ = beyond_edge(track, pol["s"], pol["n"])
    ai_over, _, _ = beyond_edge(track, ai["s"], ai["n"])
    report = {"checkpoint": args.checkpoint, "track": names["track"], "start": args.start,
              "policy_lap_steps": int(len(pol["s"])), "ai_lap_steps": int(len(ai["s"])),
              "policy_wall_steps": int(pol["in_wall"].sum()), "ai_wall_steps": int(ai["in_wall"].sum()),
              "policy_max_beyond_edge_m": round(float(over.max()), 3), "ai_max_beyond_edge_m": round(float(ai_over.max()), 3),
              "policy_min_wall_clearance_m": round(float(pol["clearance_m"].min()), 3),
              "ai_min_wall_clearance_m": round(float(ai["clearance_m"].min()), 3),
              "policy_steps_within_0.15_m_of_a_wall": int((pol["clearance_m"] < 0.15).sum()),
              "policy_share_beyond_edge": round(float((over > 0).mean()), 3),
              "ai_share_beyond_edge": round(float((ai_over > 0).mean()), 3),
              "contacts": contact_rows(track, pol, ai)}
    text = json.dumps(report, indent=1)
    print(text)
    if args.out:
        tmp = args.out + ".tmp"
        with open(tmp, "w") as f:
            f.write(text + "\n")
        os.replace(tmp, args.out)
    return report


if __name__ == "__main__":
    main()
