"""Physics invariants and plausibility of the vehicle model."""
import math

import numpy as np
import pytest

from helpers import drag_strip, hold_line_steer
from pixelracer.sim import Track, World
from pixelracer.sim import state as S


def _speed_control(world, target):
    v = world.speed
    return np.clip((target - v) * 0.5, 0, 1), np.clip((v - target) * 0.5, 0, 1)


def test_same_inputs_same_trajectory():
    rng = np.random.default_rng(3)
    controls = rng.uniform(-1, 1, (200, 4, 2))
    runs = []
    for _ in range(2):
        w = World("oval", "alfa_romeo_4c", "sport_medium", num_cars=4)
        w.reset(s=[0, 150, 300, 450], n=[0, 2, -2, 0], speed=[0, 10, 20, 30])
        for c in controls:
            w.step(c[:, 0] * 0.3, np.clip(c[:, 1], 0, 1), np.clip(-c[:, 1], 0, 1))
        runs.append(w.state.copy())
    assert np.array_equal(runs[0], runs[1])


def test_cars_in_a_batch_are_independent():
    w = World("oval", "alfa_romeo_4c", "sport_medium", num_cars=3)
    w.reset(s=[10, 10, 10], speed=[20, 20, 20])
    solo = World("oval", "alfa_romeo_4c", "sport_medium", num_cars=1)
    solo.reset(s=10, speed=20)
    for k in range(50):
        w.step([0.05, 0.2, -0.1], [1.0, 0.0, 0.5], [0.0, 1.0, 0.0])
        solo.step(0.05, 1.0, 0.0)
    assert np.allclose(w.state[0], solo.state[0])


@pytest.mark.parametrize("car,tyre", [("alfa_romeo_4c", "sport_medium"), ("ferrari_330_p4", "racing_soft"),
                                      ("nismo_400r", "sport_soft"), ("peugeot_205_t16_evo2", "sport_soft")])
def test_random_inputs_never_produce_nan(car, tyre):
    """Fuzzing: full lock at top speed, reversing, standstill, random pedals: always finite."""
    rng = np.random.default_rng(11)
    n = 16
    w = World("oval", car, tyre, num_cars=n)
    w.reset(s=rng.uniform(0, 600, n), n=rng.uniform(-8, 8, n), speed=rng.uniform(-15, 90, n),
            heading_offset=rng.uniform(-math.pi, math.pi, n))
    for k in range(300):
        mode = k // 60
        if mode == 0:    # bang-bang everything
            steer = rng.choice([-1.0, 1.0], n)
            thr, brk = rng.choice([0.0, 1.0], n), rng.choice([0.0, 1.0], n)
        elif mode == 1:  # full lock, full throttle
            steer, thr, brk = np.ones(n), np.ones(n), np.zeros(n)
        else:
            steer, thr, brk = rng.uniform(-1, 1, n), rng.uniform(0, 1, n), rng.uniform(0, 1, n)
        w.step(steer, thr, brk)
        assert np.all(np.isfinite(w.state)), f"non-finite state at step {k}"
    # a car at top speed given full lock: still finite
    w2 = World(drag_strip(), car, tyre, num_cars=1)
    w2.reset(s=100, speed=80.0)
    for _ in range(100):
        w2.step(1.0, 1.0, 0.0)
        assert np.all(np.isfinite(w2.state))


def test_standstill_stays_still():
    w = World("oval", "alfa_romeo_4c", "sport_medium", num_cars=1)
    w.reset(s=20, speed=0.0)
    for _ in range(50):
        w.step(0.0, 0.0, 0.0)
    assert w.speed[0] < 0.05
    assert abs(w.state[0, S.ST_N]) < 0.05


def test_alfa_4c_acceleration_and_top_speed():
    """0-100 km/h in 4-5 s, and a top speed within 10 % of 258 km/h."""
    w = World(drag_strip(6000, 300), "alfa_romeo_4c", "sport_medium", num_cars=1)
    w.reset(s=10, speed=0.0)
    t100, vmax = None, 0.0
    for _ in range(60 * 75):
        w.step(hold_line_steer(w), 1.0, 0.0, frames=1)
        v = w.speed[0] * 3.6
        if t100 is None and v >= 100:
            t100 = w.time[0]
        if w.state[0, S.ST_S] < 3000:
            vmax = max(vmax, v)
    assert 4.0 <= t100 <= 5.0, t100
    assert abs(vmax - 258) <= 25.8, vmax


def test_alfa_4c_braking_distance():
    """100-0 km/h in 27-38 m on sport medium tyres (a GT7-like sport tyre, docs/cars.md)."""
    w = World(drag_strip(), "alfa_romeo_4c", "sport_medium", num_cars=1)
    w.reset(s=10, speed=100 / 3.6)
    p0 = w.state[0, S.ST_PROGRESS]
    while w.speed[0] > 0.05:
        w.step(0.0, 0.0, 1.0, frames=1)
        assert w.time[0] < 10
    distance = w.state[0, S.ST_PROGRESS] - p0
    assert 27.0 <= distance <= 38.0, distance


def _max_steady_lateral_g(car, tyre):
    """Ramp the speed around the 60 m skidpad while holding the line; best sustained v^2/R."""
    w = World("skidpad", car, tyre, num_cars=1)
    w.reset(s=0, speed=15)
    target, best = 15.0, 0.0
    for k in range(60 * 70):
        thr, brk = _speed_control(w, target)
        w.step(hold_line_steer(w, 0.08, 0.8), thr, brk)
        if k % 20 == 19:
            held = abs(w.state[0, S.ST_N]) < 1.5 and abs(w.speed[0] - target) < 0.5
            if held:
                best = max(best, w.speed[0] ** 2 / (60.0 - w.state[0, S.ST_N]) / 9.81)
            target += 0.25 if abs(w.state[0, S.ST_N]) < 1.5 else -0.5
    return best


def test_alfa_4c_skidpad_lateral_acceleration():
    g = _max_steady_lateral_g("alfa_romeo_4c", "sport_medium")
    assert 1.1 <= g <= 1.4, g  # GT7-like sport medium, above the real car's "over 1.1 g"


def test_grippier_tyres_corner_faster():
    assert _max_steady_lateral_g("alfa_romeo_4c", "racing_soft") > _max_steady_lateral_g("alfa_romeo_4c", "comfort_medium") + 0.2


def test_wheelspin_without_traction_control():
    """A clutch-dump launch with TCS off spins the driven wheels; with TCS on it does not."""
    from pixelracer.sim import load_car
    from pixelracer.sim.car import parse_car
    base = load_car("nismo_400r")
    raw = dict(base.raw, drivetrain=dict(base.raw["drivetrain"], tcs=False, layout="RWD"))
    no_tc = parse_car(raw, "no_tc", "<test>")
    slips = {}
    for label, car in (("tcs", base), ("no_tcs", no_tc)):
        w = World(drag_strip(), car, "sport_soft", num_cars=1)
        w.reset(s=10, speed=0.0)
        w.step(0.0, 1.0, 0.0, frames=12)
        rear = w.state[0, S.ST_W_RL] * car.params[30]  # P_RR: rear radius
        slips[label] = (rear - w.speed[0]) / max(w.speed[0], 3.0)
    assert slips["no_tcs"] > 0.5
    assert slips["tcs"] < 0.3


def _hill(grade):
    length = 2000.0
    rise = grade * 400
    desc = {"name": "hill", "layout": [{"straight": 800}, {"arc": {"radius": 100, "angle": 180}},
                                        {"straight": 800}, {"arc": {"radius": 100, "angle": 180}}],
            "width": {"left": 8, "right": 8},
            "elevation": [[0, 0], [200, rise / 2], [400, rise], [600, rise * 1.5], [800, rise * 2], [1100, rise * 2],
                          [1300, rise * 1.5], [1500, rise], [1700, rise / 2]]}
    return Track.from_description(desc, "<hill>")


def test_gravity_along_the_slope():
    """With no pedals a car on a ~10 % grade rolls back downhill; braked, it holds."""
    hill = _hill(0.10)
    assert hill.slope(np.array([400.0]))[0] > 0.05
    w = World(hill, "alfa_romeo_4c", "sport_medium", num_cars=2)
    w.reset(s=[400, 400], speed=0.0)
    for _ in range(30):
        w.step(0.0, 0.0, [0.0, 1.0])
    assert w.state[0, S.ST_VX] < -1.0      # rolling backwards
    assert abs(w.state[1, S.ST_VX]) < 0.05  # held by the brakes
    theta = math.atan(hill.slope(np.array([400.0]))[0])
    expected = 0.5 * 9.81 * (math.sin(theta) - 0.013 * math.cos(theta)) * 3.0 ** 2
    assert -w.state[0, S.ST_PROGRESS] == pytest.approx(expected, rel=0.1)


def test_compression_loads_and_crest_unloads():
    """Vertical acceleration follows the road's vertical curvature: + in a dip, - over a crest."""
    desc = {"name": "dip", "layout": [{"straight": 1000}, {"arc": {"radius": 120, "angle": 180}},
                                       {"straight": 1000}, {"arc": {"radius": 120, "angle": 180}}],
            "width": {"left": 8, "right": 8},
            "elevation": [[0, 10], [300, 10], [450, 0], [600, 10], [800, 20], [1000, 10], [1500, 10]]}
    dip = Track.from_description(desc, "<dip>")
    assert dip.vertical_curvature(np.array([450.0]))[0] > 0
    assert dip.vertical_curvature(np.array([800.0]))[0] < 0
    w = World(dip, "alfa_romeo_4c", "sport_medium", num_cars=2)
    w.reset(s=[440, 790], speed=40.0)
    w.step(0.0, 0.3, 0.0, frames=1)
    for i in range(2):
        expected = w.speed[i] ** 2 * dip.vertical_curvature(w.state[i:i + 1, S.ST_S])[0]
        assert w.state[i, S.ST_AZ] == pytest.approx(expected, rel=0.1)
    assert w.state[0, S.ST_AZ] > 2.0
    assert w.state[1, S.ST_AZ] < -0.5


def test_pose_follows_the_road():
    hill = _hill(0.10)
    w = World(hill, "alfa_romeo_4c", "sport_medium", num_cars=1)
    w.reset(s=400, speed=10.0)
    x, y, z, yaw, pitch, roll = w.pose()
    assert z[0] == pytest.approx(hill.elevation(np.array([400.0]))[0], abs=0.01)
    assert pitch[0] == pytest.approx(math.atan(hill.slope(np.array([400.0]))[0]), abs=0.01)
    assert abs(roll[0]) < 1e-6


def test_bad_inputs_are_clear_errors():
    w = World("oval", "alfa_romeo_4c", "sport_medium", num_cars=2)
    before = w.state.copy()
    with pytest.raises(ValueError, match="steer: car 1"):
        w.step([0.0, np.nan], 0.0, 0.0)
    with pytest.raises(ValueError, match="throttle: car 0"):
        w.step(0.0, [np.inf, 0.0], 0.0)
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        w.step([0.0, 0.0, 0.0], 0.0, 0.0)
    assert np.array_equal(before, w.state)


def test_soft_ground_slows_the_car_more_than_asphalt():
    """Coasting from 30 m/s: asphalt < asphalt run-off < grass < gravel in lost speed."""
    lost = {}
    for surface in ("asphalt_runoff", "grass", "gravel"):
        desc = {"name": "runoff", "layout": [{"straight": 1500}, {"arc": {"radius": 200, "angle": 180}},
                                              {"straight": 1500}, {"arc": {"radius": 200, "angle": 180}}],
                "width": {"left": 6, "right": 6}, "runoff": {"surface": surface, "width": 30.0}}
        w = World(Track.from_description(desc, "<runoff>"), "alfa_romeo_4c", "sport_medium", num_cars=2)
        w.reset(s=[100, 100], n=[0.0, 20.0], speed=30.0)
        w.step(0.0, 0.0, 0.0, frames=120)
        lost["asphalt"] = 30.0 - w.speed[0]
        lost[surface] = 30.0 - w.speed[1]
    assert lost["asphalt"] < lost["asphalt_runoff"] < lost["grass"] < lost["gravel"]


def test_grass_has_less_grip():
    """The same steering input at speed yaws the car less on grass than on asphalt."""
    desc = {"name": "wide", "layout": [{"straight": 1500}, {"arc": {"radius": 200, "angle": 180}},
                                        {"straight": 1500}, {"arc": {"radius": 200, "angle": 180}}],
            "width": {"left": 6, "right": 6}, "runoff": {"surface": "grass", "width": 40.0}}
    w = World(Track.from_description(desc, "<wide>"), "alfa_romeo_4c", "sport_medium", num_cars=2)
    w.reset(s=[100, 100], n=[0.0, 25.0], speed=25.0)
    w.step(0.25, 0.0, 0.0, frames=30)
    ay = np.abs(w.state[:, S.ST_AY])
    assert ay[1] < 0.7 * ay[0]
