"""Stable-Baselines3 on the batched world (issue 17, part 4): `pixelracer.make_vec(..., api="sb3")`.

The adapter's SB3 API (shapes, one info dict per car, autoreset with terminal_observation and
TimeLimit.truncated, seeds and options), the error without SB3, and SB3's SAC training a few hundred
steps on 4 batched cars.
"""
from __future__ import annotations

import sys

import numpy as np
import pytest

import pixelracer
from pixelracer.env import RacingEnv

sb3 = pytest.importorskip("stable_baselines3")
from stable_baselines3.common.vec_env import VecEnv  # noqa: E402

FAST = dict(track="oval", image=False)   # the privileged observations only: no renderer


def _venv(num_envs: int = 4, **kwargs):
    return pixelracer.make_vec("monza", num_envs=num_envs, api="sb3", **{**FAST, **kwargs})


def test_the_adapter_is_an_sb3_vec_env_with_single_car_spaces():
    venv = _venv()
    assert isinstance(venv, VecEnv) and venv.num_envs == 4
    assert set(venv.observation_space.spaces) == {"proprio", "course"}
    assert venv.observation_space["proprio"].shape == (17,) and venv.action_space.shape == (2,)
    assert venv.get_attr("cfg") == [venv.venv.cfg] * 4 and venv.env_is_wrapped(object) == [False] * 4
    with pytest.raises(ValueError, match="share one batched world"):
        venv.env_method("set_pixel_mask", None, indices=[0])


def test_step_shapes_and_autoreset_the_sb3_way():
    venv = _venv(episode_seconds=0.5)                    # 5 steps, then a time limit
    obs = venv.reset()
    assert obs["proprio"].shape == (4, 17) and obs["course"].shape == (4, 531)
    assert len(venv.reset_infos) == 4 and all(i["step"] == 0 for i in venv.reset_infos)
    action = np.tile(np.array([0.0, 0.5], dtype=np.float32), (4, 1))
    for _ in range(4):
        obs, rewards, dones, infos = venv.step(action)
        assert rewards.shape == (4,) and rewards.dtype == np.float32 and dones.shape == (4,) and dones.dtype == bool
        assert not dones.any() and len(infos) == 4 and all("terminal_observation" not in i for i in infos)
        assert all(i["step"] > 0 and "speed" in i and set(i["reward_components"]) for i in infos)
    obs, rewards, dones, infos = venv.step(action)
    assert dones.all()
    for i, info in enumerate(infos):
        assert info["TimeLimit.truncated"] is True and info["step"] == 5     # the last step's info
        last = info["terminal_observation"]
        assert last["proprio"].shape == (17,) and last["course"].shape == (531,)
        assert not np.array_equal(last["proprio"], obs["proprio"][i])      # obs is the new episode's first
        assert venv.reset_infos[i]["step"] == 0


def test_a_termination_is_not_a_time_limit():
    venv = _venv(num_envs=2, early_termination=True, stuck_seconds=0.3)
    venv.set_options({"s": 100.0, "speed": 0.0})
    venv.reset()
    assert all(i["s"] == pytest.approx(100.0, abs=0.5) for i in venv.reset_infos)
    brake = np.tile(np.array([0.0, -1.0], dtype=np.float32), (2, 1))
    for _ in range(2):
        assert not venv.step(brake)[2].any()
    _, _, dones, infos = venv.step(brake)                 # stuck for 0.3 s: terminated
    assert dones.all() and all(i["TimeLimit.truncated"] is False for i in infos)


def test_seeds_give_the_single_env_start():
    venv = _venv(num_envs=3)
    venv.seed(7)
    first = venv.reset()
    venv.seed(7)
    assert np.array_equal(venv.reset()["proprio"], first["proprio"])
    single = RacingEnv(scenario="monza", **FAST)
    obs, _ = single.reset(seed=7 + 2)
    assert np.array_equal(obs["course"], first["course"][2])


def test_a_bad_api_and_a_missing_sb3_are_clear_errors(monkeypatch):
    with pytest.raises(ValueError, match="api must be one of gymnasium, sb3, got 'rllib'"):
        pixelracer.make_vec("monza", num_envs=2, api="rllib", **FAST)
    monkeypatch.delitem(sys.modules, "pixelracer.env.sb3", raising=False)
    monkeypatch.setitem(sys.modules, "stable_baselines3.common.vec_env", None)   # as if not installed
    with pytest.raises(ImportError, match=r"needs Stable-Baselines3: pip install 'stable-baselines3>=2\.3'"):
        _venv(num_envs=2)


@pytest.fixture
def one_torch_thread():
    """Small networks on a shared machine: one thread is ~100x faster than contended ones."""
    import torch
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def test_sb3_sac_trains_a_few_hundred_steps_on_4_batched_cars(one_torch_thread):
    from stable_baselines3 import SAC
    venv = _venv(num_envs=4, episode_seconds=2.0)        # 20-step episodes: 5 each in 100 steps
    model = SAC("MultiInputPolicy", venv, buffer_size=1000, learning_starts=100, batch_size=64,
                policy_kwargs=dict(net_arch=[64, 64]), seed=0, device="cpu")
    before = [p.detach().clone() for p in model.actor.parameters()]
    model.learn(total_timesteps=400)                     # 100 steps of the 4 cars
    rb = model.replay_buffer
    assert model.num_timesteps == 400 and rb.pos == 100 and model._n_updates > 0
    assert any(not np.array_equal(a.numpy(), b.detach().numpy()) for a, b in zip(before, model.actor.parameters()))
    # every car's episodes ended on the time limit: stored as done and as a timeout (not a termination)
    assert rb.dones[:100].sum() == 20 and rb.timeouts[:100].sum() == 20
    rows, cars = np.nonzero(rb.dones[:99])
    assert len(rows) > 0
    for t, i in zip(rows, cars):                         # the stored next obs is the terminal one, not the reset
        assert not np.array_equal(rb.next_observations["proprio"][t, i], rb.observations["proprio"][t + 1, i])
    action, _ = model.predict(venv.reset(), deterministic=True)
    assert action.shape == (4, 2) and np.all(np.abs(action) <= 1.0)
