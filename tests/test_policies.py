"""The policies shipped in policies/ load as they are and drive the env they were trained for."""
import pathlib

import numpy as np
import pytest

from pixelracer.train.checkpoint import env_config_from_checkpoint, policy_from_checkpoint

POLICIES = sorted((pathlib.Path(__file__).parent.parent / "policies").glob("*.pt"))


def test_policies_are_shipped():
    assert POLICIES, "policies/ holds no policy file"


@pytest.mark.parametrize("path", POLICIES, ids=[p.name for p in POLICIES])
def test_shipped_policy_loads_and_acts(path):
    from pixelracer.env import RacingEnv
    policy, ck = policy_from_checkpoint(str(path))
    assert set(ck["learner"]) <= {"actor", "avg_actor"}            # policy-only: no critics or optimisers
    assert path.stat().st_size < 5e6
    env_cfg = env_config_from_checkpoint(ck)
    env = RacingEnv(env_cfg)
    obs, _ = env.reset(seed=0, options={"s": 100.0, "offset": 0.0, "speed": 30.0})
    action = policy.driver(deterministic=True)(obs)
    assert action.shape == (2,) and np.all(np.abs(action) <= 1.0)
    env.step(action)
