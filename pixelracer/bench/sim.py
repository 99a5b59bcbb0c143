"""Simulator throughput: car steps (0.1 s of simulated time each) per second on one CPU core."""
from __future__ import annotations

import argparse

import numpy as np

from ..commands.options import positive_float
from .common import one_core, rate


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--track", default="monza", help="track name (default monza)")
    p.add_argument("--car", default="ferrari_330_p4")
    p.add_argument("--tyre", default="racing_soft")
    p.add_argument("--batch", type=int, default=64, help="cars in the batched world (default 64)")
    p.add_argument("--seconds", type=positive_float, default=6.0, help="measuring time per figure (default 6)")


def _controls(rng: np.random.Generator, n: int, steps: int):
    """Smooth random driving: steering random walk within +-0.15 rad, mostly throttle, some braking."""
    steer = np.clip(np.cumsum(rng.normal(0, 0.02, (steps, n)), axis=0), -0.15, 0.15)
    pedal = np.clip(0.6 + np.cumsum(rng.normal(0, 0.1, (steps, n)), axis=0) * 0.1, -1, 1)
    return steer, np.clip(pedal, 0, 1), np.clip(-pedal, 0, 1)


def run(args: argparse.Namespace) -> dict:
    with one_core() as core:
        return _measure(args, core)


def _measure(args: argparse.Namespace, core) -> dict:
    from ..sim import World
    rng = np.random.default_rng(0)
    out = {"track": args.track, "car": args.car, "tyre": args.tyre, "batch": args.batch, "pinned_core": core}
    for label, n in (("car_steps_per_s", args.batch), ("single_car_steps_per_s", 1)):
        world = World(args.track, args.car, args.tyre, num_cars=n)
        length = world.track.length
        steps = 600
        steer, thr, brk = _controls(rng, n, steps)
        k = [0]

        def place():
            world.reset(s=rng.uniform(0, length, n), speed=rng.uniform(10, 50, n))

        def one_step():
            i = k[0] % steps
            if i == 0:
                place()
            world.step(steer[i], thr[i], brk[i])
            k[0] += 1

        place()
        out[label] = round(rate(one_step, n, args.seconds), 1)
    out["substeps"] = world.substeps
    out["physics_hz"] = 60 * world.substeps
    out["realtime_factor_batch"] = round(out["car_steps_per_s"] * 0.1, 1)
    return out
