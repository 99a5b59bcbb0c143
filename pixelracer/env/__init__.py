"""The environment layer: the paper's task as Gymnasium environments.

    import gymnasium as gym
    import pixelracer                       # registers the ids below
    env = gym.make("pixelracer/Monza-v0")   # also Tokyo-v0, Spa-v0, and Race-v0(track=, car=, tyre=, condition=)
    vec = pixelracer.make_vec("spa", num_envs=16)
"""
from __future__ import annotations

from .config import EnvConfig
from .racing_env import RacingEnv, RacingVectorEnv, observation_space
from .reward import RewardConfig

ENV_IDS = {"pixelracer/Monza-v0": "monza", "pixelracer/Tokyo-v0": "tokyo", "pixelracer/Spa-v0": "spa"}


def register_envs() -> None:
    """Register the Gymnasium ids (idempotent). Truncation is the env's own (150 s = 1,500 steps)."""
    from gymnasium.envs.registration import register, registry
    for env_id, scenario in ENV_IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point="pixelracer.env.racing_env:RacingEnv", kwargs={"scenario": scenario})
    if "pixelracer/Race-v0" not in registry:
        register(id="pixelracer/Race-v0", entry_point="pixelracer.env.racing_env:RacingEnv", kwargs={"scenario": None})


def make_vec(scenario: str | None = "monza", num_envs: int = 16, **kwargs) -> RacingVectorEnv:
    """A vector env of `num_envs` cars of one task in one batched world (kwargs: EnvConfig fields)."""
    return RacingVectorEnv(num_envs, EnvConfig(scenario=scenario, **kwargs))


__all__ = ["EnvConfig", "RacingEnv", "RacingVectorEnv", "RewardConfig", "make_vec", "observation_space", "register_envs"]
