"""Extra AR(1) pedal noise on collected actions (AgentConfig.pedal_noise, `--pedal-noise`)."""
import numpy as np
import pytest

from pixelracer.agent import AgentConfig
from pixelracer.env import EnvConfig, RacingVectorEnv
from pixelracer.train import TrainConfig
from pixelracer.train.collector import Collector

OVAL = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear")


class ConstantPolicy:
    """Acts (0, 0.2) everywhere; carries an agent config like `pixelracer.agent.Policy`."""

    def __init__(self, cfg: AgentConfig):
        self.cfg = cfg

    def act(self, obs, deterministic=False, noise=None):
        return np.tile(np.array([0.0, 0.2], np.float32), (len(obs["proprio"]), 1))


def _collect(pedal_noise: float, rho: float = 0.9, steps: int = 150, seed: int = 0) -> np.ndarray:
    env = RacingVectorEnv(8, EnvConfig(**OVAL, image=False, episode_seconds=100.0))
    cfg = AgentConfig.from_preset("compact", "privileged", pedal_noise=pedal_noise, pedal_noise_rho=rho)
    return Collector(env, ConstantPolicy(cfg), ("proprio", "course"), seed=seed).collect(steps).action


def test_pedal_noise_is_ar1_with_the_given_std_and_correlation_and_leaves_steering_alone():
    a = _collect(0.1)
    assert np.all(a[..., 0] == 0.0)                               # steering as the policy gave it
    dev = a[..., 1] - 0.2                                         # (T, E); clipping never reached at 0.2 +- 0.4
    assert dev.std() == pytest.approx(0.1, rel=0.2)
    lag1 = np.corrcoef(dev[1:].ravel(), dev[:-1].ravel())[0, 1]
    assert lag1 == pytest.approx(0.9, abs=0.05)
    assert np.array_equal(a, _collect(0.1))                       # seeded: the same noise again
    assert np.all(_collect(0.0)[..., 1] == pytest.approx(0.2))    # off by default
    clipped = _collect(3.0)[..., 1]
    assert clipped.min() >= -1.0 and clipped.max() <= 1.0 and (np.abs(clipped) == 1.0).any()


def test_pedal_noise_options_are_checked():
    with pytest.raises(ValueError, match="pedal_noise must"):
        AgentConfig(pedal_noise=-0.1)
    with pytest.raises(ValueError, match="pedal_noise_rho"):
        AgentConfig(pedal_noise_rho=1.0)
    cfg = TrainConfig(**OVAL, agent="privileged", pedal_noise=0.2, pedal_noise_rho=0.8).agent_config()
    assert (cfg.pedal_noise, cfg.pedal_noise_rho) == (0.2, 0.8)
    assert TrainConfig(**OVAL, agent="privileged").agent_config().pedal_noise == 0.0
