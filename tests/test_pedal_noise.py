"""Extra AR(1) pedal noise on collected actions (AgentConfig.pedal_noise, `--pedal-noise`)."""
import os
import numpy as np
import pytest

from pixelracer.agent import AgentConfig
from pixelracer.env import EnvConfig, RacingVectorEnv
from pixelracer.train import TrainConfig
from pixelracer.train.collector import Collector

from helpers import ConstantPolicy

OVAL = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear")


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


def test_set_pedal_noise_stops_the_noise_from_the_next_step():
    env = RacingVectorEnv(4, EnvConfig(**OVAL, image=False, episode_seconds=100.0))
    cfg = AgentConfig.from_preset("compact", "privileged", pedal_noise=0.3, pedal_noise_rho=0.9)
    collector = Collector(env, ConstantPolicy(cfg), ("proprio", "course"), seed=3)
    assert np.abs(collector.collect(5).action[:, :, 1] - 0.2).max() > 0.05
    collector.set_pedal_noise(0.0)
    assert np.array_equal(collector.collect(5).action[:, :, 1], np.full((5, 4), 0.2, np.float32))
    with pytest.raises(ValueError, match="pedal noise std"):
        collector.set_pedal_noise(-1.0)


def test_pedal_noise_until_step_is_checked_and_scheduled():
    with pytest.raises(ValueError, match="needs --pedal-noise"):
        TrainConfig(**OVAL, agent="privileged", pedal_noise_until_step=10)
    with pytest.raises(ValueError, match=">= 0"):
        TrainConfig(**OVAL, agent="privileged", pedal_noise=0.2, pedal_noise_until_step=-1)
    cfg = TrainConfig(**OVAL, agent="privileged", pedal_noise=0.2, pedal_noise_until_step=10)
    assert [cfg.pedal_noise_at(s) for s in (0, 9, 10, 50)] == [None, None, (0.0, None), (0.0, None)]
    assert TrainConfig(**OVAL, agent="privileged", pedal_noise=0.2).pedal_noise_at(10**6) is None


def test_the_loop_stops_the_pedal_noise_at_the_given_gradient_step(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    from pixelracer.train.loop import train
    out = str(tmp_path / "run")
    train(TrainConfig(**OVAL, agent="privileged", epochs=1, warmup_steps=200, num_envs=2, batch_size=16,
                      grad_steps_per_epoch=12, utd=0.25, eval_laps=0, threads=1, replay_capacity=5_000,
                      progress=False, pedal_noise=0.2, pedal_noise_until_step=6, out=out))
    acc = EventAccumulator(os.path.join(out, "tb"))
    acc.Reload()
    (switch,) = acc.Scalars("collect/pedal_noise")
    assert switch.value == 0.0 and 6 <= switch.step < 12      # at the first chunk from step 6 (4 steps a chunk)


def test_pedal_noise_share_noises_only_the_first_cars():
    env = RacingVectorEnv(4, EnvConfig(**OVAL, image=False, episode_seconds=100.0))
    cfg = AgentConfig.from_preset("compact", "privileged", pedal_noise=0.3, pedal_noise_share=0.5)
    pedal = Collector(env, ConstantPolicy(cfg), ("proprio", "course"), seed=3).collect(20).action[:, :, 1]
    assert np.abs(pedal[:, :2] - 0.2).max() > 0.05                              # cars 0 and 1: noised
    assert np.array_equal(pedal[:, 2:], np.full((20, 2), 0.2, np.float32))     # cars 2 and 3: not
    with pytest.raises(ValueError, match="pedal_noise_share"):
        AgentConfig(pedal_noise_share=0.0)
    assert TrainConfig(**OVAL, agent="privileged", pedal_noise=0.2,
                       pedal_noise_share=0.25).agent_config().pedal_noise_share == 0.25


def test_set_pedal_noise_moves_the_noise_to_another_share_of_the_cars():
    env = RacingVectorEnv(4, EnvConfig(**OVAL, image=False, episode_seconds=100.0))
    cfg = AgentConfig.from_preset("compact", "privileged", pedal_noise=0.3, pedal_noise_rho=0.9)
    collector = Collector(env, ConstantPolicy(cfg), ("proprio", "course"), seed=3)
    assert np.abs(collector.collect(5).action[:, :, 1] - 0.2).min(axis=0).max() > 0.0    # every car noised
    collector.set_pedal_noise(0.3, 0.25)
    pedal = collector.collect(20).action[:, :, 1]
    assert np.abs(pedal[:, 0] - 0.2).max() > 0.05                                  # car 0 still noised
    assert np.array_equal(pedal[:, 1:], np.full((20, 3), 0.2, np.float32))         # the other three: not
    assert collector.pedal_noise_share == 0.25
    with pytest.raises(ValueError, match="share"):
        collector.set_pedal_noise(0.3, 0.0)


def test_late_pedal_noise_is_checked_and_scheduled():
    base = dict(**OVAL, agent="privileged", pedal_noise=0.2)
    with pytest.raises(ValueError, match="go together"):
        TrainConfig(**base, pedal_noise_late_from_step=10)
    with pytest.raises(ValueError, match="needs --pedal-noise"):
        TrainConfig(**OVAL, agent="privileged", pedal_noise_late_from_step=10, pedal_noise_late_share=0.5)
    with pytest.raises(ValueError, match=r"\(0, 1\]"):
        TrainConfig(**base, pedal_noise_late_from_step=10, pedal_noise_late_share=1.5)
    with pytest.raises(ValueError, match=">= --pedal-noise-until-step"):
        TrainConfig(**base, pedal_noise_until_step=20, pedal_noise_late_from_step=10, pedal_noise_late_share=0.5)
    with pytest.raises(ValueError, match="single-process"):
        TrainConfig(**base, pedal_noise_late_from_step=10, pedal_noise_late_share=0.5, workers=2)
    cfg = TrainConfig(**base, pedal_noise_until_step=10, pedal_noise_late_from_step=30, pedal_noise_late_share=0.25)
    assert [cfg.pedal_noise_at(s) for s in (0, 10, 29, 30, 10**6)] == [None, (0.0, None), (0.0, None),
                                                                      (0.2, 0.25), (0.2, 0.25)]


def test_the_loop_turns_the_pedal_noise_off_then_on_for_a_share_of_the_cars(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    from pixelracer.train.loop import train
    out = str(tmp_path / "run")
    train(TrainConfig(**OVAL, agent="privileged", epochs=1, warmup_steps=200, num_envs=4, batch_size=16,
                      grad_steps_per_epoch=24, utd=0.125, eval_laps=0, threads=1, replay_capacity=5_000,
                      progress=False, pedal_noise=0.2, pedal_noise_until_step=6, pedal_noise_late_from_step=14,
                      pedal_noise_late_share=0.5, out=out))
    acc = EventAccumulator(os.path.join(out, "tb"))
    acc.Reload()
    std = [(e.step, e.value) for e in acc.Scalars("collect/pedal_noise")]
    share = [e.value for e in acc.Scalars("collect/pedal_noise_share")]
    assert [v for _, v in std] == [0.0, pytest.approx(0.2)] and share == [0.0, 0.5]
    assert 6 <= std[0][0] < 14 <= std[1][0] < 24          # at the first chunk from each switch (4 steps a chunk)
