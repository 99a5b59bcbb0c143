"""Extra AR(1) steering noise on collected actions (AgentConfig.steer_noise, `--steer-noise`)."""
import numpy as np
import pytest

from pixelracer.agent import AgentConfig
from pixelracer.env import EnvConfig, RacingVectorEnv
from pixelracer.train import TrainConfig
from pixelracer.train.collector import Collector
from pixelracer.train.recipe import stage_configs

from helpers import ConstantPolicy

OVAL = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear")


def _collect(steps: int = 150, seed: int = 0, cars: int = 8, **noise) -> np.ndarray:
    env = RacingVectorEnv(cars, EnvConfig(**OVAL, image=False, episode_seconds=100.0))
    cfg = AgentConfig.from_preset("compact", "privileged", **noise)
    return Collector(env, ConstantPolicy(cfg), ("proprio", "course"), seed=seed).collect(steps).action


def test_steer_noise_is_ar1_with_the_given_std_and_correlation_and_leaves_the_pedal_alone():
    a = _collect(steer_noise=0.05, steer_noise_rho=0.9)
    assert np.all(a[..., 1] == pytest.approx(0.2))               # the pedal as the policy gave it
    dev = a[..., 0]                                               # the constant policy steers 0
    assert dev.std() == pytest.approx(0.05, rel=0.2)
    lag1 = np.corrcoef(dev[1:].ravel(), dev[:-1].ravel())[0, 1]
    assert lag1 == pytest.approx(0.9, abs=0.05)
    assert np.array_equal(a, _collect(steer_noise=0.05, steer_noise_rho=0.9))   # seeded: the same noise again
    assert np.all(_collect()[..., 0] == 0.0)                      # off by default
    clipped = _collect(steer_noise=3.0)[..., 0]
    assert clipped.min() >= -1.0 and clipped.max() <= 1.0 and (np.abs(clipped) == 1.0).any()


def test_steer_noise_share_noises_only_the_last_cars_and_leaves_the_pedal_noise_stream_alone():
    steer = _collect(steps=20, cars=4, seed=3, steer_noise=0.1, steer_noise_share=0.5)[:, :, 0]
    assert np.all(steer[:, :2] == 0.0)                           # cars 0 and 1: not noised
    assert np.abs(steer[:, 2:]).max() > 0.01                     # cars 2 and 3: noised
    pedal_only = _collect(steps=20, cars=4, seed=3, pedal_noise=0.1)
    both = _collect(steps=20, cars=4, seed=3, pedal_noise=0.1, steer_noise=0.1)
    assert np.array_equal(pedal_only[..., 1], both[..., 1])      # its own random stream


def test_steer_noise_options_are_checked_and_reach_the_agent():
    for bad, match in ((dict(steer_noise=-0.1), "steer_noise must"), (dict(steer_noise=float("nan")), "steer_noise must"),
                       (dict(steer_noise_rho=1.0), "steer_noise_rho"), (dict(steer_noise_share=0.0), "steer_noise_share")):
        with pytest.raises(ValueError, match=match):
            AgentConfig(**bad)
    cfg = TrainConfig(**OVAL, agent="privileged", steer_noise=0.03, steer_noise_rho=0.8,
                      steer_noise_share=0.5).agent_config()
    assert (cfg.steer_noise, cfg.steer_noise_rho, cfg.steer_noise_share) == (0.03, 0.8, 0.5)
    assert TrainConfig(**OVAL, agent="privileged").agent_config().steer_noise == 0.0


def test_a_two_stage_run_gives_the_steer_noise_to_the_student_only(tmp_path):
    given = dict(**OVAL, recipe="teacher-student-v2", agent="vision", steer_noise=0.03, out=str(tmp_path / "ts"))
    teacher, student = stage_configs(given)
    assert teacher.agent_config().steer_noise == 0.0
    assert student.agent_config().steer_noise == 0.03
