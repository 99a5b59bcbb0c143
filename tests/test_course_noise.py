"""A privileged actor's course points from a randomly displaced car (agent/course_noise.py,
AgentConfig.actor_course_noise_*, `--actor-course-noise-lat/-long/-yaw`)."""
import math

import numpy as np
import pytest
import torch

from pixelracer.agent import AgentConfig
from pixelracer.agent.course_noise import displace_course, perturb_course
from pixelracer.agent.qrsac import QRSAC
from pixelracer.env.observation import course_points
from pixelracer.sim import state as S
from pixelracer.sim.track import load_track
from pixelracer.train import TrainConfig
from pixelracer.train.recipe import stage_configs

OVAL = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear")
SHAPES = {"proprio": (17,), "course": (531,)}


def _points_seen_from(track, s: float, n: float, dyaw: float) -> np.ndarray:
    """The env's course points of a car at arc length s, n metres left of the centre line, heading
    along the road plus dyaw (rad), flat and level."""
    st = np.zeros((1, 49))
    x, y = track.to_world(np.array([s]), np.array([n]))[0][:2]
    st[0, S.ST_X], st[0, S.ST_Y], st[0, S.ST_S] = x, y, s
    st[0, S.ST_YAW] = float(track.heading(np.array([s]))[0]) + dyaw
    st[0, S.ST_VX] = 30.0
    st[0, S.ST_Z] = float(track.elevation(np.array([s]))[0])
    out = np.empty((1, 531))
    course_points(st, track.geom, track.ds, track.length, 5.9, 10.0, out)
    return out


def test_displacing_the_points_is_what_a_car_moved_or_turned_on_the_road_sees():
    track = load_track("oval")
    here = torch.as_tensor(_points_seen_from(track, 100.0, 0.0, 0.0))
    moved = torch.as_tensor(_points_seen_from(track, 100.0, 1.5, 0.0))     # 1.5 m to the left: the road moves right
    one = torch.ones(1, 1, dtype=here.dtype)
    assert torch.allclose(displace_course(here, 0 * one, -1.5 * one, 0 * one), moved, atol=0.05)
    turned = torch.as_tensor(_points_seen_from(track, 100.0, 0.0, math.radians(3.0)))   # nose 3 deg left
    assert torch.allclose(displace_course(here, 0 * one, 0 * one, -math.radians(3.0) * one), turned, atol=0.05)


def test_perturb_course_is_a_rigid_move_per_sample_with_the_given_stds():
    g = torch.Generator().manual_seed(0)
    course = torch.randn(4000, 531, dtype=torch.float64) * 30
    out = perturb_course(course, 0.5, 3.0, 2.0, g)
    pts, new = course.reshape(4000, -1, 3), out.reshape(4000, -1, 3)
    assert torch.equal(new[..., 2], pts[..., 2])                              # heights kept
    d_old = torch.cdist(pts[:, :20, :2], pts[:, :20, :2])
    assert torch.allclose(torch.cdist(new[:, :20, :2], new[:, :20, :2]), d_old, atol=1e-9)   # distances kept
    origin = displace_course(torch.zeros(1, 3, dtype=torch.float64), torch.zeros(1, 1), torch.zeros(1, 1),
                             torch.zeros(1, 1))
    assert torch.equal(origin, torch.zeros(1, 3, dtype=torch.float64))
    only_lat = perturb_course(course, 0.5, 0.0, 0.0, torch.Generator().manual_seed(1)).reshape(4000, -1, 3)
    shift = only_lat[..., 1] - pts[..., 1]
    assert torch.allclose(shift, shift[:, :1].expand_as(shift), atol=1e-9)    # one offset per sample
    assert torch.equal(only_lat[..., 0], pts[..., 0])
    assert float(shift[:, 0].std()) == pytest.approx(0.5, rel=0.05)
    only_long = perturb_course(course, 0.0, 3.0, 0.0, torch.Generator().manual_seed(2)).reshape(4000, -1, 3)
    assert float((only_long[:, 0, 0] - pts[:, 0, 0]).std()) == pytest.approx(3.0, rel=0.05)
    assert perturb_course(course, 0.0, 0.0, 0.0) is course                    # no noise: the batch itself


def test_perturb_course_rejects_bad_input():
    with pytest.raises(ValueError, match="must be \\(batch"):
        perturb_course(torch.zeros(2, 530), 0.5, 0.0, 0.0)
    with pytest.raises(ValueError, match="stds must be >= 0"):
        perturb_course(torch.zeros(2, 531), -0.5, 0.0, 0.0)


def _batch(b=16, seed=0):
    rng = np.random.default_rng(seed)
    obs = {"proprio": rng.normal(size=(b, 17)).astype(np.float32),
           "course": (rng.normal(size=(b, 531)) * 20).astype(np.float32)}
    return {"obs": obs, "next_obs": obs, "action": rng.uniform(-1, 1, (b, 2)).astype(np.float32),
            "returns": np.ones(b, np.float32), "discount": np.full(b, 0.9, np.float32)}


def _learner(**noise) -> QRSAC:
    return QRSAC(AgentConfig.from_preset("compact", "privileged", batch_size=16, **noise), SHAPES, seed=0)


def test_the_actor_update_sees_displaced_points_and_the_critics_the_exact_ones():
    batch = _batch()
    plain, noisy = _learner(), _learner(actor_course_noise_lat=0.5, actor_course_noise_long=3.0,
                                        actor_course_noise_yaw=1.0)
    seen = {}
    forward = noisy.actor.raw_and_features
    noisy.actor.raw_and_features = lambda obs: (seen.setdefault("actor", obs["course"]), forward(obs))[1]
    m_plain, m_noisy = plain.update(batch), noisy.update(batch)
    exact = torch.as_tensor(batch["obs"]["course"])
    assert not torch.allclose(seen["actor"], exact)
    assert torch.allclose(seen["actor"].reshape(16, -1, 3)[..., 2], exact.reshape(16, -1, 3)[..., 2])
    assert m_plain["critic_loss"] == pytest.approx(m_noisy["critic_loss"])    # the critics' step is untouched
    for a, b in zip(plain.critics.parameters(), noisy.critics.parameters()):
        assert torch.equal(a, b)
    assert any(not torch.equal(a, b) for a, b in zip(plain.actor.parameters(), noisy.actor.parameters()))


def test_course_noise_options_are_checked_and_go_to_the_teacher_only(tmp_path):
    for bad in (dict(actor_course_noise_lat=-0.1), dict(actor_course_noise_yaw=float("nan"))):
        with pytest.raises(ValueError, match="must be a finite std"):
            AgentConfig.from_preset("compact", "privileged", **bad)
    with pytest.raises(ValueError, match="only the privileged agent's actor reads them"):
        AgentConfig.from_preset("compact", "vision", actor_course_noise_lat=0.5)
    cfg = TrainConfig(**OVAL, agent="privileged", actor_course_noise_lat=0.5, actor_course_noise_long=3.0,
                      actor_course_noise_yaw=1.0).agent_config()
    assert (cfg.actor_course_noise_lat, cfg.actor_course_noise_long, cfg.actor_course_noise_yaw) == (0.5, 3.0, 1.0)
    assert not TrainConfig(**OVAL, agent="privileged").agent_config().has_actor_course_noise
    for recipe, budget in (("teacher-student-v2", {}), ("teacher-student", {"hours": 1.0})):
        teacher, student = stage_configs(dict(**OVAL, recipe=recipe, agent="vision", actor_course_noise_lat=0.5,
                                              out=str(tmp_path / recipe), **budget))
        assert teacher.agent_config().actor_course_noise_lat == 0.5
        assert student.agent_config().actor_course_noise_lat == 0.0
