"""Is it the critic or the driver? The critics' best pedal along the policy's own lap, against the
true return of pressing harder there.

    python benchmarks/teacher_student/critic_vs_truth.py runs/p_ls08_std02_s0/last.pt --out critic_vs_truth.json

1. Critic (a checkpoint with its critics): on every step of the averaged actor's flying lap from the
   protocol's start, the pedal the twin critics value most (21 pedals from -1 to 1, the actor's own
   steering held; by the lower critic and by the critics' average), against the actor's pedal;
   reported per 100 m of the lap with the Q gap, max_pedal Q - Q(actor's action).
2. Truth (Monte Carlo, no critic): the same lap branched at a few points of the straights: the policy
   throughout, or full throttle for T seconds (steering by the policy) and then the policy; the
   discounted return of the env's reward (the critics' gamma) and the progress over the next 20 s.
   If the return grows with T where the critic says lift, the critic is wrong about the policy it values.
"""
from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from pixelracer.agent import AgentConfig
from pixelracer.agent.qrsac import QRSAC, to_tensors
from pixelracer.train.checkpoint import load_checkpoint
from probe_straights import flying_start_env   # this folder's probe: the same protocol start

PEDALS = torch.linspace(-1.0, 1.0, 21)
BRANCH_M = (1600.0, 3300.0, 4500.0)        # Curva Grande, the back straight, before the Parabolica
FULL_S = (0.0, 1.0, 2.0, 4.0)


def _lap_env(ck: dict):
    return flying_start_env(ck, 300.0)


def _learner(ck: dict) -> QRSAC:
    cfg = AgentConfig(**{k: v for k, v in ck["agent_config"].items() if k in AgentConfig.__dataclass_fields__})
    learner = QRSAC(cfg, {k: tuple(v) for k, v in ck["obs_shapes"].items()}, ck.get("proprio_names"))
    state = ck["learner"]
    if "actor_opt" in state:
        learner.load_state_dict(state)
        return learner
    # a teacher file (`pixelracer export --with-critics`): the networks without optimiser state
    learner.actor.load_state_dict(state["actor"])
    learner.init_critics_from(state)
    if learner.avg_actor is not None:
        learner.avg_actor.load_state_dict(state.get("avg_actor", state["actor"]))
    return learner


def _actor(learner: QRSAC, weights: str = "average"):
    if weights == "current" or learner.avg_actor is None:
        return learner.actor
    return learner.avg_actor


def critic_along_lap(ck: dict, section_m: float = 100.0, weights: str = "average") -> dict:
    learner = _learner(ck)
    actor = _actor(learner, weights)
    env, obs, info, run_up = _lap_env(ck)
    rows = []
    for _ in range(3000):
        o = to_tensors({k: obs[k][None] for k in learner.keys}, "cpu")
        with torch.no_grad():
            a = actor(o).mode[0]
            acts = torch.stack([a[0].repeat(len(PEDALS)), PEDALS], 1)
            oo = {k: v.repeat(len(PEDALS), *[1] * (v.dim() - 1)) for k, v in o.items()}
            q1, q2 = (c(oo, acts).mean(1) for c in learner.critics)
            q_min, q_avg = torch.minimum(q1, q2), 0.5 * (q1 + q2)
            qa = min(float(c(o, a[None]).mean()) for c in learner.critics)
        rows.append((info["progress"] - run_up, info["speed"] * 3.6, float(a[1]), float(PEDALS[q_min.argmax()]),
                     float(PEDALS[q_avg.argmax()]), float(q_min.max()) - qa))
        obs, _, term, trunc, info = env.step(a.numpy())
        if info["lap_count"] >= 1 or term or trunc:
            break
    r = np.array(rows)
    sections = []
    for s0 in np.arange(0.0, env.core.track.length, section_m):
        m = (r[:, 0] >= s0) & (r[:, 0] < s0 + section_m)
        if m.any():
            x = r[m].mean(0)
            sections.append({"from_m": float(s0), "speed_kmh": round(x[1], 1), "actor_pedal": round(x[2], 2),
                             "best_pedal_lower_critic": round(x[3], 2), "best_pedal_critic_average": round(x[4], 2),
                             "q_gap": round(x[5], 2)})
    return {"lap_times_s": info["lap_times"], "lap_valid": info["lap_valid"], "sections": sections}


def branch_returns(ck: dict, policy, branch_m: float, full_s: float, horizon_steps: int = 200) -> dict:
    """The policy's lap, with full throttle for `full_s` seconds from `branch_m` on."""
    gamma = ck["agent_config"]["gamma"]
    env, obs, info, run_up = _lap_env(ck)
    k, ret, disc, p0 = None, 0.0, 1.0, 0.0
    for step in range(4000):
        a = policy.act({kk: v[None] for kk, v in obs.items()}, True)[0].copy()
        if k is None and info["progress"] - run_up >= branch_m:
            k, p0 = step, info["progress"]
        if k is not None and step - k < round(full_s * 10):
            a[1] = 1.0
        obs, r, term, trunc, info = env.step(a)
        if k is not None:
            ret += disc * r
            disc *= gamma
            if step - k + 1 >= horizon_steps:
                break
        if term or trunc:
            break
    return {"branch_m": branch_m, "full_throttle_s": full_s, "discounted_return": round(ret, 2),
            "progress_20s_m": round(info["progress"] - p0, 1), "speed_after_20s_kmh": round(info["speed"] * 3.6, 1)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("checkpoint", help="a training checkpoint (with critics)")
    ap.add_argument("--out", help="write the results as JSON here")
    ap.add_argument("--branch-m", default=",".join(f"{m:g}" for m in BRANCH_M),
                    help="comma-separated distances from the line where the lap is branched (default %(default)s)")
    ap.add_argument("--full-s", default=",".join(f"{t:g}" for t in FULL_S),
                    help="comma-separated seconds of full throttle in each branch (default %(default)s)")
    ap.add_argument("--weights", choices=("average", "current"), default="average",
                    help="drive the averaged actor (the evaluations', default) or the actor as last trained")
    ap.add_argument("--section-m", type=float, default=100.0, help="length of the lap's sections (default 100)")
    args = ap.parse_args()
    branch_m = [float(x) for x in args.branch_m.split(",")]
    full_s = [float(x) for x in args.full_s.split(",")]
    torch.set_num_threads(1)
    from pixelracer.train.checkpoint import policy_from_checkpoint
    ck = load_checkpoint(args.checkpoint)
    if "critics" not in ck["learner"]:
        raise SystemExit(f"{args.checkpoint}: no critics in this file (an exported policy); give a training checkpoint")
    policy, _ = policy_from_checkpoint(args.checkpoint, weights=args.weights)
    lap = critic_along_lap(ck, args.section_m, args.weights)
    branches = [branch_returns(ck, policy, m, t) for m in branch_m for t in full_s]
    print(f"lap {lap['lap_times_s']} valid {lap['lap_valid']}")
    print(f"{'from_m':>7} {'km/h':>6} {'actor':>6} {'best(min)':>9} {'best(avg)':>9} {'Q gap':>6}")
    for s in lap["sections"]:
        print(f"{s['from_m']:7.0f} {s['speed_kmh']:6.0f} {s['actor_pedal']:6.2f} {s['best_pedal_lower_critic']:9.2f} "
              f"{s['best_pedal_critic_average']:9.2f} {s['q_gap']:6.1f}")
    for b in branches:
        print(f"branch at {b['branch_m']:.0f} m, full throttle {b['full_throttle_s']:g} s: discounted return "
              f"{b['discounted_return']:.1f}, progress in 20 s {b['progress_20s_m']:.1f} m")
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"checkpoint": args.checkpoint, "weights": args.weights, "lap": lap, "branches": branches}, f, indent=1)


if __name__ == "__main__":
    main()
