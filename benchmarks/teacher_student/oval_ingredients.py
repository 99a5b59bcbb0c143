"""Oval ablation of the teacher-student recipe's privileged ingredients (issue 14).

Each variant trains the privileged agent for 3,000 gradient steps from the built-in AI's
demonstrations (the settings of tests/test_train_learning.py) and is scored by the distance its
deterministic policy covers in 30 s rolling from 20 m/s (two starts). Usage:

    python benchmarks/teacher_student/oval_ingredients.py --seeds 0 1 --out benchmarks/teacher_student/oval_ingredients.jsonl
"""
import argparse
import json
import tempfile
import time

from pixelracer.train import fixed_horizon_return, policy_from_checkpoint, train
from pixelracer.train.checkpoint import env_config_from_checkpoint
from pixelracer.train.config import TrainConfig

OVAL = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear")
VARIANTS = {
    "paper": {},
    "layer_norm": {"critic_layer_norm": True},
    "demo_share": {"demo_share": 0.25},
    "w_off_30": {"w_off_course": 30.0},
    "demo_bc": {"demo_share": 0.25, "demo_bc_weight": 1.0, "demo_bc_steps": 3000},
    "demo_bc_ln": {"demo_share": 0.25, "demo_bc_weight": 1.0, "demo_bc_steps": 3000, "critic_layer_norm": True},
    "recipe": {"critic_layer_norm": True, "demo_share": 0.25, "w_off_course": 30.0},
}


def run(variant: str, seed: int) -> dict:
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        cfg = TrainConfig(**OVAL, agent="privileged", preset="compact", num_envs=32, chunk_steps=8, warmup_steps=10_000,
                          warmup_driver="builtin", warmup_noise=0.3, utd=0.1, batch_size=128, grad_steps_per_epoch=1000,
                          epochs=3, eval_laps=0, threads=1, replay_capacity=100_000, progress=False, seed=seed,
                          out=f"{d}/run", **VARIANTS[variant])
        ck = train(cfg)["checkpoint"]
        pol, c = policy_from_checkpoint(ck, weights="current")
        r = fixed_horizon_return(env_config_from_checkpoint(c), pol.driver(deterministic=True), 300, (0.0, 300.0),
                                 speed=20.0)
    return {"variant": variant, "seed": seed, "progress_m": round(r["progress_m"], 1), "return": round(r["return"], 1),
            "seconds": round(time.perf_counter() - t0, 1)}


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("--variants", nargs="+", default=list(VARIANTS))
    p.add_argument("--seeds", nargs="+", type=int, default=[0])
    p.add_argument("--out", default=None)
    a = p.parse_args()
    for seed in a.seeds:
        for v in a.variants:
            res = run(v, seed)
            print(json.dumps(res), flush=True)
            if a.out:
                with open(a.out, "a") as f:
                    f.write(json.dumps(res) + "\n")
