"""Learning smoke test: a short privileged run on the oval beats a random policy clearly (CPU, < 3 min)."""
import time

import numpy as np
import pytest

from pixelracer.train import TrainConfig, fixed_horizon_return, policy_from_checkpoint, train

OVAL = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear")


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
    rng = np.random.default_rng(0)
    random = fixed_horizon_return(env_cfg, lambda o: rng.uniform(-1, 1, 2).astype(np.float32), 300, starts)
    pol, _ = policy_from_checkpoint(summary["checkpoint"])
    trained = fixed_horizon_return(env_cfg, pol.driver(deterministic=True), 300, starts)
    print(f"\nrandom {random['return']:.1f} ({random['progress_m']:.0f} m); trained {trained['return']:.1f} "
          f"({trained['progress_m']:.0f} m); {time.perf_counter() - t0:.0f} s")
    # a random policy pays the steering-change and steering-history penalties every step (about -450
    # over 30 s) and barely moves; the trained policy must do clearly better
    assert trained["return"] > random["return"] + 200.0
