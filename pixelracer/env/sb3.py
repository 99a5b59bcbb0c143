"""Stable-Baselines3 on the batched world: `SB3VecEnv`, an SB3 `VecEnv` over one `RacingVectorEnv`.

    from stable_baselines3 import SAC
    import pixelracer
    venv = pixelracer.make_vec("monza", num_envs=16, api="sb3")
    model = SAC("MultiInputPolicy", venv, buffer_size=100_000).learn(10_000)

SB3 wants its own `VecEnv` (and `make_vec_env` would copy 16 single envs, 16 worlds and 16
renderers); this adapter keeps the N cars in one batched world and speaks SB3's API: `reset()`
returns only the observations (the reset infos are in `reset_infos`), `step` returns
(obs, rewards, dones, infos) with one info dict per car, and a car whose episode ended is reset
at once, its last observation in `infos[i]["terminal_observation"]` and
`infos[i]["TimeLimit.truncated"]` telling a time limit (150 s) from a termination, as SB3's
`DummyVecEnv` does. Observations are the env's dict (image uint8 HWC, proprio, course);
SB3's `MultiInputPolicy` takes them as they are (it transposes images itself).

Stable-Baselines3 is optional: importing this module without it raises an ImportError that says
what to install.
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

try:
    from stable_baselines3.common.vec_env import VecEnv
except ImportError as exc:  # SB3 is optional: pixelracer works without it
    raise ImportError("pixelracer.make_vec(..., api='sb3') needs Stable-Baselines3: "
                      "pip install 'stable-baselines3>=2.3'") from exc

from .config import EnvConfig
from .racing_env import RacingVectorEnv

INFO_BATCH_KEYS = ("final_obs", "_final_obs", "final_info", "_final_info")


class SB3VecEnv(VecEnv):
    """N cars of one task in one batched world, as a Stable-Baselines3 `VecEnv`.

    Args: `num_envs` cars and an `EnvConfig` (or its fields as keyword arguments), as for
    `RacingVectorEnv`; or `venv=` an existing `RacingVectorEnv` to wrap. `seed(k)` seeds car i
    with k + i at the next reset (so car i matches a `RacingEnv` reset with seed k + i);
    `set_options({...})` gives the next reset's start (the env's reset options), per car as a list.
    """

    def __init__(self, num_envs: int | None = None, config: EnvConfig | None = None,
                 venv: RacingVectorEnv | None = None, **kwargs: Any):
        if venv is None:
            if num_envs is None:
                raise ValueError("SB3VecEnv needs num_envs (cars) or venv= a RacingVectorEnv")
            venv = RacingVectorEnv(num_envs, config, **kwargs)
        elif num_envs is not None and int(num_envs) != venv.num_envs:
            raise ValueError(f"num_envs={num_envs} does not match the wrapped env's {venv.num_envs} cars")
        self.venv = venv
        self._actions: np.ndarray | None = None
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)

    # ---- the SB3 VecEnv API ----
    def reset(self) -> dict[str, np.ndarray]:
        """Reset every car (with the seeds and options set since the last reset); observations only."""
        core = self.venv.core
        for i in range(self.num_envs):
            if self._seeds[i] is not None:
                core.seed(i, self._seeds[i])
            core.reset_car(i, self._options[i] or None)
        self.reset_infos = [core.info(i) for i in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return core.observe()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, list[dict]]:
        """Step every car; ended cars are reset at once (see the module docstring)."""
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async(actions)")
        actions, self._actions = self._actions, None
        obs, reward, term, trunc, batched = self.venv.step(actions)
        infos = [self._car_info(batched, i) for i in range(self.num_envs)]
        dones = term | trunc
        for i in np.nonzero(dones)[0]:
            self.reset_infos[i] = infos[i]                  # the new episode's first info
            info = dict(batched["final_info"][i])
            info["terminal_observation"] = batched["final_obs"][i]
            info["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
            infos[i] = info
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices: Iterable[int] | int | None = None) -> list[Any]:
        """The batched env's attribute, once per car asked for (the cars share one env)."""
        value = getattr(self.venv, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Iterable[int] | int | None = None) -> None:
        """Set an attribute of the batched env; all cars share it, so `indices` must be all of them."""
        self._all_cars(indices, f"set_attr({attr_name!r})")
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices: Iterable[int] | int | None = None,
                   **method_kwargs) -> list[Any]:
        """Call a method of the batched env once (e.g. `set_pixel_mask`); its result for every car."""
        self._all_cars(indices, f"env_method({method_name!r})")
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result for _ in range(self.num_envs)]

    def env_is_wrapped(self, wrapper_class: type, indices: Iterable[int] | int | None = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        raise NotImplementedError("SB3VecEnv does not render; the ego images are in the observations ('image')")

    # ---- helpers ----
    def _all_cars(self, indices, what: str) -> None:
        asked = sorted(set(self._get_indices(indices)))
        if asked != list(range(self.num_envs)):
            raise ValueError(f"{what}: the {self.num_envs} cars share one batched world, so it applies to all "
                             f"of them (indices=None), not to cars {asked}")

    @staticmethod
    def _car_info(batched: dict, i: int) -> dict:
        """Car i's info dict from the vector env's per-key arrays."""
        out: dict[str, Any] = {}
        for key, value in batched.items():
            if key in INFO_BATCH_KEYS:
                continue
            if key == "reward_components":
                out[key] = {c: float(v[i]) for c, v in value.items()}
            else:
                item = value[i]
                out[key] = item.item() if isinstance(item, np.generic) else item
        return out
