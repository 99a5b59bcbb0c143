"""Gymnasium environments: `RacingEnv` (one car) and `RacingVectorEnv` (N cars in one batched world).

Observation: Dict(image (H, W, 3|1) uint8, proprio (17,) float32, course (531,) float32);
action: Box(-1, 1, (2,)) = (delta steering in units of 3 degrees, throttle if > 0 / brake if < 0).
See docs/env.md for every detail.
"""
from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .config import EnvConfig
from .core import RaceCore, as_actions
from .observation import COURSE_POINTS, proprio_names


def observation_space(cfg: EnvConfig) -> spaces.Dict:
    """The Dict space of one car's observation under `cfg`."""
    parts: dict[str, spaces.Space] = {}
    if cfg.image:
        ch = 1 if cfg.grayscale else 3
        parts["image"] = spaces.Box(0, 255, (cfg.image_size, cfg.image_size, ch), np.uint8)
    n_proprio = len(proprio_names(cfg.include_velocity, cfg.include_acceleration))
    parts["proprio"] = spaces.Box(-np.inf, np.inf, (n_proprio,), np.float32)
    parts["course"] = spaces.Box(-np.inf, np.inf, (3 * COURSE_POINTS * 3,), np.float32)
    return spaces.Dict(parts)


ACTION_SPACE = spaces.Box(-1.0, 1.0, (2,), np.float32)


def _config(config: EnvConfig | None, kwargs: dict) -> EnvConfig:
    if config is not None and kwargs:
        return config.replace(**kwargs)
    return config or EnvConfig(**kwargs)


class RacingEnv(gym.Env):
    """One car racing a time trial (the paper's task).

    Args: an `EnvConfig`, or its fields as keyword arguments (e.g. `scenario="spa"`,
    `image_size=32`, `timing="realtime"`).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, config: EnvConfig | None = None, render_mode: str | None = None, **kwargs: Any):
        self.cfg = _config(config, kwargs)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.core = RaceCore(self.cfg, 1)
        self.observation_space = observation_space(self.cfg)
        self.action_space = ACTION_SPACE
        self.proprio_names = proprio_names(self.cfg.include_velocity, self.cfg.include_acceleration)
        self._obs: dict | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self.core.seed(0, seed)
        self.core.reset_car(0, options)
        self._obs = self._first(self.core.observe())
        return self._obs, self.core.info(0)

    def step(self, action):
        """One 10 Hz step; `action` is a float array of shape (2,) in [-1, 1] (delta steering,
        throttle/brake); anything else is a ValueError saying so."""
        a = as_actions(action, (2,))
        reward, comps, term, trunc = self.core.step(a[None, :])
        self._obs = self._first(self.core.observe())
        return self._obs, float(reward[0]), bool(term[0]), bool(trunc[0]), self.core.info(0, comps)

    def render(self):
        """The ego view at 256 x 256 (rgb_array)."""
        if self.render_mode != "rgb_array":
            return None
        from ..render import Renderer
        if not hasattr(self, "_video_renderer"):
            self._video_renderer = Renderer(self.core.track, condition=self.core.names["condition"], size=256,
                                            mirror=self.cfg.mirror)
        return self._video_renderer.render(*self.core.world.pose())[0]

    def set_pixel_mask(self, mask: np.ndarray | None) -> None:
        """Black out these pixels (bool (H, W)) from the next observation on; None removes it."""
        self.core.set_pixel_mask(mask)

    def set_line_starts(self, starts) -> None:
        """The line (`LineStarts`) that `line_start_share` of the random resets start on; None: none."""
        self.core.set_line_starts(starts)

    def set_reward(self, reward) -> None:
        """Use these reward weights (a `RewardConfig`) from the next step on; `cfg` shows them."""
        self.core.set_reward(reward)
        self.cfg = self.core.cfg

    @staticmethod
    def _first(batch: dict) -> dict:
        return {k: v[0] for k, v in batch.items()}


class RacingVectorEnv(VectorEnv):
    """N cars of one task advanced together in one batched world (not N Python envs).

    Autoreset is Gymnasium's SAME_STEP mode: when car i's episode ends, the step returns its new
    first observation and its reset info, and `infos["final_obs"]` / `infos["final_info"]` hold the
    last ones (with `infos["_final_obs"]` marking which cars ended). Seeding with `seed` seeds car i with seed + i,
    so car i matches a `RacingEnv` reset with seed + i.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, num_envs: int, config: EnvConfig | None = None, **kwargs: Any):
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        self.cfg = _config(config, kwargs)
        self.num_envs = int(num_envs)
        self.core = RaceCore(self.cfg, self.num_envs)
        self.single_observation_space = observation_space(self.cfg)
        self.single_action_space = ACTION_SPACE
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.proprio_names = proprio_names(self.cfg.include_velocity, self.cfg.include_acceleration)

    def reset(self, *, seed: int | list[int] | None = None, options: dict | list[dict | None] | None = None):
        """Reset every car. options: one dict of `RacingEnv.reset` options for every car, or a list of
        `num_envs` (dict or None: the random start), one a car (the batched evaluation's starts)."""
        seeds = self._seeds(seed)
        per_car = self._options(options)
        for i in range(self.num_envs):
            if seeds is not None:
                self.core.seed(i, seeds[i])
            self.core.reset_car(i, per_car[i])
        return self.core.observe(), self._batch_infos([self.core.info(i) for i in range(self.num_envs)])

    def _options(self, options) -> list[dict | None]:
        if options is None or isinstance(options, dict):
            return [options] * self.num_envs
        options = list(options)
        if len(options) != self.num_envs or not all(o is None or isinstance(o, dict) for o in options):
            raise ValueError(f"options: expected a dict or a list of {self.num_envs} dicts (or None), one a car")
        return options

    def _seeds(self, seed):
        if seed is None:
            return None
        if isinstance(seed, int):
            return [seed + i for i in range(self.num_envs)]
        if len(seed) != self.num_envs:
            raise ValueError(f"seed: expected an int or {self.num_envs} seeds, got {len(seed)}")
        return list(seed)

    def step(self, actions):
        reward, comps, term, trunc = self.core.step(actions)
        obs = self.core.observe()
        infos_list = [self.core.info(i, comps) for i in range(self.num_envs)]
        done = term | trunc
        if not done.any():
            return obs, reward.astype(np.float64), term, trunc, self._batch_infos(infos_list)
        final_obs = {k: v.copy() for k, v in obs.items()}
        final_infos = list(infos_list)
        ended = np.nonzero(done)[0]
        for i in ended:
            self.core.reset_car(int(i))
            # the reset info, with the components of the reward this step returns (the final step's)
            infos_list[i] = {**self.core.info(int(i)), "reward_components": final_infos[i]["reward_components"]}
        fresh = self.core.observe()
        for k in obs:
            obs[k][ended] = fresh[k][ended]
        infos = self._batch_infos(infos_list)
        infos["final_obs"] = np.array([{k: final_obs[k][i] for k in final_obs} if done[i] else None
                                       for i in range(self.num_envs)], dtype=object)
        infos["_final_obs"] = done.copy()
        infos["final_info"] = np.array([final_infos[i] if done[i] else None for i in range(self.num_envs)],
                                       dtype=object)
        infos["_final_info"] = done.copy()
        return obs, reward.astype(np.float64), term, trunc, infos

    def set_pixel_mask(self, mask: np.ndarray | None) -> None:
        self.core.set_pixel_mask(mask)

    def set_line_starts(self, starts) -> None:
        """The line (`LineStarts`) that `line_start_share` of the random resets start on; None: none."""
        self.core.set_line_starts(starts)

    def set_reward(self, reward) -> None:
        """Use these reward weights (a `RewardConfig`) from the next step on; `cfg` shows them."""
        self.core.set_reward(reward)
        self.cfg = self.core.cfg

    @staticmethod
    def _batch_infos(infos: list[dict]) -> dict:
        """Per-key arrays (numbers as numeric arrays, lists as object arrays)."""
        out: dict[str, Any] = {}
        for key in infos[0]:
            vals = [d[key] for d in infos]
            if key == "reward_components":
                out[key] = {c: np.array([v[c] for v in vals]) for c in vals[0]}
            elif all(isinstance(v, (int, float, bool, np.number)) for v in vals):
                out[key] = np.array(vals)
            else:
                out[key] = np.array(vals + [None], dtype=object)[:-1]
        return out
