"""A policy's flying lap beside the built-in AI's over one stretch: speed, lateral offset, actions.

    python benchmarks/teacher_student/line_vs_ai.py policies/monza_privileged.pt --from 2250 --to 3100 \
        --every 20 --json benchmarks/teacher_student/monza_lesmo_line.json

Prints, every --every metres of the stretch, each driver's speed (km/h), lateral offset from the
centreline (m, positive to the left), steering change and pedal actions and tyres beyond the curbs,
from the last lap each driver drives through the stretch (the policy deterministically, the flying-lap
protocol of `pixelracer eval`; the built-in AI with the scenario's tuned settings). With --json,
writes the same rows and both lap times (atomically).
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from pixelracer.env import RacingEnv
from pixelracer.env.flying_lap import FlyingLapProtocol, flying_lap_config, policy_driver, run_flying_laps
from pixelracer.reference.reference import builtin_driver, builtin_env, driver_config_for, scenario_reference
from pixelracer.train.checkpoint import env_config_from_checkpoint, policy_from_checkpoint

COLUMNS = ("s_m", "speed_kmh", "lateral_m", "steer", "pedal", "tyres_off")


def record_lap(env, drive, protocol) -> tuple[list[float], np.ndarray]:
    """Lap times and one row per control step (COLUMNS) of a flying-lap run."""
    rows = []

    def step(obs, info):
        a = np.asarray(drive(obs, info))
        rows.append((info["s"], info["speed"] * 3.6, info["lateral_offset"], a[0], a[1], info.get("tyres_off", -1)))
        return a

    res = run_flying_laps(env, step, protocol)
    return list(res.lap_times), np.array(rows, float)


def last_pass(rows: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """The rows of the last pass through [lo, hi] metres."""
    picked = []
    for r in rows[::-1]:
        if lo <= r[0] <= hi:
            picked.append(r)
        elif picked and r[0] < lo:
            break
    if not picked:
        raise SystemExit(f"no step between {lo} and {hi} m: is the stretch on the track?")
    return np.array(picked[::-1])


def on_grid(rows: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """The row nearest each grid distance."""
    return rows[[int(np.argmin(np.abs(rows[:, 0] - s))) for s in grid]]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--from", dest="lo", type=float, required=True, help="stretch start (m along the lap)")
    ap.add_argument("--to", dest="hi", type=float, required=True, help="stretch end (m)")
    ap.add_argument("--every", type=float, default=20.0, help="row spacing (m)")
    ap.add_argument("--json", default=None, help="also write the rows here")
    ap.add_argument("--plot", default=None, help="also draw speed and lateral offset against distance here (.png)")
    args = ap.parse_args(argv)
    if not args.hi > args.lo or args.every <= 0:
        ap.error("need --to > --from and --every > 0")
    pol, ck = policy_from_checkpoint(args.checkpoint, weights="average")
    cfg = env_config_from_checkpoint(ck)
    scenario = cfg.scenario or "monza"
    ref = scenario_reference(scenario)
    protocol = FlyingLapProtocol(laps=1)
    p_laps, p_rows = record_lap(RacingEnv(flying_lap_config(cfg, protocol, float(ref.track.length))),
                                policy_driver(pol.driver(deterministic=True)), protocol)
    ai_protocol = ref.protocol(laps=1)
    ai_env = builtin_env(ref, ai_protocol)
    a_laps, a_rows = record_lap(ai_env, builtin_driver(ref, driver_config_for(scenario), ai_env.proprio_names),
                                ai_protocol)
    grid = np.arange(args.lo, args.hi + 1e-9, args.every)
    p, a = on_grid(last_pass(p_rows, args.lo, args.hi), grid), on_grid(last_pass(a_rows, args.lo, args.hi), grid)
    print(f"policy lap {p_laps}  built-in AI lap {a_laps}")
    print("     s | policy: km/h  lat   steer pedal off | AI: km/h  lat   steer pedal off")
    for s, x, y in zip(grid, p, a):
        print(f"{s:6.0f} | {x[1]:6.1f} {x[2]:+5.2f} {x[3]:+.2f} {x[4]:+.2f} {x[5]:.0f} "
              f"| {y[1]:6.1f} {y[2]:+5.2f} {y[3]:+.2f} {y[4]:+.2f} {y[5]:.0f}")
    if args.json:
        out = {"command": " ".join(sys.argv), "checkpoint": args.checkpoint, "scenario": scenario,
               "policy_lap_s": p_laps, "builtin_lap_s": a_laps, "columns": COLUMNS,
               "policy": p.round(3).tolist(), "builtin": a.round(3).tolist()}
        tmp = args.json + ".tmp"
        with open(tmp, "w") as f:
            json.dump(out, f, indent=1)
        os.replace(tmp, args.json)
    if args.plot:
        plot_stretch(grid, p, a, p_laps, a_laps, args.plot)


def plot_stretch(grid: np.ndarray, p: np.ndarray, a: np.ndarray, p_laps: list, a_laps: list, path: str) -> None:
    """Speed and lateral offset of both drivers over the stretch, written atomically to `path`."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    for rows, label in ((p, f"policy ({min(p_laps, default=float('nan')):.2f} s lap)"),
                        (a, f"built-in AI ({min(a_laps, default=float('nan')):.2f} s lap)")):
        ax1.plot(grid, rows[:, 1], label=label)
        ax2.plot(grid, rows[:, 2], label=label)
    ax1.set_ylabel("speed (km/h)")
    ax2.set_ylabel("lateral offset (m, + left)")
    ax2.set_xlabel("distance from the start/finish line (m)")
    ax2.axhline(0, color="grey", lw=0.5)
    ax1.legend()
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)


if __name__ == "__main__":
    main()
