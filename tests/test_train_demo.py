"""The demonstration warm-up (`--warmup-driver builtin`): the built-in AI drives, with noise."""
import numpy as np
import pytest

from pixelracer.env import EnvConfig, RacingVectorEnv
from pixelracer.train import TrainConfig
from pixelracer.train.collector import Collector
from pixelracer.train.demo import DemoDriver

OVAL = EnvConfig(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear",
                 image=False)


def _progress_per_step(chunk) -> float:
    return float(chunk.reward.mean())


def test_demo_warmup_drives_where_random_actions_stand():
    keys = ("proprio", "course")
    demo_env, rand_env = RacingVectorEnv(6, OVAL), RacingVectorEnv(6, OVAL)
    demo = DemoDriver(demo_env, noise=0.15, seed=0)
    with_demo = Collector(demo_env, None, keys, seed=0).collect(200, demo=demo)
    random = Collector(rand_env, None, keys, seed=0).collect(200, random_actions=True)
    assert with_demo.action.shape == (200, 6, 2) and np.all(np.abs(with_demo.action) <= 1.0)
    assert np.mean(demo_env.core.world.speed) > 10.0          # the cars are driving after 20 s
    assert np.mean(rand_env.core.world.speed) < 5.0           # random actions leave them standing
    assert _progress_per_step(with_demo) > _progress_per_step(random) + 1.0


def test_demo_driver_restarts_after_an_autoreset():
    env = RacingVectorEnv(2, OVAL.replace(episode_seconds=2.0))
    demo = DemoDriver(env, noise=0.0, seed=0)
    chunk = Collector(env, None, ("proprio", "course"), seed=0).collect(45, demo=demo)
    assert chunk.truncated.sum() == 4                          # two episodes of 20 steps per car
    assert not demo.fresh.any()                                # re-located on the line after each reset


def test_builtin_warmup_is_single_process_only():
    with pytest.raises(ValueError, match="single-process"):
        TrainConfig(warmup_driver="builtin", workers=2)
    with pytest.raises(ValueError, match="warm-up driver"):
        TrainConfig(warmup_driver="expert")
