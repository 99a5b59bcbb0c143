"""Learner throughput: QR-SAC gradient steps per second for each preset at its default batch size.

Random batches of the vision agent's inputs (64x64x3 uint8 images, 17 proprio, 531 course values);
one step is a full update (target, both critics, actor, Polyak). The paper preset is measured over a
few steps only. Runs on CPU, and on CUDA too when torch sees a GPU.
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

from ..commands.options import layer_widths, positive_float


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--agent", default="vision", help="agent variant (default vision)")
    p.add_argument("--seconds", type=positive_float, default=4.0, help="measuring time per compact figure (default 4)")
    p.add_argument("--paper-steps", type=int, default=3, help="timed steps for the paper preset on CPU (default 3)")
    p.add_argument("--threads", type=int, default=0,
                   help="torch threads (0: compact measured with 1 and with all cores, the faster one reported)")
    p.add_argument("--presets", default="compact,paper", help="comma-separated presets (default compact,paper)")
    p.add_argument("--no-cuda", action="store_true", help="skip the CUDA figures even if a GPU is present")
    p.add_argument("--critic-hidden", type=layer_widths, default=None,
                   help="the critics' hidden layer widths, e.g. 512,512,512 (default: the preset's)")


# Issue 14's goals hold "on a machine where `pixelracer bench learner` gives about 18 compact gradient
# steps/s (2 threads)"; on another machine the budgets scale by that ratio.
REFERENCE_STEPS_PER_S = 18.0
REFERENCE_BUDGETS_H = {"privileged": 1.5, "vision": 3.0}


def scaled_budgets(steps_per_s: float, reference: float = REFERENCE_STEPS_PER_S) -> dict:
    """The wall-clock budgets of the Monza goals (benchmarks/teacher_student/) on a machine whose compact
    vision learner runs `steps_per_s` gradient steps per second: the reference budgets x reference / measured."""
    if steps_per_s <= 0:
        raise ValueError(f"steps_per_s must be > 0, got {steps_per_s}")
    scale = reference / steps_per_s
    return {"reference_steps_per_s": reference, "scale": round(scale, 3),
            **{f"{k}_h": round(h * scale, 2) for k, h in REFERENCE_BUDGETS_H.items()}}


def _batch(rng, batch: int, shapes: dict) -> dict:
    def obs():
        return {"image": rng.integers(0, 256, (batch, *shapes["image"]), dtype=np.uint8),
                "proprio": rng.normal(size=(batch, *shapes["proprio"])).astype(np.float32),
                "course": (rng.normal(size=(batch, *shapes["course"])) * 20).astype(np.float32)}
    return {"obs": obs(), "next_obs": obs(), "action": rng.uniform(-1, 1, (batch, 2)).astype(np.float32),
            "returns": rng.normal(size=batch).astype(np.float32), "discount": np.full(batch, 0.93, np.float32)}


def measure(preset: str, agent: str, device: str, seconds: float, max_steps: int | None, warmup: int = 2,
            critic_hidden: tuple[int, ...] | None = None) -> dict:
    import torch
    from ..agent import QRSAC, AgentConfig
    cfg = AgentConfig.from_preset(preset, agent, critic_hidden=critic_hidden)
    shapes = {"image": (64, 64, 3), "proprio": (17,), "course": (531,)}
    learner = QRSAC(cfg, shapes, device=device, seed=0)
    batch = _batch(np.random.default_rng(0), cfg.batch_size, shapes)
    sync = torch.cuda.synchronize if device.startswith("cuda") else (lambda: None)
    for _ in range(warmup):
        learner.update(batch)
    sync()
    steps, t0, c0 = 0, time.perf_counter(), time.process_time()
    while True:
        learner.update(batch)
        steps += 1
        sync()
        dt = time.perf_counter() - t0
        if (max_steps is not None and steps >= max_steps) or (max_steps is None and dt >= seconds):
            break
    cpu = time.process_time() - c0
    # steps per CPU-second of this process: on a shared or loaded machine the wall-clock rate falls with
    # the load, this one much less (with one thread it is the rate the step would have on an idle core)
    return {"grad_steps_per_s": round(steps / dt, 2), "grad_steps_per_cpu_s": round(steps / max(cpu, 1e-9), 2),
            "batch": cfg.batch_size, "agent": agent, "critic_hidden": list(learner.critic_widths()),
            "device": device, "steps_timed": steps, "parameters": learner.parameter_counts()}


def run(args: argparse.Namespace) -> dict:
    import torch
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    candidates = [args.threads] if args.threads else sorted({1, cores})
    out: dict = {}
    presets = [p.strip() for p in args.presets.split(",") if p.strip()]
    by_threads: dict[int, dict] = {}
    best_threads = candidates[0]
    if "compact" in presets:
        for t in candidates:
            torch.set_num_threads(t)
            by_threads[t] = measure("compact", args.agent, "cpu", args.seconds, None, warmup=3,
                                     critic_hidden=args.critic_hidden)
        best_threads = max(by_threads, key=lambda t: by_threads[t]["grad_steps_per_s"])
        out["compact"] = dict(by_threads[best_threads], torch_threads=best_threads)
        if len(by_threads) > 1:
            out["compact"]["by_threads"] = {str(t): r["grad_steps_per_s"] for t, r in by_threads.items()}
        if args.agent == "vision" and args.critic_hidden is None:   # the goals' reference figure
            out["compact"]["scaled_budgets"] = scaled_budgets(out["compact"]["grad_steps_per_s"])
    torch.set_num_threads(best_threads)
    if "paper" in presets:
        out["paper"] = dict(measure("paper", args.agent, "cpu", args.seconds, args.paper_steps, warmup=1,
                                    critic_hidden=args.critic_hidden),
                            torch_threads=best_threads)
    if torch.cuda.is_available() and not args.no_cuda:
        out["cuda"] = {p: measure(p, args.agent, "cuda", args.seconds, None, warmup=5,
                                   critic_hidden=args.critic_hidden) for p in presets}
    out["cpu_cores"] = cores
    out["torch"] = torch.__version__
    out["load_average"] = [round(x, 2) for x in os.getloadavg()] if hasattr(os, "getloadavg") else None
    return out
