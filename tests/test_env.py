"""The Gymnasium environment: spaces, the paper's rewards and resets, determinism, the vector env."""
import math

import gymnasium as gym
import numpy as np
import pytest
from scipy import stats

import pixelracer  # noqa: F401  (registers the ids)
from pixelracer.sim.car import P_TF, P_TR
from pixelracer.env import EnvConfig, RacingEnv, RacingVectorEnv
from pixelracer.env.reward import (RewardConfig, steer_change_penalty, steer_history_penalty, total_reward,
                                   tyres_off_penalty)

OVAL = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear")


def oval_env(**kw):
    return RacingEnv(EnvConfig(**{**OVAL, **kw}))


# ---- reward functions on known values ----
def test_steering_history_penalty_known_values():
    deg = math.radians
    # zig-zag of +3 then -3 degrees: both beyond c_d, opposite signs, Delta = 6 deg = 0.1047 rad
    r = steer_history_penalty(np.array([0.0]), np.array([deg(3)]), np.array([0.0]))
    assert r[0] == pytest.approx(-1.0 / (1.0 + math.exp(-182.883569 * (deg(6) - 0.034))))
    assert r[0] < -0.99
    # same direction twice: no penalty
    assert steer_history_penalty(np.array([deg(6)]), np.array([deg(3)]), np.array([0.0]))[0] == 0.0
    # a zig-zag below the 0.014 rad threshold: no penalty
    assert steer_history_penalty(np.array([0.0]), np.array([0.01]), np.array([0.0]))[0] == 0.0
    # just above threshold both ways: Delta = 0.03 < c_o, a penalty below one half
    r = steer_history_penalty(np.array([0.0]), np.array([0.015]), np.array([0.0]))[0]
    assert r == pytest.approx(-1.0 / (1.0 + math.exp(-182.883569 * (0.03 - 0.034))))
    assert -0.5 < r < 0


def test_weighted_total():
    comps = {"progress": np.array([5.0]), "off_course": np.array([-2.0]), "wall": np.array([-1.0]),
             "steer_change": np.array([-0.05]), "steer_history": np.array([-0.5])}
    assert total_reward(comps)[0] == pytest.approx(5.0 - 20.0 - 10.0 - 0.15 - 2.5)
    assert steer_change_penalty(np.array([0.1]), np.array([0.04]))[0] == pytest.approx(-0.06)


# ---- spaces and API ----
def test_spaces_and_observation_shapes():
    env = oval_env()
    obs, info = env.reset(seed=0)
    assert env.action_space == gym.spaces.Box(-1, 1, (2,), np.float32)
    assert obs["image"].shape == (64, 64, 3) and obs["image"].dtype == np.uint8
    assert obs["proprio"].shape == (17,) and obs["proprio"].dtype == np.float32
    assert obs["course"].shape == (531,) and obs["course"].dtype == np.float32
    assert env.observation_space.contains(obs)
    for key in ("lap_count", "lap_times", "sector_times", "current_lap_valid", "progress", "s", "lateral_offset",
                "speed", "position", "heading", "off_course_time", "wall_time"):
        assert key in info


def test_env_checker_on_the_oval():
    from gymnasium.utils.env_checker import check_env
    check_env(oval_env(), skip_render_check=True)


@pytest.mark.parametrize("env_id", ["pixelracer/Monza-v0", "pixelracer/Tokyo-v0", "pixelracer/Spa-v0"])
def test_env_checker_on_every_scenario(env_id):
    from gymnasium.utils.env_checker import check_env
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    names = env.unwrapped.core.names
    expected = {"pixelracer/Monza-v0": ("ferrari_330_p4", "racing_soft", "day_clear"),
                "pixelracer/Tokyo-v0": ("nismo_400r", "sport_soft", "night_clear"),
                "pixelracer/Spa-v0": ("alfa_romeo_4c", "sport_medium", "day_cloudy")}[env_id]
    assert (names["car"], names["tyre"], names["condition"]) == expected


def test_same_seed_same_observations():
    runs = []
    for _ in range(2):
        env = oval_env()
        obs, _ = env.reset(seed=123)
        seq = [obs]
        rng = np.random.default_rng(5)
        for _ in range(15):
            seq.append(env.step(rng.uniform(-1, 1, 2).astype(np.float32))[0])
        runs.append(seq)
    for a, b in zip(*runs):
        for k in a:
            assert np.array_equal(a[k], b[k])
    env = oval_env()
    other, _ = env.reset(seed=124)
    assert not np.array_equal(other["proprio"], runs[0][0]["proprio"])


def test_bad_actions_are_clear_errors_and_out_of_range_is_clipped():
    env = oval_env(image=False)
    env.reset(seed=0, options={"s": 100, "speed": 10})
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([np.nan, 0.0]))
    _, _, _, _, info = env.step(np.array([5.0, 0.0]))  # clipped to +1: +3 degrees
    assert env.core.world.state[0, 10] == pytest.approx(math.radians(3.0))  # ST_STEER


# ---- rewards in the env on scripted cases ----
def test_reward_components_match_hand_computed_values():
    env = oval_env(image=False)
    env.reset(seed=0, options={"s": 20.0, "offset": 0.0, "speed": 20.0})
    progress0 = env.core.world.state[0, 18]
    _, r1, _, _, i1 = env.step(np.array([1.0, 0.0]))    # +3 deg
    _, r2, _, _, i2 = env.step(np.array([-1.0, 0.0]))   # back to 0: a zig-zag
    c = i2["reward_components"]
    d = math.radians(3)
    assert c["steer_change"] == pytest.approx(-d)
    assert c["steer_history"] == pytest.approx(-1.0 / (1.0 + math.exp(-182.883569 * (2 * d - 0.034))))
    assert c["progress"] == pytest.approx(i2["progress"] - i1["progress"])
    assert i1["progress"] - progress0 == pytest.approx(i1["reward_components"]["progress"])
    assert c["off_course"] == 0 and c["wall"] == 0
    assert r2 == pytest.approx(c["progress"] + 3 * c["steer_change"] + 5 * c["steer_history"])


def test_off_course_penalty_is_time_off_times_speed():
    env = oval_env(image=False)
    env.reset(seed=0, options={"s": 20.0, "offset": 10.0, "speed": 8.0})  # on the grass, left
    _, r, _, _, info = env.step(np.array([0.0, 0.0]))
    c = info["reward_components"]
    assert info["tyres_off"] == 4
    assert c["off_course"] == pytest.approx(-0.1 * info["speed"], rel=0.01)
    assert r == pytest.approx(c["progress"] + 10 * c["off_course"], rel=1e-6)


def test_tyres_off_penalty_known_values():
    r = tyres_off_penalty(np.array([0, 1, 2, 4]), np.array([60.0, 60.0, -60.0, 10.0]), 0.1)
    assert r == pytest.approx([0.0, -1.5, -3.0, -1.0])
    comps = {"progress": np.array([6.0]), "off_course": np.array([0.0]), "wall": np.array([0.0]),
             "steer_change": np.array([0.0]), "steer_history": np.array([0.0]), "tyres_off": np.array([-3.0])}
    assert total_reward(comps)[0] == pytest.approx(6.0)                    # the paper's weights: 0
    assert total_reward(comps, RewardConfig(w_tyres_off=0.5))[0] == pytest.approx(4.5)


@pytest.mark.parametrize("weight", [0.0, 1.0])
def test_two_tyres_on_the_grass_cost_only_with_the_tyres_off_weight(weight):
    env = oval_env(image=False, reward=RewardConfig(w_tyres_off=weight))
    env.reset(seed=0, options={"s": 20.0, "offset": 6.0, "speed": 30.0})   # the left wheels on the grass
    _, r, _, _, info = env.step(np.array([0.0, 0.5]))
    c = info["reward_components"]
    assert info["tyres_off"] == 2 and c["off_course"] == 0.0               # two tyres: no r_o, a valid lap
    assert c["tyres_off"] == pytest.approx(-0.1 * info["speed"] * 2 / 4)
    assert r == pytest.approx(c["progress"] + weight * c["tyres_off"])


def test_tyres_off_weight_out_of_range_is_a_clear_error():
    with pytest.raises(ValueError, match=r"w_tyres_off must lie in \[0, 100\], got -1"):
        oval_env(image=False, reward=RewardConfig(w_tyres_off=-1.0))


def test_wall_penalty_when_hitting_the_wall():
    env = oval_env(image=False)
    env.reset(seed=0, options={"s": 20.0, "offset": 12.0, "speed": 15.0, "heading_offset": 0.6})
    walls = []
    for _ in range(10):
        _, _, _, _, info = env.step(np.array([0.0, 0.5]))
        walls.append(info["reward_components"]["wall"])
    assert min(walls) < 0 and info["wall_time"] > 0


def test_body_wall_clearance_is_the_nearest_corner_to_the_wall():
    env = oval_env(image=False)
    track = env.core.track
    wall_l, _ = track.walls(20.0)
    half_w = 0.5 * float(env.core.world.car.params[8])
    assert track.body_wall_clearance(20.0, 10.0, 0.0, 4.68, 2 * half_w) == pytest.approx(wall_l - 10.0 - half_w)
    turned = track.body_wall_clearance(20.0, 10.0, 0.1, 4.68, 2 * half_w)   # the front corner swings out
    assert turned == pytest.approx(wall_l - 10.0 - 2.34 * math.sin(0.1) - half_w * math.cos(0.1), abs=1e-6)
    assert track.body_wall_clearance(20.0, -10.0, 0.0, 4.68, 2 * half_w) == pytest.approx(wall_l - 10.0 - half_w)


@pytest.mark.parametrize("margin, penalised", [(0.0, False), (0.2, True)])
def test_wall_margin_penalises_a_step_that_ends_near_the_wall(margin, penalised):
    env = oval_env(image=False, reward=RewardConfig(wall_margin_m=margin))
    wall_l, _ = env.core.track.walls(20.0)
    half_w = 0.5 * float(env.core.world.car.params[8])
    env.reset(seed=0, options={"s": 20.0, "offset": float(wall_l) - half_w - 0.1, "speed": 15.0})
    assert env.core.wall_clearance()[0] == pytest.approx(0.1, abs=1e-6)
    _, _, _, _, info = env.step(np.array([0.0, 0.0]))
    assert info["wall_time"] == 0.0                                   # no contact: the lap stays valid
    assert 0.0 < env.core.wall_clearance()[0] < 0.2
    expected = -0.1 * info["speed"] if penalised else 0.0
    assert info["reward_components"]["wall"] == pytest.approx(expected, rel=0.05)


def test_wall_margin_out_of_range_is_a_clear_error():
    with pytest.raises(ValueError, match=r"wall_margin_m must lie in \[0, 2\] m, got 3"):
        oval_env(image=False, reward=RewardConfig(wall_margin_m=3.0))


def test_tyre_edge_clearance_measures_each_tyre_to_the_outer_edge_on_its_side():
    env = oval_env(image=False)
    left, _ = (float(x) for x in env.core.track.outer_limits(20.0))
    env.reset(seed=0, options={"s": 20.0, "offset": 2.0, "speed": 15.0})
    half_tf, half_tr = (0.5 * float(env.core.world.car.params[k]) for k in (P_TF, P_TR))
    clearance = env.core.tyre_edge_clearance()[0]                    # placed along the centre line's heading
    assert clearance == pytest.approx([left - 2.0 - half_tf, left - 2.0 + half_tf,
                                       left - 2.0 - half_tr, left - 2.0 + half_tr], abs=1e-6)
    env.reset(seed=0, options={"s": 20.0, "offset": left + 0.5, "speed": 15.0})   # the left tyres off
    assert np.count_nonzero(env.core.tyre_edge_clearance()[0] < 0.0) == 2


@pytest.mark.parametrize("margin, priced", [(0.0, 0), (0.3, 2)])
def test_edge_margin_prices_the_tyres_near_the_track_limits(margin, priced):
    env = oval_env(image=False, reward=RewardConfig(w_tyres_off=1.0, edge_margin_m=margin))
    left, _ = (float(x) for x in env.core.track.outer_limits(20.0))
    half_tf = 0.5 * float(env.core.world.car.params[P_TF])
    env.reset(seed=0, options={"s": 20.0, "offset": left - half_tf - 0.15, "speed": 15.0})
    _, _, _, _, info = env.step(np.array([0.0, 0.0]))
    assert info["tyres_off"] == 0                                     # every tyre on the track: the lap stays valid
    assert np.count_nonzero(env.core.tyre_edge_clearance()[0] < 0.3) == 2
    expected = -0.1 * info["speed"] * priced / 4.0
    assert info["reward_components"]["tyres_off"] == pytest.approx(expected, rel=0.05, abs=1e-9)


@pytest.mark.parametrize("price, offset_beyond_tyre, tyres_off, priced", [
    ("flat", -0.15, 0, 2), ("rising", -0.15, 0, 2),      # the left tyres in the band: one unit each either way
    ("flat", 0.5, 2, 2), ("rising", 0.5, 2, 4)])         # the left tyres off: flat one unit each, rising two
def test_edge_price_rising_charges_a_tyre_off_more_than_a_tyre_in_the_band(price, offset_beyond_tyre, tyres_off,
                                                                         priced):
    env = oval_env(image=False, reward=RewardConfig(w_tyres_off=1.0, edge_margin_m=0.3, edge_price=price))
    left, _ = (float(x) for x in env.core.track.outer_limits(20.0))
    half_tf = 0.5 * float(env.core.world.car.params[P_TF])
    env.reset(seed=0, options={"s": 20.0, "offset": left - half_tf + offset_beyond_tyre, "speed": 15.0})
    _, _, _, _, info = env.step(np.array([0.0, 0.0]))
    assert info["tyres_off"] == tyres_off
    expected = -0.1 * info["speed"] * priced / 4.0
    assert info["reward_components"]["tyres_off"] == pytest.approx(expected, rel=0.05, abs=1e-9)


def test_edge_price_errors_name_the_choices_and_the_margin_it_needs():
    with pytest.raises(ValueError, match=r"edge_price must be one of flat, rising, got 'steep'"):
        oval_env(image=False, reward=RewardConfig(w_tyres_off=1.0, edge_margin_m=0.3, edge_price="steep"))
    with pytest.raises(ValueError, match=r"edge_margin_m, which is 0: give edge_margin_m > 0"):
        oval_env(image=False, reward=RewardConfig(w_tyres_off=1.0, edge_price="rising"))


def test_edge_margin_errors_name_the_range_and_the_weight_it_needs():
    with pytest.raises(ValueError, match=r"edge_margin_m must lie in \[0, 2\] m, got 2.5"):
        oval_env(image=False, reward=RewardConfig(w_tyres_off=1.0, edge_margin_m=2.5))
    with pytest.raises(ValueError, match=r"w_tyres_off is 0: give w_tyres_off > 0"):
        oval_env(image=False, reward=RewardConfig(edge_margin_m=0.3))


# ---- resets and episodes ----
def test_reset_distribution_follows_the_paper():
    env = oval_env(image=False)
    track = env.core.track
    s, n, v, heading_err = [], [], [], []
    env.reset(seed=7)
    for _ in range(400):
        _, info = env.reset()
        s.append(info["s"])
        n.append(info["lateral_offset"])
        v.append(info["speed"])
        pos = np.array(info["position"][:2])
        ahead = track.sample(np.array([info["s"] + 30.0]))[0, :2]
        want = math.atan2(*(ahead - pos)[::-1])
        heading_err.append(abs(np.angle(np.exp(1j * (info["heading"] - want)))))
    assert stats.kstest(np.array(s) / track.length, "uniform").pvalue > 0.01
    assert stats.kstest(np.array(v) / (104.607 / 3.6), "uniform").pvalue > 0.01
    wl, wr = 6.0, 6.0
    margin = 0.05 * (wl + wr)
    assert min(n) >= -wr - margin - 1e-6 and max(n) <= wl + margin + 1e-6
    assert min(n) < -wr and max(n) > wl   # some starts beyond the limits
    assert max(heading_err) < 0.05


def test_truncation_after_150_seconds():
    assert EnvConfig().max_steps == 1500
    env = oval_env(image=False, episode_seconds=1.0)
    env.reset(seed=0)
    for k in range(10):
        _, _, term, trunc, _ = env.step(np.zeros(2))
        assert not term
        assert trunc == (k == 9)


def test_early_termination_is_opt_in():
    env = oval_env(image=False, early_termination=True, stuck_seconds=1.0)
    env.reset(seed=0, options={"s": 50, "speed": 0.0})
    terms = [env.step(np.array([0.0, -1.0]))[2] for _ in range(10)]
    assert terms[-1] and not terms[0]
    env = oval_env(image=False)
    env.reset(seed=0, options={"s": 50, "speed": 0.0})
    assert not any(env.step(np.array([0.0, -1.0]))[2] for _ in range(20))


# ---- options for ablations and perturbations ----
def test_observation_options():
    env = oval_env(include_velocity=False, include_acceleration=False, grayscale=True, image_size=32)
    obs, _ = env.reset(seed=0)
    assert obs["proprio"].shape == (11,) and obs["image"].shape == (32, 32, 1)
    assert env.observation_space.contains(obs)
    env = oval_env(image=False)
    obs, _ = env.reset(seed=0)
    assert "image" not in obs


def test_course_horizon_option_scales_the_points():
    far = oval_env(image=False)
    near = oval_env(image=False, course_horizon_s=2.0)
    o_far, _ = far.reset(seed=0, options={"s": 550.0, "speed": 20.0})  # 145 m of straight ahead
    o_near, _ = near.reset(seed=0, options={"s": 550.0, "speed": 20.0})
    centre = lambda o: o["course"][177:354].reshape(59, 3)  # noqa: E731
    assert centre(o_far)[-1, 0] == pytest.approx(118.0, abs=3.0)   # 5.9 s at 20 m/s, straight ahead
    assert centre(o_near)[-1, 0] == pytest.approx(40.0, abs=2.0)
    assert np.all(np.diff(centre(o_near)[:, 0]) > 0)


def test_course_min_speed_floor_fixes_the_points_in_metres():
    # a floor above the car's speed: the points lie at fixed distances (5.9 s x 25 m/s = 147.5 m),
    # whatever the speed; the default floor (10 m/s) leaves them at 5.9 s of the car's speed
    fixed = oval_env(image=False, course_min_speed=25.0)
    centre = lambda o: o["course"][177:354].reshape(59, 3)  # noqa: E731
    slow, _ = fixed.reset(seed=0, options={"s": 550.0, "speed": 12.0})
    fast, _ = fixed.reset(seed=0, options={"s": 550.0, "speed": 20.0})
    assert centre(slow)[-1, 0] == pytest.approx(147.5, abs=3.0)
    assert np.allclose(centre(slow), centre(fast), atol=1e-3)
    default = oval_env(image=False)
    o, _ = default.reset(seed=0, options={"s": 550.0, "speed": 12.0})
    assert centre(o)[-1, 0] == pytest.approx(70.8, abs=2.0)
    with pytest.raises(ValueError, match="course_min_speed"):
        EnvConfig(**{**OVAL, "course_min_speed": 0.0})


def test_pixel_dropout_and_external_mask():
    env = oval_env(pixel_dropout_pct=20.0)
    obs, _ = env.reset(seed=0, options={"s": 10.0})
    black = np.all(obs["image"] == 0, axis=-1).mean()
    assert 0.15 < black < 0.3
    env = oval_env()
    mask = np.zeros((64, 64), bool)
    mask[40:50, 10:20] = True
    env.set_pixel_mask(mask)
    obs, _ = env.step(np.zeros(2))[:2] if False else env.reset(seed=0)
    assert np.all(obs["image"][mask] == 0)
    with pytest.raises(ValueError, match="shape"):
        env.set_pixel_mask(np.zeros((10, 10), bool))


def test_proprio_noise_changes_values_by_the_percentage():
    clean = oval_env(image=False)
    noisy = oval_env(image=False, proprio_noise_pct=4.0)
    a, _ = clean.reset(seed=0, options={"s": 10.0, "speed": 20.0})
    b, _ = noisy.reset(seed=0, options={"s": 10.0, "speed": 20.0})
    rel = b["proprio"][0] / a["proprio"][0] - 1.0
    assert rel != 0 and abs(rel) < 0.2


def test_bad_config_lists_what_is_allowed():
    with pytest.raises(ValueError, match="timing must be one of"):
        EnvConfig(timing="async")
    with pytest.raises(ValueError, match="image_size"):
        EnvConfig(image_size=3)
    with pytest.raises(KeyError, match="allowed"):
        EnvConfig(scenario="nurburgring")
    with pytest.raises(ValueError, match="unknown keys"):
        oval_env(image=False).reset(options={"lap": 3})


# ---- timing modes ----
def test_realtime_mode_applies_the_action_late():
    sync = oval_env(image=False)
    late = oval_env(image=False, timing="realtime", latency_frames=(3, 3))
    for env in (sync, late):
        env.reset(seed=0, options={"s": 20.0, "speed": 20.0})
    for env in (sync, late):
        env.step(np.array([1.0, 0.0]))
    st_sync, st_late = sync.core.world.state[0], late.core.world.state[0]
    assert st_sync[10] == pytest.approx(st_late[10])      # both reach +3 deg by the end of the step
    assert abs(st_late[16 + 1]) < abs(st_sync[16 + 1]) or st_late[2] != st_sync[2]  # but turned later


# ---- vector env ----
def test_vector_env_agrees_with_single_envs():
    vec = RacingVectorEnv(3, EnvConfig(**OVAL))
    obs_v, _ = vec.reset(seed=10)
    singles = [oval_env() for _ in range(3)]
    obs_s = [e.reset(seed=10 + i)[0] for i, e in enumerate(singles)]
    rng = np.random.default_rng(0)
    for step in range(12):
        for i in range(3):
            for k in obs_v:
                assert np.allclose(obs_v[k][i], obs_s[i][k]), (step, i, k)
        actions = rng.uniform(-1, 1, (3, 2))
        obs_v, r_v, _, _, _ = vec.step(actions)
        for i, e in enumerate(singles):
            obs_s[i], r, _, _, _ = e.step(actions[i])
            assert r_v[i] == pytest.approx(r)


def test_vector_env_autoresets_in_the_same_step():
    vec = RacingVectorEnv(2, EnvConfig(**{**OVAL, "image": False, "episode_seconds": 0.5}))
    vec.reset(seed=0)
    for k in range(5):
        obs, _, term, trunc, infos = vec.step(np.zeros((2, 2)))
    assert trunc.all()
    assert infos["_final_obs"].all() and infos["final_obs"][0]["proprio"].shape == (17,)
    assert infos["final_info"][0]["step"] == 5 and np.all(infos["step"] == 0)  # the reset info, as Gymnasium
    assert np.allclose(infos["s"], [vec.core.world.state[i, 16] for i in range(2)])
    obs, _, _, trunc, infos = vec.step(np.zeros((2, 2)))
    assert not trunc.any() and np.all(infos["step"] == 1)


def test_make_vec_and_gym_make():
    vec = pixelracer.make_vec(None, num_envs=2, track="oval", car="alfa_romeo_4c", tyre="sport_medium",
                              condition="day_clear", image=False)
    obs, _ = vec.reset(seed=0)
    assert obs["proprio"].shape == (2, 17)
    env = gym.make("pixelracer/Race-v0", track="oval", car="alfa_romeo_4c", tyre="sport_medium",
                   condition="night", image=False)
    obs, _ = env.reset(seed=0)
    assert obs["course"].shape == (531,)
