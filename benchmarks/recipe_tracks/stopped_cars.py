"""How the cars of a ten-lap evaluation that do not finish come to a stop.

    python benchmarks/recipe_tracks/stopped_cars.py CKPT [CKPT ...] --out F.json

drives each checkpoint's evaluation as `pixelracer eval --laps 10 --cars 10` does (the same starts, seed
--seed) and, for every car that ends its run without completing its laps, finds where it stopped (speed
below 1 km/h) and reports the --before seconds leading there: position, speed, heading relative to the
track, lateral offset, steering and pedal, tyres off. Then, to see whether the policy can drive off from
where it stopped, puts a fresh car there at rest with the same heading and drives it --restart seconds
(`restart.moved_m`: how far it got along the track); with --restart-checkpoint another policy (a
student's teacher) is restarted there too (`restart_other`).
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import sys

import numpy as np
import torch

from pixelracer.analysis.evaluate import as_batch_driver, batched_flying_laps
from pixelracer.env import RacingEnv
from pixelracer.sim.track import load_track
from pixelracer.train.checkpoint import atomic_json, env_config_from_checkpoint, policy_from_checkpoint


def _heading_to_track_deg(track, info: dict) -> float:
    th = float(track.heading(np.array([info["s"]]))[0])
    return math.degrees((info["heading"] - th + math.pi) % (2 * math.pi) - math.pi)


def _row(track, info: dict, action) -> dict:
    return {"t_s": round(float(info["time_s"]), 2), "s_m": round(float(info["s"]), 1),
            "speed_kmh": round(float(info["speed"]) * 3.6, 1), "lateral_m": round(float(info["lateral_offset"]), 2),
            "heading_to_track_deg": round(_heading_to_track_deg(track, info), 1),
            "steer": round(float(action[0]), 2), "pedal": round(float(action[1]), 2), "tyres_off": int(info["tyres_off"])}


def restart(checkpoint: str, s: float, offset: float, heading_deg: float, seconds: float) -> dict:
    """A fresh car at rest at (s, offset) with that heading to the track: how far it gets in `seconds`."""
    pol, ck = policy_from_checkpoint(checkpoint)
    cfg = dataclasses.replace(env_config_from_checkpoint(ck), stuck_seconds=1e9, line_start_share=0.0,
                              episode_seconds=seconds + 1.0)
    env = RacingEnv(cfg)
    obs, info = env.reset(seed=0, options={"s": s, "offset": offset, "speed": 0.0,
                                           "heading_offset": math.radians(heading_deg)})
    drive = pol.driver(deterministic=True)
    start_progress, top = float(info["progress"]), 0.0
    for _ in range(int(seconds * 10)):
        obs, _, te, tr, info = env.step(np.asarray(drive(obs)))
        top = max(top, float(info["speed"]) * 3.6)
        if te or tr:
            break
    return {"seconds": seconds, "moved_m": round(float(info["progress"]) - start_progress, 1),
            "top_speed_kmh": round(top, 1)}


def stopped_cars(checkpoint: str, seed: int, before_s: float, restart_s: float, other: str | None = None) -> dict:
    pol, ck = policy_from_checkpoint(checkpoint)
    cfg = env_config_from_checkpoint(ck)
    track = load_track(cfg.resolved()["track"])
    inner = as_batch_driver(pol, 10)
    log: list[list[dict]] = [[] for _ in range(10)]

    def drive(obs, infos):
        a = inner(obs, infos)
        for c, info in enumerate(infos):
            log[c].append(_row(track, info, a[c]))
        return a

    if hasattr(inner, "reset"):
        drive.reset = inner.reset
    summary = batched_flying_laps(cfg, drive, 10, 10, seed=seed).summary()
    cars = []
    for car in summary["cars"]:
        if car["stop_reason"] == "laps done":
            continue
        rows = log[car["car"]]
        stop = next((i for i, r in enumerate(rows) if r["speed_kmh"] < 1.0 and r["t_s"] > 1.0), None)
        entry = {"car": car["car"], "stop_reason": car["stop_reason"], "laps_completed": car["laps_completed"]}
        if stop is None:
            entry["stopped"] = None
        else:
            at = rows[stop]
            entry["stopped"] = at
            entry["before"] = rows[max(0, stop - int(before_s * 10)): stop + 1]
            entry["restart"] = restart(checkpoint, at["s_m"], at["lateral_m"], at["heading_to_track_deg"], restart_s)
            if other:
                entry["restart_other"] = {"checkpoint": other, **restart(other, at["s_m"], at["lateral_m"],
                                                                          at["heading_to_track_deg"], restart_s)}
        cars.append(entry)
    return {"checkpoint": checkpoint, "seed": seed, "laps_completed": summary["laps_completed"],
            "valid_laps": summary["valid_laps"], "unfinished": cars}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkpoints", nargs="+")
    ap.add_argument("--seed", type=int, default=0, help="the evaluation's seed (default 0, pixelracer eval's)")
    ap.add_argument("--before", type=float, default=4.0, help="seconds before the stop to report (default 4)")
    ap.add_argument("--restart", type=float, default=20.0, help="seconds to drive the restarted car (default 20)")
    ap.add_argument("--restart-checkpoint", default=None, help="also restart this policy where each car stopped")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    results = []
    for ckpt in args.checkpoints:
        res = stopped_cars(ckpt, args.seed, args.before, args.restart, args.restart_checkpoint)
        print(f"{ckpt}: {res['valid_laps']}/10 valid, {res['laps_completed']} completed")
        for car in res["unfinished"]:
            at = car["stopped"]
            if at is None:
                print(f"  car {car['car']}: {car['stop_reason']}, never below 1 km/h")
                continue
            turn = max(abs(r["heading_to_track_deg"]) for r in car["before"])
            print(f"  car {car['car']}: stopped at {at['s_m']:.1f} m, {at['lateral_m']:+.2f} m, heading "
                  f"{at['heading_to_track_deg']:+.1f} deg to the track (most {turn:.0f} deg in the {args.before:g} s "
                  f"before), tyres off {at['tyres_off']}, pedal {at['pedal']:+.2f}; restarted at rest there: moved "
                  f"{car['restart']['moved_m']:.1f} m in {args.restart:g} s"
                  + (f"; the other policy {car['restart_other']['moved_m']:.1f} m" if "restart_other" in car else ""))
        results.append(res)
    if args.out:
        atomic_json({"rows": results}, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
