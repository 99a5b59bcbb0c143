"""How well can the compact privileged actor fit the built-in AI's actions? (issue 14, 'AI labels')

The built-in AI (noise 0.15) drives 32 cars on Monza for 480 steps; every state is labelled with the
AI's noise-free action (the labeller of `--ai-label-weight`); the privileged actor is fitted to the
labels by plain supervised regression of its deterministic action (no RL term) and the held-out
mean squared error per action dimension is printed as JSON lines.

    python benchmarks/teacher_student/ai_clone_fit.py [--steps 3000]
"""
from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from pixelracer.agent.networks import Actor
from pixelracer.env import EnvConfig, RacingVectorEnv
from pixelracer.train.collector import Collector
from pixelracer.train.demo import DemoDriver
from pixelracer.train.loop import ai_labeller


def _rounded(values, digits: int = 4) -> list[float]:
    return [round(float(v), digits) for v in values]


def labelled_states(scenario: str, cars: int, chunks: int, seed: int = 0):
    env = RacingVectorEnv(cars, EnvConfig(scenario=scenario, image=False))
    demo = DemoDriver(env, 0.15, seed=seed)
    col = Collector(env, None, ("proprio", "course"), seed=seed, labeller=ai_labeller(env))
    parts = [col.collect(8, demo=demo) for _ in range(chunks)]
    flat = lambda key: np.concatenate([p.obs[key].reshape(-1, p.obs[key].shape[-1]) for p in parts])  # noqa: E731
    shapes = {k: tuple(env.single_observation_space[k].shape) for k in env.single_observation_space.spaces}
    return flat("proprio"), flat("course"), flat("ai_action"), shapes, list(env.proprio_names)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="monza")
    ap.add_argument("--steps", type=int, default=3000)
    args = ap.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    P, C, Y, shapes, names = labelled_states(args.scenario, 32, 60)
    print(json.dumps({"states": len(Y), "label_variance": _rounded(Y.var(0)),
                      "share_at_bounds": _rounded((np.abs(Y) > 0.99).mean(0))}))
    actor = Actor("privileged", "compact", shapes, names, "truncated", 0.1, 2.0)
    opt = torch.optim.Adam(actor.parameters(), 3e-4)
    idx = np.random.default_rng(0).permutation(len(Y))
    train, test = idx[: int(0.9 * len(Y))], idx[int(0.9 * len(Y)):]
    rng = np.random.default_rng(1)

    def batch(rows):
        return {"proprio": torch.as_tensor(P[rows]), "course": torch.as_tensor(C[rows])}, torch.as_tensor(Y[rows])

    for step in range(args.steps + 1):
        if step % 500 == 0:
            with torch.no_grad():
                o, y = batch(test)
                mse = ((actor(o).mode - y) ** 2).mean(0).numpy()
            r2 = 1.0 - mse / Y[test].var(0)
            print(json.dumps({"step": step, "test_mse": _rounded(mse), "test_r2": _rounded(r2, 3)}))
        o, y = batch(rng.choice(train, 256))
        loss = ((actor(o).mode - y) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()


if __name__ == "__main__":
    main()
