"""Throttle probes on collected actions (AgentConfig.throttle_probe_*, `--throttle-probe-rate`)."""
import numpy as np
import pytest

from pixelracer.agent import AgentConfig
from pixelracer.env import EnvConfig, RacingVectorEnv
from pixelracer.train import TrainConfig
from pixelracer.train.collector import Collector

from helpers import ConstantPolicy

OVAL = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear")


def _collect(steps: int = 200, seed: int = 0, **probe) -> tuple[np.ndarray, Collector]:
    chunk, collector = _chunk(steps, seed, **probe)
    return chunk.action, collector


def _chunk(steps: int = 200, seed: int = 0, **probe):
    env = RacingVectorEnv(8, EnvConfig(**OVAL, image=False, episode_seconds=100.0))
    cfg = AgentConfig.from_preset("compact", "privileged", **probe)
    collector = Collector(env, ConstantPolicy(cfg, (0.1, 0.2)), ("proprio", "course"), seed=seed)
    return collector.collect(steps), collector


def _runs(mask: np.ndarray) -> list[int]:
    """Lengths of the runs of True in a 1-D mask."""
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(np.nonzero(edges == -1)[0] - np.nonzero(edges == 1)[0])


def test_probes_hold_full_throttle_on_the_probe_cars_only_and_leave_steering_alone():
    act, collector = _collect(throttle_probe_rate=0.05, throttle_probe_steps=12, throttle_probe_share=0.5)
    pedal, steer = act[..., 1], act[..., 0]
    assert np.all(steer == np.float32(0.1))
    assert np.all(pedal[:, :4] == np.float32(0.2))                 # the first half never probes
    probing = pedal[:, 4:] == 1.0
    assert np.all((pedal[:, 4:] == 1.0) | (pedal[:, 4:] == np.float32(0.2)))
    runs = [r for car in range(4) for r in _runs(probing[:, car])]
    assert runs and max(runs) <= 12 + 12                         # a probe may start the step after one ends
    # with rate r and mean length L = 6.5, the share probing is about rL / (1 + rL) = 0.245
    assert 0.12 < probing.mean() < 0.40
    assert collector.probe_steps_taken == int(probing.sum())


def test_no_probes_by_default_and_the_stream_is_reproducible():
    plain, _ = _collect(steps=50)
    assert np.all(plain[..., 1] == np.float32(0.2))
    a, _ = _collect(steps=80, seed=3, throttle_probe_rate=0.05)
    b, _ = _collect(steps=80, seed=3, throttle_probe_rate=0.05)
    c, _ = _collect(steps=80, seed=4, throttle_probe_rate=0.05)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_probe_options_are_checked_and_reach_the_agent():
    with pytest.raises(ValueError, match="throttle_probe_rate"):
        AgentConfig(throttle_probe_rate=1.5)
    with pytest.raises(ValueError, match="throttle_probe_steps"):
        AgentConfig(throttle_probe_steps=0)
    with pytest.raises(ValueError, match="throttle_probe_share"):
        AgentConfig(throttle_probe_share=0.0)
    cfg = TrainConfig(**OVAL, agent="privileged", throttle_probe_rate=0.02, throttle_probe_steps=20,
                      throttle_probe_share=0.25).agent_config()
    assert (cfg.throttle_probe_rate, cfg.throttle_probe_steps, cfg.throttle_probe_share) == (0.02, 20, 0.25)
    assert TrainConfig(**OVAL, agent="privileged").agent_config().throttle_probe_rate == 0.0


def test_probe_actions_are_marked_off_policy_for_the_replay():
    chunk, _ = _chunk(steps=120, throttle_probe_rate=0.05, throttle_probe_share=0.5)
    assert chunk.off_policy is not None and chunk.off_policy.shape == chunk.reward.shape
    assert np.array_equal(chunk.off_policy, chunk.action[..., 1] == 1.0) and chunk.off_policy.any()
    plain, _ = _chunk(steps=20)
    assert plain.off_policy is None          # no probes: every action is the policy's
