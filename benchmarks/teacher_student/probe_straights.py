"""Why a privileged policy is slow on Monza's straights: its pedal along a lap, and what its critic thinks.

    python benchmarks/teacher_student/probe_straights.py runs/p_base_s0/best.pt --out probe.json

1. Lap: the policy's deterministic flying lap from the protocol's start; per 100 m of the lap
   (centre-line metres from the line) its mean speed, pedal (throttle > 0, brake < 0) and gear.
2. Critic (checkpoints that keep their critics, not `pixelracer export`'s policy files): on the
   racing line at a few points of the straights, at a few speeds, the lower of the two critics' mean
   Q for the pedal from -1 to 1 (steering held), and the actor's own action there.

Prints a table and writes everything to --out as JSON.
"""
from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from pixelracer.agent import AgentConfig
from pixelracer.agent.qrsac import QRSAC, to_tensors
from pixelracer.env import RacingEnv
from pixelracer.reference.reference import compute_reference
from pixelracer.train.checkpoint import env_config_from_checkpoint, load_checkpoint, policy_from_checkpoint

PROBES = ((400.0, 265.0), (500.0, 265.0), (600.0, 258.0), (1700.0, 223.0), (3600.0, 220.0), (500.0, 300.0),
          (700.0, 300.0))   # (centre-line s in m, speed in km/h): Monza's main straight, Curva Grande, the back straight
PEDALS = np.linspace(-1.0, 1.0, 9)


def flying_start_env(ck: dict, episode_seconds: float):
    """The checkpoint's env (no line starts), reset at the flying-lap protocol's start: (env, obs, info,
    run-up in metres before the line)."""
    cfg = env_config_from_checkpoint(ck).replace(episode_seconds=episode_seconds, line_start_share=0.0)
    names = cfg.resolved()
    ref = compute_reference(names["track"], names["car"], names["tyre"])
    start = ref.flying_start()
    env = RacingEnv(cfg)
    obs, info = env.reset(seed=0, options={"s": ref.track.length - start.run_up_m, "offset": start.offset,
                                           "speed": start.speed, "heading_offset": start.heading_offset})
    return env, obs, info, start.run_up_m


def lap_sections(ck_path: str, laps: int = 1, section_m: float = 100.0) -> dict:
    pol, ck = policy_from_checkpoint(ck_path)
    env, obs, info, run_up = flying_start_env(ck, 150.0 * (laps + 1))
    rows = []
    for _ in range(int(150 * 10 * (laps + 1))):
        a = pol.act({k: v[None] for k, v in obs.items()}, True)[0]
        obs, _, _, _, info = env.step(a)
        rows.append((info["progress"] - run_up, info["speed"] * 3.6, float(a[1]), info["gear"]))
        if info["lap_count"] >= laps:
            break
    rows = np.array(rows)
    out = []
    for s0 in np.arange(0.0, env.core.track.length, section_m):
        m = (rows[:, 0] >= s0) & (rows[:, 0] < s0 + section_m)
        if m.any():
            out.append({"from_m": float(s0), "speed_kmh": round(float(rows[m, 1].mean()), 1),
                        "pedal": round(float(rows[m, 2].mean()), 2), "gear": round(float(rows[m, 3].mean()), 1)})
    return {"lap_times_s": info["lap_times"], "lap_valid": info["lap_valid"], "sections": out}


def critic_probe(ck_path: str) -> list[dict] | None:
    ck = load_checkpoint(ck_path)
    if "critics" not in ck["learner"]:
        return None
    cfg = AgentConfig(**{k: v for k, v in ck["agent_config"].items() if k in AgentConfig.__dataclass_fields__})
    learner = QRSAC(cfg, {k: tuple(v) for k, v in ck["obs_shapes"].items()}, ck.get("proprio_names"))
    learner.load_state_dict(ck["learner"])
    env_cfg = env_config_from_checkpoint(ck).replace(line_start_share=0.0)
    names = env_cfg.resolved()
    ref = compute_reference(names["track"], names["car"], names["tyre"])
    env = RacingEnv(env_cfg)
    out = []
    for s, kmh in PROBES:
        obs, _ = env.reset(seed=0, options={"s": s, "offset": float(ref.line.offset_at(s)), "speed": kmh / 3.6})
        o = to_tensors({k: obs[k][None] for k in learner.keys}, "cpu")
        with torch.no_grad():
            mode = learner.actor(o).mode[0].numpy()
            q = [min(float(c(o, torch.tensor([[0.0, p]], dtype=torch.float32)).mean()) for c in learner.critics)
                 for p in PEDALS]
        out.append({"s_m": s, "speed_kmh": kmh, "actor_steer": round(float(mode[0]), 2),
                    "actor_pedal": round(float(mode[1]), 2), "q_by_pedal": dict(zip(map(float, PEDALS), map(float, q)))})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--out", help="write the results as JSON here")
    args = ap.parse_args()
    torch.set_num_threads(1)
    result = {"checkpoint": args.checkpoint, "lap": lap_sections(args.checkpoint), "critic": critic_probe(args.checkpoint)}
    print(f"lap {result['lap']['lap_times_s']} valid {result['lap']['lap_valid']}")
    for sec in result["lap"]["sections"]:
        print(f"  {sec['from_m']:6.0f} m  {sec['speed_kmh']:6.1f} km/h  pedal {sec['pedal']:+.2f}  gear {sec['gear']:.1f}")
    for p in result["critic"] or []:
        qs = " ".join(f"{k:+.2f}:{v:.0f}" for k, v in p["q_by_pedal"].items())
        print(f"  s={p['s_m']:.0f} m {p['speed_kmh']:.0f} km/h actor pedal {p['actor_pedal']:+.2f}; Q by pedal {qs}")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
