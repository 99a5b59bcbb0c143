"""Demonstration warm-up: the built-in AI drives every car, with exploration noise.

Uniform random warm-up actions leave the cars standing within seconds, and a critic trained on
that data prefers braking at full lock (no penalty) over driving (benchmarks/short_run/README.md). With
`--warmup-driver builtin` the warm-up steps come from the built-in AI (`pixelracer.reference`)
with Gaussian noise on its actions, so the replay starts with driving. This departs from the
paper, which learns from uniform exploration; the default stays `random`.
"""
from __future__ import annotations

import numpy as np


class DemoDriver:
    """A batch driver for `Collector.collect(demo=...)`: one built-in AI per car of `env`.

    Args:
        env: the `RacingVectorEnv` being collected from (its config names track, car and tyre).
        noise: std of the Gaussian noise added to each action component (then clipped to [-1, 1]).
        seed: seed of the noise.
    """

    def __init__(self, env, noise: float = 0.3, seed: int | None = None):
        from ..reference.reference import builtin_driver, compute_reference
        names = env.cfg.resolved()
        ref = compute_reference(names["track"], names["car"], names["tyre"])
        self.drivers = [builtin_driver(ref, proprio=env.proprio_names) for _ in range(env.num_envs)]
        self.noise = float(noise)
        self.rng = np.random.default_rng(seed)
        self.fresh = np.ones(env.num_envs, dtype=bool)

    def __call__(self, obs: dict[str, np.ndarray], infos: dict) -> np.ndarray:
        actions = np.empty((len(self.drivers), 2))
        for i, driver in enumerate(self.drivers):
            info = {"position": infos["position"][i], "heading": float(infos["heading"][i]),
                    "speed": float(infos["speed"][i])}
            if self.fresh[i]:  # a new episode: find the car on the line from scratch
                driver.idx, _ = driver._nearest(info["position"][0], info["position"][1], window=None)
                driver.integral = 0.0
                self.fresh[i] = False
            actions[i] = driver({"proprio": obs["proprio"][i]}, info)
        if self.noise > 0:
            actions += self.rng.normal(0.0, self.noise, actions.shape)
        return np.clip(actions, -1.0, 1.0).astype(np.float32)

    def episodes_ended(self, cars) -> None:
        """Cars whose episode just ended (their next observation is a fresh start)."""
        self.fresh[np.asarray(cars)] = True


class TeacherDriver:
    """A batch driver for `Collector.collect(demo=...)`: a trained policy (a teacher: privileged or vision) drives
    every car with its deterministic actions plus Gaussian noise of std `noise`."""

    def __init__(self, policy, noise: float = 0.15, seed: int | None = None):
        self.policy = policy
        self.noise = float(noise)
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: dict[str, np.ndarray], infos: dict) -> np.ndarray:
        actions = self.policy.act(obs, deterministic=True).astype(np.float64)
        if self.noise > 0:
            actions += self.rng.normal(0.0, self.noise, actions.shape)
        return np.clip(actions, -1.0, 1.0).astype(np.float32)

    def episodes_ended(self, cars) -> None:
        """Nothing to reset: the policy reads only the observation."""
