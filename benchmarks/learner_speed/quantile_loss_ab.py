"""Interleaved A/B of the learner's step time: the quantile Huber loss through autograd (the textbook
form, `losses.quantile_huber_loss_reference`) against the fused loss with its own gradient
(`losses.quantile_huber_loss`, what the learner uses). Same process, same batch, rounds alternating,
so a busy machine slows both alike; prints one JSON object (median ms per gradient step).

    python benchmarks/learner_speed/quantile_loss_ab.py --agent privileged --rounds 10 --threads 1
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np
import torch

from pixelracer.agent import losses as L
from pixelracer.agent.config import AgentConfig
from pixelracer.agent.qrsac import QRSAC
from pixelracer.commands.bench import machine_info
from pixelracer.bench.learner import _batch

SHAPES = {"image": (64, 64, 3), "proprio": (17,), "course": (531,)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--agent", default="privileged", choices=("privileged", "vision"))
    p.add_argument("--rounds", type=int, default=10)
    p.add_argument("--steps", type=int, default=20, help="gradient steps per round and variant")
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    cfg = AgentConfig.from_preset("compact", args.agent)
    shapes = SHAPES if args.agent == "vision" else {k: v for k, v in SHAPES.items() if k != "image"}
    learner = QRSAC(cfg, shapes, seed=0)
    batch = _batch(np.random.default_rng(0), cfg.batch_size, SHAPES)
    if args.agent != "vision":
        batch["obs"].pop("image")
        batch["next_obs"].pop("image")
    fused = L.quantile_huber_loss
    variants = {"autograd": L.quantile_huber_loss_reference, "fused": fused}
    times: dict[str, list[float]] = {k: [] for k in variants}
    for _ in range(3):
        learner.update(batch)
    try:
        for _ in range(args.rounds):
            for name, loss in variants.items():
                L.quantile_huber_loss = loss       # the learner calls it through the module
                t = time.perf_counter()
                for _ in range(args.steps):
                    learner.update(batch)
                times[name].append((time.perf_counter() - t) / args.steps * 1e3)
    finally:
        L.quantile_huber_loss = fused
    med = {k: float(np.median(v)) for k, v in times.items()}
    print(json.dumps({"agent": args.agent, "batch": cfg.batch_size, "threads": args.threads, "rounds": args.rounds,
                      "median_ms_per_step": {k: round(v, 2) for k, v in med.items()},
                      "speedup": round(med["autograd"] / med["fused"], 3),
                      "ms_per_round": {k: [round(x, 2) for x in v] for k, v in times.items()},
                      "machine": machine_info()}, indent=1))


if __name__ == "__main__":
    main()
