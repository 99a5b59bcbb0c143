"""Line starts (EnvConfig.line_start_share): some random resets on the reference lap at its speed."""
import numpy as np
import pytest

from pixelracer.env import EnvConfig, LineStarts, RacingEnv, RacingVectorEnv
from pixelracer.train.starts import attach_line_starts, reference_line_starts

OVAL = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear",
            image=False)


def _line(length: float, speed: float = 40.0) -> LineStarts:
    s = np.linspace(0.0, length - 1.0, 50)
    return LineStarts(s=s, offset=np.full(50, 1.0), speed=np.full(50, speed), heading_offset=np.zeros(50))


def test_line_starts_put_cars_on_the_line_at_its_speed():
    cfg = EnvConfig(**OVAL, line_start_share=1.0, line_start_speed_min=0.9, line_start_seconds=2.0)
    env = RacingVectorEnv(16, cfg)
    env.set_line_starts(_line(env.core.track.length))
    _, info = env.reset(seed=0)
    assert np.all((info["speed"] >= 0.9 * 40.0 - 1e-6) & (info["speed"] <= 40.0 + 1e-6))
    assert np.all(np.abs(info["lateral_offset"] - 1.0) <= 0.5 + 1e-6)
    assert np.all(env.core.max_steps == 20)


def test_line_start_episodes_are_truncated_at_their_own_length():
    cfg = EnvConfig(**OVAL, line_start_share=0.5, line_start_seconds=1.0, episode_seconds=5.0)
    env = RacingVectorEnv(8, cfg)
    env.set_line_starts(_line(env.core.track.length))
    env.reset(seed=3)
    short = env.core.max_steps == 10
    assert short.any() and (~short).any()          # both kinds of start at share 0.5 with this seed
    for _ in range(10):
        _, _, term, trunc, infos = env.step(np.tile([0.0, 0.3], (8, 1)))
    assert np.array_equal(trunc, short) and not term.any()
    # cars that ended and cars that did not in one step: every info keeps its reward components
    assert set(infos["reward_components"]) == {"progress", "off_course", "wall", "steer_change", "steer_history",
                                                  "tyres_off"}


def test_share_zero_keeps_the_papers_starts_and_their_random_stream():
    a, b = RacingEnv(EnvConfig(**OVAL)), RacingEnv(EnvConfig(**OVAL, line_start_speed_min=0.5))
    _, ia = a.reset(seed=7)
    _, ib = b.reset(seed=7)
    assert ia["s"] == ib["s"] and ia["speed"] == ib["speed"]
    assert ia["speed"] <= 104.607 / 3.6


def test_line_share_without_a_line_is_a_clear_error():
    env = RacingEnv(EnvConfig(**OVAL, line_start_share=1.0))
    with pytest.raises(ValueError, match="set_line_starts"):
        env.reset(seed=0)


@pytest.mark.parametrize("field,value,match", [("line_start_share", 1.5, r"\[0, 1\]"),
                                               ("line_start_speed_min", 0.0, r"\(0, 1\]"),
                                               ("line_start_seconds", 0.0, ">= 0.1"),
                                               ("line_start_braking_share", -0.1, r"\[0, 1\]")])
def test_bad_line_start_options(field, value, match):
    with pytest.raises(ValueError, match=match):
        EnvConfig(**OVAL, **{field: value})


def test_bad_line_arrays():
    with pytest.raises(ValueError, match="increase"):
        LineStarts(s=np.array([0.0, 0.0]), offset=np.zeros(2), speed=np.ones(2), heading_offset=np.zeros(2))
    with pytest.raises(ValueError, match="one length"):
        LineStarts(s=np.array([0.0, 1.0]), offset=np.zeros(3), speed=np.ones(2), heading_offset=np.zeros(2))
    with pytest.raises(TypeError, match="LineStarts"):
        RacingEnv(EnvConfig(**OVAL)).set_line_starts({"s": [0, 1]})


def test_reference_line_starts_follow_the_reference_lap():
    from pixelracer.reference.reference import compute_reference
    cfg = EnvConfig(**OVAL, line_start_share=1.0)
    starts = reference_line_starts(cfg)
    ref = compute_reference("oval", "alfa_romeo_4c", "sport_medium")
    assert starts.speed.max() == pytest.approx(ref.profile.v.max(), rel=0.02)
    assert starts.speed.min() == pytest.approx(ref.profile.v.min(), rel=0.05)
    env = RacingVectorEnv(4, cfg)
    attach_line_starts(env, cfg)
    _, info = env.reset(seed=0)
    assert np.all(info["tyres_off"] == 0)          # on the line, inside the limits
    u = ref.u_at(np.asarray(info["s"]))
    assert np.all(info["speed"] <= ref.profile.speed_at(u) + 0.5)
    assert np.all(info["speed"] >= 0.85 * ref.profile.speed_at(u) - 0.5)


def test_train_option_reaches_the_env_and_the_loop_gives_it_the_reference_line(tmp_path):
    from pixelracer.train import TrainConfig, train
    with pytest.raises(ValueError, match=r"line_start_share .* \[0, 1\]"):
        TrainConfig(line_start_share=1.5)
    with pytest.raises(ValueError, match="set by their own options"):
        TrainConfig(env_options='{"line_start_share": 0.5}')
    cfg = TrainConfig(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear",
                      agent="privileged", line_start_share=1.0, epochs=1, grad_steps_per_epoch=5, warmup_steps=64,
                      num_envs=2, batch_size=16, eval_laps=0, threads=1, replay_capacity=5000, progress=False,
                      out=str(tmp_path / "run"))
    assert cfg.env_config().line_start_share == 1.0
    summary = train(cfg)                     # every reset is a line start: without the line it would raise
    assert summary["grad_steps"] == 5


def _braking_line(length: float) -> LineStarts:
    """50 m/s with one braking zone: the speed falls from 50 to 20 m/s between 400 and 500 m."""
    s = np.arange(0.0, length - 1.0, 5.0)
    speed = np.interp(s, [0.0, 400.0, 500.0, 600.0, length], [50.0, 50.0, 20.0, 50.0, 50.0])
    return LineStarts(s=s, offset=np.zeros(len(s)), speed=speed, heading_offset=np.zeros(len(s)))


def test_braking_zones_run_from_the_approach_to_the_slowest_point():
    zone = _braking_line(1000.0).s[_braking_line(1000.0).braking_zones()]
    # from where the fall within the next 100 m passes 2 m/s (about 310 m) to the slowest point (500 m)
    assert zone.min() == pytest.approx(305.0, abs=5.0) and zone.max() == pytest.approx(495.0, abs=5.0)
    assert np.all(np.diff(zone) == 5.0)                 # one zone, no gaps


def test_braking_share_one_starts_every_car_in_a_braking_zone():
    cfg = EnvConfig(**OVAL, line_start_share=1.0, line_start_braking_share=1.0)
    env = RacingVectorEnv(32, cfg)
    env.set_line_starts(_braking_line(env.core.track.length))
    _, info = env.reset(seed=0)
    assert np.all((info["s"] >= 300.0) & (info["s"] <= 500.0))


def test_braking_share_zero_keeps_the_uniform_line_starts_and_their_random_stream():
    line = None
    starts = []
    for extra in ({}, {"line_start_braking_share": 0.0}):
        env = RacingVectorEnv(8, EnvConfig(**OVAL, line_start_share=1.0, **extra))
        line = line or _braking_line(env.core.track.length)
        env.set_line_starts(line)
        starts.append(env.reset(seed=5)[1]["s"])
    assert np.array_equal(starts[0], starts[1])
    assert (starts[0] < 300.0).any() or (starts[0] > 500.0).any()
