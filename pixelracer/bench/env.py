"""Environment throughput: full steps (physics, image, observations, reward) per second."""
from __future__ import annotations

import argparse
import os

import numpy as np

from ..commands.options import positive_float
from .common import rate


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", default="monza")
    p.add_argument("--num-envs", type=int, default=16, help="cars in the vector env (default 16)")
    p.add_argument("--seconds", type=positive_float, default=6.0, help="measuring time per figure (default 6)")
    p.add_argument("--no-image", action="store_true", help="measure without rendering (privileged agents)")


def run(args: argparse.Namespace) -> dict:
    from ..env import EnvConfig, RacingEnv, RacingVectorEnv
    cfg = EnvConfig(scenario=args.scenario, image=not args.no_image)
    rng = np.random.default_rng(0)
    env = RacingEnv(cfg)
    env.reset(seed=0)
    single = rate(lambda: _step_single(env, rng), 1, args.seconds)
    vec = RacingVectorEnv(args.num_envs, cfg)
    vec.reset(seed=0)
    batched = rate(lambda: vec.step(rng.uniform(-1, 1, (args.num_envs, 2))), args.num_envs, args.seconds)
    return {"scenario": args.scenario, "image": cfg.image, "num_envs": args.num_envs,
            "env_steps_per_s": round(single, 1), "vector_env_steps_per_s": round(batched, 1),
            "simulated_s_per_s_vector": round(batched * 0.1, 1), "cpu_cores_available": len(os.sched_getaffinity(0))}


def _step_single(env, rng) -> None:
    _, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 2))
    if term or trunc:
        env.reset()
