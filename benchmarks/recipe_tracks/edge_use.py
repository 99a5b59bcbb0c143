"""How close each policy's tyres run to the track limits: one flying lap per checkpoint from the
evaluations' rolling start, with every tyre's clearance to the outer edge of the curb on its side
(`RaceCore.tyre_edge_clearance`, negative: off the track).

    python benchmarks/recipe_tracks/edge_use.py policies/teachers/spa_v2_teacher.pt \
        runs/spa_v2stu_t2_s1/policies/step_10000.pt --zones 1350-1500,2700-2850,4700-4850,6800-6900 \
        --out benchmarks/recipe_tracks/spa_edge_use.json

Per checkpoint: the lap's share of control steps with a tyre within 0.25 m and 0.5 m of the edge
or beyond it, the steps with three tyres or more off, and in every zone (metres from the line, the
places where Spa's vision students leave the track) the smallest clearance of any tyre and where
it is. The question it answers: does the teacher use the track to its very edge where its
students go off (so a student's own lateral error has no room), and does `--edge-margin` leave
that room.
"""
from __future__ import annotations

import argparse
import json

import numpy as np

from pixelracer.env import RacingEnv
from pixelracer.env.flying_lap import FlyingLapProtocol
from pixelracer.sim import state as S
from pixelracer.train.checkpoint import atomic_json, env_config_from_checkpoint, policy_from_checkpoint


def drive_lap_clearances(checkpoint: str) -> dict:
    """One timed lap of the checkpoint's averaged actor: per control step s, the smallest tyre
    clearance to the track limits (m) and the tyres off."""
    policy, ck = policy_from_checkpoint(checkpoint)
    cfg = env_config_from_checkpoint(ck).replace(episode_seconds=600.0, line_start_share=0.0)
    env = RacingEnv(cfg)
    start = FlyingLapProtocol().start
    obs, info = env.reset(seed=0, options={"s": env.core.track.length - start.run_up_m, "offset": start.offset,
                                           "speed": start.speed, "heading_offset": start.heading_offset})
    laps0, rows = info["lap_count"], []
    for _ in range(20000):
        a = policy.act({k: v[None] for k, v in obs.items()}, True)[0]
        obs, _, term, trunc, info = env.step(np.asarray(a, dtype=np.float64))
        if info["lap_count"] > laps0 or term or trunc:
            break
        if info.get("current_lap_time") is not None:
            st = env.core.world.state[0]
            rows.append((st[S.ST_S], float(env.core.tyre_edge_clearance()[0].min()), st[S.ST_TYRES_OFF]))
    r = np.array(rows)
    completed = info["lap_count"] > laps0
    return {"s": r[:, 0], "clearance": r[:, 1], "tyres_off": r[:, 2], "completed": completed,
            "lap_time_s": round(float(info["lap_times"][-1]), 3) if completed else None}


def zone_report(lap: dict, lo: float, hi: float) -> dict:
    """The smallest tyre clearance in [lo, hi] m and where."""
    inside = (lap["s"] >= lo) & (lap["s"] <= hi)
    if not inside.any():
        return {"zone_m": [lo, hi], "reached": False}
    i = np.flatnonzero(inside)[np.argmin(lap["clearance"][inside])]
    return {"zone_m": [lo, hi], "reached": True, "min_clearance_m": round(float(lap["clearance"][i]), 3),
            "at_m": round(float(lap["s"][i]), 1), "steps_three_tyres_off": int((lap["tyres_off"][inside] >= 3).sum())}


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("checkpoints", nargs="+")
    p.add_argument("--zones", default="", help="comma-separated LO-HI ranges in metres from the line")
    p.add_argument("--out", default=None, help="write the report here (JSON)")
    args = p.parse_args(argv)
    zones = [tuple(float(x) for x in z.split("-")) for z in args.zones.split(",") if z]
    report = {}
    for path in args.checkpoints:
        lap = drive_lap_clearances(path)
        c = lap["clearance"]
        report[path] = {"completed": bool(lap["completed"]), "lap_time_s": lap["lap_time_s"], "steps": int(len(c)),
                        "share_within_0.25_m": round(float((c < 0.25).mean()), 3),
                        "share_within_0.5_m": round(float((c < 0.5).mean()), 3),
                        "steps_three_tyres_off": int((lap["tyres_off"] >= 3).sum()),
                        "zones": [zone_report(lap, lo, hi) for lo, hi in zones]}
    print(json.dumps(report, indent=1))
    if args.out:
        atomic_json(report, args.out)
    return report


if __name__ == "__main__":
    main()
