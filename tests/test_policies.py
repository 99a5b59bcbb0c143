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


TEACHERS = sorted((pathlib.Path(__file__).parent.parent / "policies" / "teachers").glob("*.pt"))


@pytest.mark.parametrize("path", TEACHERS, ids=[p.name for p in TEACHERS])
def test_shipped_teacher_file_is_accepted_as_a_teacher(path):
    """A teacher file holds the actor and the critics (no optimisers) and passes the teacher's checks
    against an env of its own task, so `train --teacher FILE` starts a student from it."""
    from pixelracer.env import RacingEnv
    from pixelracer.train.loop import load_teacher
    _, ck = policy_from_checkpoint(str(path))
    assert set(ck["learner"]) == {"actor", "avg_actor", "critics", "target_critics"}
    assert path.stat().st_size < 8e6
    env_cfg = env_config_from_checkpoint(ck)
    env = RacingEnv(env_cfg)
    shapes = {k: tuple(v.shape) for k, v in env.observation_space.spaces.items()}
    teacher = load_teacher(str(path), env_cfg, shapes)
    assert "critics" in teacher["learner"] and teacher["policy"].weights == "average"
