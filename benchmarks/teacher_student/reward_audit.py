"""Does the reward prefer the built-in AI's lap to the policy's? The five components along one flying lap.

    python benchmarks/teacher_student/reward_audit.py policies/monza_privileged.pt builtin --out audit.json

Each driver (a checkpoint, or `builtin` for the built-in AI on the first checkpoint's env) drives
one flying lap from the evaluations' start (`pixelracer eval`'s first car) in the env its checkpoint was trained in (the built-in AI:
the first checkpoint's; all must share the reward weights), deterministic actions. For each, it prints the lap time and validity,
the lap's sum of each weighted reward component (progress is the lap's length for every driver), the
mean reward per control step (what a discounted objective rewards: a faster lap fits the same
progress into fewer steps) and the mean over the lap's states of the discounted return that follows
(gamma of the first checkpoint's agent; the run-up and one more lap after the line give every state
a full horizon).

If the faster driver also has the higher reward rate and returns, the reward ranks laps by speed and
the gap is the learner's; if not, the steering penalties (or the off-course one) price the faster
driving out, and no learner will find it.
"""
from __future__ import annotations

import argparse
import json

import numpy as np

from pixelracer.env.reward import RewardConfig
from pixelracer.reference.reference import builtin_driver, compute_reference, driver_config_for
from pixelracer.train.checkpoint import env_config_from_checkpoint, policy_from_checkpoint
from pixelracer.env import RacingEnv
from pixelracer.train.evaluate import eval_protocol, track_length

COMPONENTS = ("progress", "off_course", "wall", "steer_change", "steer_history")


def weights(cfg: RewardConfig) -> dict[str, float]:
    return {"progress": cfg.w_progress, "off_course": cfg.w_off_course, "wall": cfg.w_wall,
            "steer_change": cfg.w_steer_change, "steer_history": cfg.w_steer_history}


def evaluation_start_env(ck: dict, episode_seconds: float):
    """The checkpoint's env (no line starts) reset at the evaluations' start (`pixelracer eval`'s car 0):
    (env, obs, info, run-up in metres before the line)."""
    cfg = env_config_from_checkpoint(ck).replace(episode_seconds=episode_seconds, line_start_share=0.0)
    protocol = eval_protocol(1, 300.0)
    env = RacingEnv(cfg)
    obs, info = env.reset(seed=0, options=protocol.reset_options(track_length(cfg)))
    return env, obs, info, protocol.start.run_up_m


def drive(name: str, base_ck: dict, laps: int = 2) -> dict:
    """Per-step rows of `laps` laps (the first is timed and audited, the rest gives its horizon)."""
    pol = None
    if name != "builtin":
        pol, ck = policy_from_checkpoint(name)
        if env_config_from_checkpoint(ck).reward != env_config_from_checkpoint(base_ck).reward:
            raise ValueError(f"{name} was trained with other reward weights than the first checkpoint")
        base_ck = ck                                       # its own env: a vision policy needs the images
    env, obs, info, run_up = evaluation_start_env(base_ck, 150.0 * (laps + 1))
    if pol is None:
        names = env.cfg.resolved()
        ref = compute_reference(names["track"], names["car"], names["tyre"])
        drv = builtin_driver(ref, driver_config_for(env.cfg.scenario), proprio=env.proprio_names)   # its tuning
        drv.reset(obs, info)
        act = lambda o, i: drv(o, i)                      # noqa: E731
    else:
        act = lambda o, i: pol.act({k: v[None] for k, v in o.items()}, True)[0]   # noqa: E731
    rows, comps = [], []
    for _ in range(int(150 * 10 * (laps + 1))):
        obs, reward, term, trunc, info = env.step(act(obs, info))
        rows.append((info["progress"] - run_up, float(reward), info["lap_count"]))
        comps.append([float(info["reward_components"][c]) for c in COMPONENTS])
        if info["lap_count"] >= laps or term or trunc:
            break
    return {"rows": np.array(rows), "comps": np.array(comps), "lap_times": list(info["lap_times"]),
            "lap_valid": list(info["lap_valid"]), "w": weights(env.cfg.reward)}


def audit(name: str, base_ck: dict, gamma: float) -> dict:
    d = drive(name, base_ck)
    rows, comps = d["rows"], d["comps"]
    lap = (rows[:, 0] >= 0.0) & (rows[:, 2] < 1)          # the first timed lap's steps
    r = rows[:, 1]
    g = np.zeros_like(r)
    acc = 0.0
    for t in range(len(r) - 1, -1, -1):                   # the discounted return after each step
        acc = r[t] + gamma * acc
        g[t] = acc
    weighted = {c: float(d["w"][c] * comps[lap, k].sum()) for k, c in enumerate(COMPONENTS)}
    return {"driver": name, "lap_time_s": d["lap_times"][0] if d["lap_times"] else None,
            "lap_valid": d["lap_valid"][0] if d["lap_valid"] else None, "steps": int(lap.sum()),
            "weighted_sums": {k: round(v, 2) for k, v in weighted.items()},
            "reward_per_step": round(float(r[lap].mean()), 4),
            "progress_per_step_m": round(float(comps[lap, 0].mean()), 4),
            "penalties_per_step": round(float(r[lap].mean() - d["w"]["progress"] * comps[lap, 0].mean()), 4),
            "mean_discounted_return": round(float(g[lap].mean()), 2)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("drivers", nargs="+", help="checkpoints, or 'builtin' (the first must be a checkpoint)")
    ap.add_argument("--out", help="write the results as JSON here")
    args = ap.parse_args()
    if args.drivers[0] == "builtin":
        ap.error("the first driver must be a checkpoint: its env (reward, latency, view) is the audit's")
    _, base_ck = policy_from_checkpoint(args.drivers[0])
    gamma = float(base_ck["agent_config"]["gamma"])
    out = {"env": env_config_from_checkpoint(base_ck).resolved(), "gamma": gamma,
           "drivers": [audit(n, base_ck, gamma) for n in args.drivers]}
    for a in out["drivers"]:
        print(json.dumps(a))
    if args.out:
        with open(args.out, "w") as f:
            json.dump(out, f, indent=1, default=str)


if __name__ == "__main__":
    main()
