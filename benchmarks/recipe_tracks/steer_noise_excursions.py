"""How far a policy strays from its line under the collection's extra steering noise (`--steer-noise`).

    python benchmarks/recipe_tracks/steer_noise_excursions.py CKPT --noise 0,0.01,0.02,0.04 --out F.json

drives CKPT's policy as the training's collection does (sampled actions, the `Collector`), on `--cars`
cars for `--seconds` from the env's random resets, once per noise std (AR(1), `--rho`), and reports per
std the share of steps with at least one, two and three tyres beyond the curbs, the lateral offset's
step-to-step spread, the mean speed, and how many episodes ended. Meant to size the noise: enough to
take the car off its line, not so much that it leaves the track.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys

import numpy as np
import torch

from pixelracer.env import RacingVectorEnv
from pixelracer.train.checkpoint import atomic_json, env_config_from_checkpoint, policy_from_checkpoint
from pixelracer.train.collector import Collector


def excursions(ckpt: str, std: float, rho: float, cars: int, seconds: float, seed: int) -> dict:
    """Tyres-off shares and speed of CKPT's policy driving with steering noise `std`."""
    policy, ck = policy_from_checkpoint(ckpt)
    policy.cfg = dataclasses.replace(policy.cfg, steer_noise=std, steer_noise_rho=rho, pedal_noise=0.0)
    env_cfg = dataclasses.replace(env_config_from_checkpoint(ck), line_start_share=0.0)   # the student's resets
    env = RacingVectorEnv(cars, env_cfg)
    keys = tuple(ck["obs_shapes"])
    collector = Collector(env, policy, keys, seed=seed)
    steps = int(round(seconds * 10))
    tyres, speed, ended = [], [], 0
    for _ in range(steps):
        chunk = collector.collect(1)
        ended += len(chunk.episode_returns)
        tyres.append(np.asarray(collector.infos["tyres_off"]))
        speed.append(np.asarray(collector.infos["speed"]))
    tyres, speed = np.stack(tyres), np.stack(speed)
    return {"steer_noise": std, "rho": rho, "cars": cars, "steps": steps,
            "share_1_tyre_off": float((tyres >= 1).mean()), "share_2_tyres_off": float((tyres >= 2).mean()),
            "share_3_tyres_off": float((tyres >= 3).mean()), "mean_speed_kmh": float(speed.mean() * 3.6),
            "episodes_ended": int(ended)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--noise", default="0,0.01,0.02,0.04", help="comma-separated steering noise stds")
    ap.add_argument("--rho", type=float, default=0.9)
    ap.add_argument("--cars", type=int, default=16)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    try:
        stds = [float(x) for x in args.noise.split(",")]
    except ValueError:
        ap.error(f"--noise must be comma-separated numbers, got {args.noise!r}")
    rows = []
    for std in stds:
        row = excursions(args.checkpoint, std, args.rho, args.cars, args.seconds, args.seed)
        print(json.dumps(row), flush=True)
        rows.append(row)
    if args.out:
        atomic_json({"checkpoint": args.checkpoint, "rows": rows}, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
