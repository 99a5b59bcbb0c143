"""Where a trained agent gains or loses time against the built-in AI: speed and time delta along the lap.

    python benchmarks/plot_scripts/plot_lap_comparison.py runs/monza_privileged/last.pt runs/monza_vision/last.pt \
        -o benchmarks/monza_issue6/monza_lap_comparison.png [--json benchmarks/monza_issue6/monza_lap_comparison.json]

Each checkpoint drives the flying-lap protocol (2 laps; its fastest valid lap is used, else its
fastest lap); the built-in AI drives the scenario's protocol (best of 2). Top: speed against the
distance along the centre line, with the reference profile; bottom: each driver's time minus the
built-in AI's at the same distance (positive = behind). The JSON holds the lap times and the time
lost per 500 m section against the built-in AI.
"""
from __future__ import annotations

import argparse
import json
import os

import numpy as np

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

SECTION_M = 500.0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoints", nargs="+")
    p.add_argument("-o", "--out", required=True)
    p.add_argument("--json", default=None)
    p.add_argument("--laps", type=int, default=2)
    a = p.parse_args()
    from pixelracer.env import RacingEnv
    from pixelracer.env.flying_lap import FlyingLapProtocol, flying_lap_config, policy_driver, run_flying_laps
    from pixelracer.reference import driver_config_for, run_builtin_ai, scenario_reference
    from pixelracer.train.checkpoint import env_config_from_checkpoint, policy_from_checkpoint

    drivers = []
    task = None
    for path in a.checkpoints:
        pol, ck = policy_from_checkpoint(path)
        cfg = env_config_from_checkpoint(ck)
        here = (cfg.scenario, cfg.track, cfg.car, cfg.tyre)
        if task is not None and here != task:
            raise SystemExit(f"{path}: trained on {here}, the first checkpoint on {task}: compare like with like")
        task = here
        protocol = FlyingLapProtocol(laps=a.laps)
        probe = RacingEnv(cfg.replace(image=False))
        env = RacingEnv(flying_lap_config(cfg, protocol, probe.core.track.length))
        res = run_flying_laps(env, policy_driver(pol.driver(deterministic=True)), protocol, record=True)
        label = f"{os.path.basename(os.path.dirname(os.path.abspath(path)))} ({ck['agent_config']['variant']})"
        drivers.append((label, res))
    scenario, track, car, tyre = task
    overridden = any((track, car, tyre))
    ref = scenario_reference(scenario, track=track, car=car, tyre=tyre)
    length = ref.track.length
    ai = run_builtin_ai(ref, laps=a.laps, config=driver_config_for(None if overridden else scenario), record=True)
    traces = {label: _lap(res, length) for label, res in [("built-in AI", ai)] + drivers}
    base = traces["built-in AI"]
    grid = np.arange(0.0, length, 5.0)
    t_ai = np.interp(grid, base["d"], base["t"])

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(11, 7), sharex=True)
    u = ref.u_at(grid)
    ax1.plot(grid, ref.profile.speed_at(u) * 3.6, color="0.6", lw=1, label=f"reference profile ({ref.lap_time:.2f} s)")
    summary = {"scenario": scenario, "track": ref.track.name, "car": ref.car.name, "tyre": ref.tyre.name,
               "reference_lap_s": ref.lap_time, "drivers": {}}
    for label, tr in traces.items():
        if tr is None:
            summary["drivers"][label] = {"lap_s": None}
            continue
        name = f"{label}: {tr['lap_s']:.2f} s{'' if tr['valid'] else ' (invalid)'}"
        ax1.plot(tr["d"], tr["v"] * 3.6, lw=1.2, label=name)
        t = np.interp(grid, tr["d"], tr["t"])
        ax2.plot(grid, t - t_ai, lw=1.2, label=label)
        edges = np.arange(0.0, length + SECTION_M, SECTION_M)
        te = np.interp(np.minimum(edges, length - 1e-6), tr["d"], tr["t"]) - np.interp(np.minimum(edges, length - 1e-6),
                                                                                      base["d"], base["t"])
        summary["drivers"][label] = {"lap_s": tr["lap_s"], "valid": tr["valid"],
                                     "loss_vs_ai_per_500m_s": [round(float(x), 3) for x in np.diff(te)]}
    ax1.set_ylabel("speed (km/h)")
    ax1.legend(fontsize=8, loc="lower right")
    ax1.grid(alpha=0.3)
    ax2.axhline(0.0, color="k", lw=0.8)
    ax2.set_ylabel("time behind the built-in AI (s)")
    ax2.set_xlabel(f"distance from the start/finish line (m), {ref.track.name}")
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(summary, f, indent=2)
    print(json.dumps(summary, indent=2))


def _lap(result, length: float) -> dict | None:
    """The fastest valid lap (else the fastest) of a recorded run: distance along the lap, time, speed."""
    tr = result.trace
    if tr is None or not result.lap_times:
        return None
    k = sorted(range(len(result.lap_times)), key=lambda i: (not result.valid[i], result.lap_times[i]))[0]
    # lap_count counts the completed timed laps: timed lap k runs while it equals k (lap 0 shares
    # that with the untimed run-up, which ends where s wraps past the line)
    sel = np.nonzero(np.asarray(tr["lap"]) == k)[0]
    if k == 0:
        wraps = np.nonzero(np.diff(np.asarray(tr["s"])[sel]) < -0.5 * length)[0]
        if len(wraps):
            sel = sel[wraps[0] + 1:]
    t = np.asarray(tr["t"])[sel]
    s = np.mod(np.asarray(tr["s"])[sel], length)
    v = np.asarray(tr["speed"])[sel]
    keep = np.r_[True, np.diff(s) > 0]              # monotone distance for interpolation
    return {"t": t[keep] - t[0], "d": s[keep], "v": v[keep], "lap_s": result.lap_times[k], "valid": result.valid[k]}


if __name__ == "__main__":
    main()
