"""Renderer throughput: 64x64 ego-camera frames (mirror on) per second on one CPU core.

`frames_per_s` / `single_frames_per_s` are wall-clock rates (the figures asked for); the `cpu_`
variants divide by this process's CPU time instead, which stays meaningful when other jobs share
the machine.
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from ..commands.options import positive_float
from . import common
from .common import rate


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--track", default="spa", help="track name (default spa; falls back to oval if missing)")
    p.add_argument("--condition", default=None, help="visual condition (default: the track's scenario, else day_clear)")
    p.add_argument("--size", type=int, default=64, help="image size (default 64)")
    p.add_argument("--mirror", choices=("on", "masked", "off"), default="on")
    p.add_argument("--batch", type=int, default=16, help="cars per render call (default 16)")
    p.add_argument("--seconds", type=positive_float, default=3.0, help="measuring time per figure (default 3)")


def run(args: argparse.Namespace) -> dict:
    if hasattr(common, "one_core"):
        with common.one_core() as core:
            return _run(args, core)
    return _run(args, common.pin_to_one_core())


def _cpu_rate(fn, units_per_call: float, seconds: float) -> float:
    """Like `rate` but per second of this process's CPU time: stable when other jobs share the core."""
    best = 0.0
    for _ in range(3):
        calls = 0
        t0 = time.process_time()
        w0 = time.perf_counter()
        while time.perf_counter() - w0 < seconds / 3:
            fn()
            calls += 1
        best = max(best, calls * units_per_call / max(time.process_time() - t0, 1e-9))
    return best


def _run(args: argparse.Namespace, core) -> dict:
    from ..render import Renderer
    from ..sim.errors import UnknownNameError
    from ..sim.track import load_track
    note = None
    try:
        track = load_track(args.track)
    except UnknownNameError:
        note = f"track {args.track!r} is not shipped; measured on 'oval' instead"
        print(f"bench render: {note}", file=sys.stderr)
        track = load_track("oval")
    cond = args.condition
    if cond is None:
        from ..scenarios import SCENARIOS
        cond = SCENARIOS[track.name].condition if track.name in SCENARIOS else "day_clear"
    r = Renderer(track, condition=cond, size=args.size, mirror=args.mirror)
    rng = np.random.default_rng(0)
    out = {"track": track.name, "condition": cond, "size": args.size, "mirror": args.mirror,
           "batch": args.batch, "pinned_core": core}
    if note:
        out["note"] = note
    for label, n in (("frames_per_s", args.batch), ("single_frames_per_s", 1)):
        # cars spread around the lap, off the centre line and slightly yawed; a new set each call
        poses = []
        for _ in range(8):
            s = rng.uniform(0, track.length, n)
            poses.append(r.pose_at(s, rng.uniform(-4, 4, n), rng.uniform(-0.1, 0.1, n)))
        buf = np.empty((n, r.height, r.width, 3), np.uint8)
        k = [0]

        def step():
            r.render(*poses[k[0] % len(poses)], out=buf)
            k[0] += 1

        out[label] = round(rate(step, n, args.seconds), 1)
        out["cpu_" + label] = round(_cpu_rate(step, n, args.seconds / 2), 1)
    out["us_per_frame"] = round(1e6 / out["frames_per_s"], 1)
    return out
