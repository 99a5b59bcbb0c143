"""Learning smoke tests on the oval (CPU, < 3 min each).

1. From the paper's uniform warm-up the privileged agent's return beats a random policy's clearly
   (in 1,000 gradient steps it learns to stop paying the steering penalties; it does not drive yet,
   benchmarks/short_run/README.md).
2. From the demonstration warm-up (the built-in AI with noise 0.3, 10,000 steps) it learns to drive
   in 3,000 gradient steps: rolling from 20 m/s, it covers many times a random policy's distance in
   30 s (seeds 0-2 measured 690, 543 and 687 m against 35 m; the current actor is tested, the
   averaged one still carries the first, non-driving epochs).
"""
import time

from pathlib import Path

import numpy as np
import pytest

from pixelracer.train import TrainConfig, fixed_horizon_return, policy_from_checkpoint, train

# the learning tests' task: the 4C and sport medium as they were before their GT7 calibration
# (tests/data/quick_shift_4c.yaml says why)
DATA = Path(__file__).parent / "data"
OVAL = dict(scenario=None, track="oval", car=str(DATA / "quick_shift_4c.yaml"),
            tyre=str(DATA / "road_sport_medium.yaml"), condition="day_clear")


def _random_driver(seed: int = 0):
    rng = np.random.default_rng(seed)
    return lambda o: rng.uniform(-1, 1, 2).astype(np.float32)


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_privileged_agent_learns_on_the_oval(tmp_path):
    t0 = time.perf_counter()
    cfg = TrainConfig(**OVAL, agent="privileged", preset="compact", num_envs=16, chunk_steps=8, warmup_steps=2000,
                      utd=0.25, batch_size=128, grad_steps_per_epoch=500, epochs=2, eval_laps=0, threads=1,
                      replay_capacity=50_000, progress=False, seed=0, out=str(tmp_path / "run"))
    summary = train(cfg)
    assert summary["grad_steps"] == 1000
    env_cfg = cfg.env_config()
    starts = (0.0, 300.0)
    random = fixed_horizon_return(env_cfg, _random_driver(), 300, starts)
    pol, _ = policy_from_checkpoint(summary["checkpoint"], weights="current")
    trained = fixed_horizon_return(env_cfg, pol.driver(deterministic=True), 300, starts)
    print(f"\nrandom {random['return']:.1f} ({random['progress_m']:.0f} m); trained {trained['return']:.1f} "
          f"({trained['progress_m']:.0f} m); {time.perf_counter() - t0:.0f} s")
    # a random policy pays the steering-change and steering-history penalties every step (about -450
    # over 30 s) and barely moves; the trained policy must do clearly better
    assert trained["return"] > random["return"] + 200.0


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_privileged_agent_learns_to_drive_from_the_demonstration_warmup(tmp_path):
    t0 = time.perf_counter()
    cfg = TrainConfig(**OVAL, agent="privileged", preset="compact", num_envs=32, chunk_steps=8, warmup_steps=10_000,
                      warmup_driver="builtin", warmup_noise=0.3, utd=0.1, batch_size=128, grad_steps_per_epoch=1000,
                      epochs=3, eval_laps=0, threads=1, replay_capacity=100_000, progress=False, seed=0,
                      out=str(tmp_path / "run"))
    summary = train(cfg)
    assert summary["grad_steps"] == 3000
    env_cfg = cfg.env_config()
    starts = (0.0, 300.0)
    random = fixed_horizon_return(env_cfg, _random_driver(), 300, starts, speed=20.0)
    pol, _ = policy_from_checkpoint(summary["checkpoint"], weights="current")
    trained = fixed_horizon_return(env_cfg, pol.driver(deterministic=True), 300, starts, speed=20.0)
    print(f"\nfrom 20 m/s, 30 s: random {random['return']:.1f} ({random['progress_m']:.0f} m); trained "
          f"{trained['return']:.1f} ({trained['progress_m']:.0f} m); {time.perf_counter() - t0:.0f} s")
    # random actions spin the car within seconds (about 35 m); the trained policy keeps driving
    assert random["progress_m"] < 80.0
    assert trained["progress_m"] > random["progress_m"] + 200.0
