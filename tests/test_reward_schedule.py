"""A later off-course weight (`--w-off-course-late`): the env takes new reward weights, the loop switches them."""
import os

import numpy as np
import pytest

from pixelracer.env import EnvConfig, RacingEnv
from pixelracer.env.reward import RewardConfig
from pixelracer.train import TrainConfig, train

OVAL = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear")


def _off_course_step(env: RacingEnv) -> tuple[float, dict]:
    env.reset(seed=0, options={"s": 20.0, "offset": 10.0, "speed": 8.0})    # on the grass, left
    _, reward, _, _, info = env.step(np.array([0.0, 0.3]))
    return reward, info["reward_components"]


def test_set_reward_reweights_the_off_course_penalty_from_the_next_step():
    env = RacingEnv(EnvConfig(**OVAL, image=False))
    r10, c10 = _off_course_step(env)
    assert c10["off_course"] < -0.1                                        # the car is off: a penalty
    env.set_reward(RewardConfig(w_off_course=30.0))
    assert env.cfg.reward.w_off_course == 30.0 and env.core.cfg.reward.w_off_course == 30.0
    r30, c30 = _off_course_step(env)
    assert c30 == pytest.approx(c10)                                       # same step, same components
    assert r30 - r10 == pytest.approx(20.0 * c10["off_course"])            # only the weight changed
    with pytest.raises(TypeError, match="RewardConfig"):
        env.set_reward({"w_off_course": 30.0})


def test_reward_at_switches_at_the_given_hour_and_bad_options_are_refused():
    cfg = TrainConfig(**OVAL, agent="privileged", hours=2.0, w_off_course_late=25.0, w_off_course_late_from=1.5,
                      w_wall=12.0)
    assert cfg.reward_at(1.49) is None
    assert cfg.reward_at(1.5) == RewardConfig(w_off_course=25.0, w_wall=12.0)
    assert TrainConfig(**OVAL, agent="privileged").reward_at(5.0) is None
    for bad, match in [(dict(hours=0.0), "needs --hours"), (dict(w_off_course_late_from=2.0), "H < --hours"),
                       (dict(w_off_course_late=-1.0), "finite weight"), (dict(workers=2), "single-process")]:
        opts = dict(OVAL, agent="privileged", hours=2.0, w_off_course_late=25.0, w_off_course_late_from=1.0) | bad
        with pytest.raises(ValueError, match=match):
            TrainConfig(**opts)


def test_reward_at_can_switch_at_a_gradient_step():
    cfg = TrainConfig(**OVAL, agent="privileged", w_off_course_late=25.0, w_off_course_late_from_step=3000)
    assert cfg.reward_at(9.0, 2999) is None                                 # no --hours needed; hours ignored
    assert cfg.reward_at(0.0, 3000) == RewardConfig(w_off_course=25.0, w_wall=10.0)
    for bad, match in [(dict(w_off_course_late_from=0.5, hours=1.0), "not both"),
                       (dict(w_off_course_late_from_step=-1), "gradient step >= 0"),
                       (dict(w_off_course_late=None), "needs --w-off-course-late W")]:
        opts = dict(OVAL, agent="privileged", w_off_course_late=25.0, w_off_course_late_from_step=3000) | bad
        with pytest.raises(ValueError, match=match):
            TrainConfig(**opts)


def _weight_switches(tmp_path, **schedule) -> list:
    """A one-epoch oval run with --w-off-course-late 30 and `schedule`; its TensorBoard switch events."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    out = str(tmp_path / "run")
    cfg = TrainConfig(**OVAL, agent="privileged", epochs=1, warmup_steps=200, num_envs=2, batch_size=16,
                      eval_laps=0, threads=1, replay_capacity=5_000, progress=False, w_off_course_late=30.0,
                      out=out, **schedule)
    train(cfg)
    acc = EventAccumulator(os.path.join(out, "tb"))
    acc.Reload()
    return acc.Scalars("collect/w_off_course")


def test_the_loop_switches_the_collection_weight(tmp_path):
    switches = _weight_switches(tmp_path, hours=1.0, grad_steps_per_epoch=10, w_off_course_late_from=0.0)
    assert [e.value for e in switches] == [30.0]                                  # switched once, at the start


def test_the_loop_switches_at_the_given_gradient_step(tmp_path):
    (switch,) = _weight_switches(tmp_path, grad_steps_per_epoch=12, utd=0.25, w_off_course_late_from_step=6)
    assert switch.value == 30.0 and 6 <= switch.step < 12     # at the first chunk from step 6 (4 steps a chunk)


def test_tyres_off_weight_reaches_the_env_and_survives_the_late_switch():
    cfg = TrainConfig(**OVAL, agent="privileged", hours=2.0, w_tyres_off=1.5, wall_margin=0.1,
                      w_off_course_late=25.0, w_off_course_late_from=1.0)
    assert cfg.env_config().reward == RewardConfig(w_tyres_off=1.5, wall_margin_m=0.1)
    assert cfg.reward_at(1.0) == RewardConfig(w_off_course=25.0, w_tyres_off=1.5, wall_margin_m=0.1)
    with pytest.raises(ValueError, match="w_tyres_off must lie in"):
        TrainConfig(**OVAL, agent="privileged", w_tyres_off=-2.0).env_config()


def test_edge_margin_reaches_the_env_and_survives_the_late_switch():
    cfg = TrainConfig(**OVAL, agent="privileged", hours=2.0, w_tyres_off=1.0, edge_margin=0.5,
                      w_off_course_late=25.0, w_off_course_late_from=1.0)
    assert cfg.env_config().reward == RewardConfig(w_tyres_off=1.0, edge_margin_m=0.5)
    assert cfg.reward_at(1.0) == RewardConfig(w_off_course=25.0, w_tyres_off=1.0, edge_margin_m=0.5)
    with pytest.raises(ValueError, match="edge_margin_m prices tyres near the track limits"):
        TrainConfig(**OVAL, agent="privileged", edge_margin=0.5).env_config()
    rising = TrainConfig(**OVAL, agent="privileged", hours=2.0, w_tyres_off=1.0, edge_margin=0.5, edge_price="rising",
                         w_off_course_late=25.0, w_off_course_late_from=1.0)
    assert rising.env_config().reward.edge_price == rising.reward_at(1.0).edge_price == "rising"
