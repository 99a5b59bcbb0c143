"""The environment layer: the paper's task as Gymnasium environments.

    import gymnasium as gym
    import pixelracer                       # registers the ids below
    env = gym.make("pixelracer/Monza-v0")   # also Tokyo-v0, Spa-v0, and Race-v0(track=, car=, tyre=, condition=)
    vec = pixelracer.make_vec("spa", num_envs=16)
    venv = pixelracer.make_vec("spa", num_envs=16, api="sb3")   # a Stable-Baselines3 VecEnv
"""
from __future__ import annotations

from .config import EnvConfig
from .core import LineStarts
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


VEC_APIS = ("gymnasium", "sb3")


def make_vec(scenario: str | None = "monza", num_envs: int = 16, api: str = "gymnasium", **kwargs):
    """A vector env of `num_envs` cars of one task in one batched world (kwargs: EnvConfig fields).

    api: "gymnasium" (a `RacingVectorEnv`, Gymnasium's VectorEnv) or "sb3" (a
    `pixelracer.env.sb3.SB3VecEnv`, a Stable-Baselines3 VecEnv over the same batched world; needs
    `pip install stable-baselines3`).
    """
    if api not in VEC_APIS:
        raise ValueError(f"api must be one of {', '.join(VEC_APIS)}, got {api!r}")
    venv = RacingVectorEnv(num_envs, EnvConfig(scenario=scenario, **kwargs))
    if api == "sb3":
        from .sb3 import SB3VecEnv  # SB3 is imported only here: the package works without it
        return SB3VecEnv(venv=venv)
    return venv


__all__ = ["EnvConfig", "LineStarts", "RacingEnv", "RacingVectorEnv", "RewardConfig", "make_vec", "observation_space", "register_envs"]
