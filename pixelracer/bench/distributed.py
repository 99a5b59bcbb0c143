"""Distributed training throughput: a short training with 0 (the single-process loop), 1 and 2 local
Ray workers; env steps/s, gradient steps/s and the median weight lag of each.

The task is the oval with the privileged agent (`--agent`; no images: a fast env) and the compact preset, no
evaluation, a short warm-up; each run stops after `--grad-steps` gradient steps (one epoch). Rates
are over the training itself (Ray start-up and actor creation excluded; their time is reported as
`startup_s`). The weight lag is in gradient steps (0 for the single-process loop, where the weights
go to the collector after every learning phase). One local Ray instance serves all worker counts.
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time

from ..commands.options import positive_float


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--agent", default="privileged",
                   help="agent variant (default privileged: no images; vision renders, collection-bound)")
    p.add_argument("--workers-list", default="0,1,2", help="comma-separated worker counts (default 0,1,2)")
    p.add_argument("--grad-steps", type=int, default=300, help="gradient steps of each run (default 300)")
    p.add_argument("--num-envs", type=int, default=8, help="cars per worker (and of the single loop; default 8)")
    p.add_argument("--chunk-steps", type=int, default=8, help="steps per car per chunk (default 8)")
    p.add_argument("--utd", type=positive_float, default=0.25, help="update-to-data ratio (default 0.25, the loop's)")
    p.add_argument("--batch-size", type=int, default=128, help="learner batch size (default 128)")
    p.add_argument("--warmup-steps", type=int, default=256, help="random-action steps first (default 256)")
    p.add_argument("--publish-every", type=int, default=32, help="gradient steps between publications (default 32)")
    p.add_argument("--threads", type=int, default=1, help="learner torch threads (default 1)")
    p.add_argument("--sync", action="store_true", help="synchronous distributed mode instead of asynchronous")
    p.add_argument("--device", default="cpu", help="learner device (default cpu)")


def _config(args, workers: int, out: str):
    from ..train import TrainConfig
    return TrainConfig(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear",
                       agent=args.agent, preset="compact", num_envs=args.num_envs, chunk_steps=args.chunk_steps,
                       utd=args.utd, batch_size=args.batch_size, warmup_steps=args.warmup_steps,
                       grad_steps_per_epoch=args.grad_steps, epochs=1, eval_laps=0, replay_capacity=200_000,
                       threads=args.threads, progress=False, log_every=10**9, device=args.device, out=out,
                       workers=workers, sync=bool(args.sync and workers > 0), publish_every=args.publish_every)


def run(args: argparse.Namespace) -> dict:
    counts = [int(x) for x in args.workers_list.split(",") if x.strip()]
    from ..train import train
    result: dict = {"workers": {}}
    started_ray = False
    try:
        with tempfile.TemporaryDirectory(prefix="pixelracer-bench-distributed-") as tmp:
            for n in counts:
                if n > 0 and not started_ray:
                    import ray
                    if not ray.is_initialized():
                        t0 = time.perf_counter()
                        cores = os.cpu_count() or 1
                        ray.init(num_cpus=max(cores, max(counts)), include_dashboard=False, log_to_driver=False,
                                 logging_level="WARNING")
                        started_ray = True
                        result["ray_init_s"] = round(time.perf_counter() - t0, 2)
                t0 = time.perf_counter()
                s = train(_config(args, n, os.path.join(tmp, f"w{n}")))
                total = time.perf_counter() - t0
                if n == 0:
                    wall = max(s["wall_s"], 1e-9)
                    entry = {"env_steps_per_s": round(s["env_steps"] / wall, 1),
                             "grad_steps_per_s": round(s["grad_steps"] / wall, 1),
                             "median_weight_lag": 0.0, "mode": "single-process"}
                else:
                    entry = {"env_steps_per_s": s["env_steps_per_s"], "grad_steps_per_s": s["grad_steps_per_s"],
                             "median_weight_lag": s["median_weight_lag"], "mean_weight_lag": s["mean_weight_lag"],
                             "max_weight_lag": s["max_weight_lag"], "mode": s["mode"],
                             "worker_env_steps_per_s": s["worker_env_steps_per_s"],
                             "startup_s": s["startup_s"], "worker_restarts": s["worker_restarts"]}
                entry.update(env_steps=s["env_steps"], grad_steps=s["grad_steps"],
                             train_seconds=round(s.get("run_seconds", s["wall_s"]), 2), total_seconds=round(total, 2))
                result["workers"][str(n)] = entry
    finally:
        if started_ray:
            import ray
            ray.shutdown()
    base = result["workers"].get("0")
    if base:
        for n, e in result["workers"].items():
            e["env_speedup_vs_0"] = round(e["env_steps_per_s"] / max(base["env_steps_per_s"], 1e-9), 2)
    result["config"] = {"track": "oval", "agent": args.agent, "preset": "compact", "cars_per_worker": args.num_envs,
                        "chunk_steps": args.chunk_steps, "utd": args.utd, "batch_size": args.batch_size,
                        "grad_steps": args.grad_steps, "warmup_steps": args.warmup_steps,
                        "publish_every": args.publish_every, "learner_threads": args.threads,
                        "device": args.device, "mode": "sync" if args.sync else "async"}
    result["cpu_cores"] = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    result["load_average"] = [round(x, 2) for x in os.getloadavg()] if hasattr(os, "getloadavg") else None
    result["note"] = ("the update-to-data ratio is held in every mode, so grad_steps_per_s ~= utd x env_steps_per_s "
                      "once learning starts; workers help when collection (not the learner) is the bottleneck")
    return result
