"""Racing line, speed profile, built-in AI and the flying-lap protocol (pixelracer.reference)."""
import copy
import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from helpers import drag_strip
from pixelracer.env.flying_lap import FlyingLapProtocol, FlyingStart, policy_driver, run_flying_laps
from pixelracer.reference import (builtin_env, centre_line_path, compute_reference, line_inside_limits,
                                  min_curvature_line, run_builtin_ai, speed_profile, top_speed)
from pixelracer.reference.speed_profile import max_braking_force, pack_limits
from pixelracer.sim import Track, load_car, load_track, load_tyre, track_names
from pixelracer.sim.car import parse_car

G = 9.81
REFERENCE_CSV = Path(__file__).resolve().parents[2] / "shared" / "reference" / "tracks" / "Monza.csv"


def _no_aero_car():
    """A symmetric 4C without downforce, limited-slip coupling or (nearly any) drag."""
    raw = copy.deepcopy(load_car("alfa_romeo_4c").raw)
    raw.update(weight_front=0.5, cg_height_m=0.3, track_front_m=1.6, track_rear_m=1.6)
    raw["aero"] = {"cda_m2": 0.05, "cla_m2": 0.0, "front_balance": 0.5}
    raw["drivetrain"] = dict(raw["drivetrain"], lsd_nm_per_rad_s=0.0)
    raw["suspension"] = dict(raw["suspension"], roll_front_share=0.5)
    return parse_car(raw, "no_aero_4c", "<test>")


def _effective_mu(car, tyre, radius: float) -> float:
    """mu of the analytic v = sqrt(mu g R): the axle capacity over its load, with load sensitivity.

    Each axle carries m g / 2; lateral load transfer moves d = m a h / 2 / t from the inner to the
    outer wheel; wheel capacity mu (1 - ls (Fz - Fz0) / Fz0) Fz. Solved for a = mu_eff g.
    """
    m, h, t = car.mass, float(car.params[3]), float(car.params[4])
    a = tyre.mu * G
    for _ in range(100):
        d = m * a * h * 0.5 / t
        cap = sum(tyre.mu * (1 - tyre.load_sensitivity * (fz - tyre.nominal_load) / tyre.nominal_load) * fz
                  for fz in (m * G / 4 - d, m * G / 4 + d))
        a = 2 * cap / m
    return a / G


def test_skidpad_profile_matches_sqrt_mu_g_r():
    car = _no_aero_car()
    tyre = dataclasses.replace(load_tyre("sport_medium"), rolling_resistance=0.0)
    track = load_track("skidpad")
    path = centre_line_path(track)
    radius = 1.0 / float(np.mean(np.abs(path.curvature)))
    assert radius == pytest.approx(60.0, rel=1e-3)
    prof = speed_profile(path, car, tyre)
    expected = math.sqrt(_effective_mu(car, tyre, radius) * G * radius)
    assert float(np.mean(prof.v)) == pytest.approx(expected, rel=0.01)
    assert prof.lap_time == pytest.approx(path.length / expected, rel=0.01)


def test_racing_line_stays_inside_the_limits_on_every_track():
    for name in track_names():
        track = load_track(name)
        for width in (1.8,):
            line = min_curvature_line(track, car_width=width)
            assert np.all(line.n >= line.n_min - 1e-6) and np.all(line.n <= line.n_max + 1e-6), name
            assert line_inside_limits(track, line, 0.5 * width), name
            assert np.all(np.isfinite(line.curvature)), name


def test_racing_line_cuts_the_corners():
    """Minimum curvature: less summed squared curvature than the centre line; the skidpad line at its outer edge."""
    from pixelracer.reference.racing_line import discrete_curvature
    oval = load_track("oval")
    line = min_curvature_line(oval, 1.8)
    centre = centre_line_path(oval)
    energy = lambda p: float(np.sum(discrete_curvature(p.xy) ** 2 * p.ds))  # noqa: E731
    assert energy(line) < 0.95 * energy(centre)
    pad = min_curvature_line(load_track("skidpad"), 1.8)
    assert np.allclose(pad.n, pad.n_min, atol=0.05)  # counter-clockwise: the outside is to the right


@pytest.mark.skipif(not REFERENCE_CSV.exists(), reason="shared reference centre lines not present")
def test_racing_line_on_an_imported_csv_track():
    track = Track.from_csv(REFERENCE_CSV)
    line = min_curvature_line(track, 1.8)
    assert line_inside_limits(track, line, 0.9)
    assert 0.97 * track.length < line.length < track.length


def test_profile_respects_power_and_braking():
    """On a long straight the speed tends to the drag-limited top speed; braking never beats the tyres."""
    car, tyre = load_car("alfa_romeo_4c"), load_tyre("sport_medium")
    strip = drag_strip(8000.0, 300.0)
    prof = speed_profile(centre_line_path(strip, 2.0), car, tyre)
    vmax = top_speed(car, tyre)
    assert float(prof.v.max()) == pytest.approx(vmax, rel=0.02)
    assert abs(vmax * 3.6 - 258) < 26  # the car's published top speed
    q = pack_limits(car, tyre)
    decel = -prof.ax
    limit = np.array([(max_braking_force(v, 0.0, 0.0, 0.0, 0.0, q) + 0.5 * 1.2 * 0.64 * v * v + 200) / car.mass
                      for v in prof.v])
    assert np.all(decel <= limit * 1.02)
    assert decel.max() > 0.9 * G  # it does brake hard before the bends
    # acceleration from low speed never beats the tyres' traction
    assert prof.ax.max() < 1.25 * G


def test_profile_standing_start_is_slower_than_flying():
    car, tyre = load_car("ferrari_330_p4"), load_tyre("racing_soft")
    path = centre_line_path(load_track("oval"))
    flying = speed_profile(path, car, tyre)
    standing = speed_profile(path, car, tyre, closed=False, v_start=0.0)
    assert standing.v[0] == 0.0 or standing.v[0] < 1.0
    assert standing.lap_time > flying.lap_time


@pytest.fixture(scope="module")
def oval_ref():
    return compute_reference("oval", "ferrari_330_p4", "racing_soft")


def test_builtin_ai_completes_a_valid_lap_of_the_oval(oval_ref):
    res = run_builtin_ai(oval_ref, laps=2)
    assert res.completed and len(res.lap_times) == 2
    assert all(res.valid), res.to_dict()
    assert res.wall_s == [0.0, 0.0] and res.off_course_s == [0.0, 0.0]
    assert res.stop == {"reason": "laps done"} and res.off_course_at == [[], []]
    assert oval_ref.lap_time < res.best_lap < 1.15 * oval_ref.lap_time


def test_protocol_start_and_settings(oval_ref):
    p = oval_ref.protocol(laps=3, run_up_m=150.0)
    opts = p.reset_options(oval_ref.track.length)
    assert opts["s"] == pytest.approx(oval_ref.track.length - 150.0)
    assert opts["offset"] == pytest.approx(float(oval_ref.line.offset_at(opts["s"])), abs=1e-9)
    assert opts["speed"] > 10.0
    for bad in (dict(laps=0), dict(max_lap_s=-1.0), dict(start=FlyingStart(run_up_m=-5.0)),
                dict(start=FlyingStart(speed=float("nan")))):
        with pytest.raises(ValueError):
            FlyingLapProtocol(**bad)


def test_protocol_a_stopped_car_times_out_without_laps(oval_ref):
    protocol = FlyingLapProtocol(laps=2, start=oval_ref.flying_start(100.0), max_lap_s=20.0)
    env = builtin_env(oval_ref, protocol)
    res = run_flying_laps(env, policy_driver(lambda obs: np.array([0.0, -1.0])), protocol)
    assert not res.completed and res.lap_times == [] and res.best_lap is None
    assert res.elapsed_s <= 20.0 + 0.2
    # it never reached the line: the run ended in the out-lap, on the lap time limit, standing
    assert res.stop["reason"] == "lap time limit" and res.stop["lap"] == 0 and res.stop["speed_kmh"] < 1.0


def test_protocol_wall_contact_invalidates_and_obs_only_policies_work(oval_ref):
    """A car that drives straight on into the first bend's wall: its out-lap never becomes a lap."""
    protocol = FlyingLapProtocol(laps=1, start=FlyingStart(run_up_m=20.0, offset=0.0, speed=15.0), max_lap_s=60.0)
    env = builtin_env(oval_ref, protocol)
    res = run_flying_laps(env, lambda obs: np.array([0.0, 0.5]), protocol, record=True)
    assert res.trace is not None and len(res.trace["t"]) > 0
    assert not res.completed or not all(res.valid)


def test_reference_cli_json(capsys):
    from pixelracer.cli import main
    rc = main(["reference", "--scenario", "monza", "--track", "oval", "--laps", "1", "--json"])
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    for key in ("track_length_m", "reference_lap_s", "builtin_ai_best_lap_s", "builtin_ai_laps_s",
                "builtin_ai_valid_laps"):
        assert key in data
    assert data["builtin_ai_valid_laps"] == [True]


def test_reference_cli_bad_names(capsys):
    from pixelracer.cli import main
    assert main(["reference", "--scenario", "nowhere", "--no-ai"]) == 2
    assert "nowhere" in capsys.readouterr().err


# ---- practice: the built-in AI's local margins ----

def test_incident_starts_one_per_run_of_bad_steps():
    from pixelracer.reference.practice import incident_starts
    u = np.arange(0.0, 1000.0, 10.0)
    bad = np.zeros(len(u), bool)
    bad[10:14] = True     # 100-130 m
    bad[16:18] = True     # 160-170 m: within 100 m of the first, the same incident
    bad[50:52] = True     # 500 m
    assert incident_starts(u, bad) == [100.0, 500.0]
    assert incident_starts(u, np.zeros(len(u), bool)) == []


def test_lower_before_tapers_in_and_wraps_around_the_line():
    from pixelracer.reference.practice import lower_before
    u = np.arange(0.0, 1000.0, 1.0)
    f = lower_before(np.ones_like(u), u, 1000.0, u0=500.0, cut=0.1, before_m=200.0, after_m=50.0, floor=0.8)
    assert f[299] == 1.0 and f[551] == 1.0               # outside [u0 - 200, u0 + 50]
    assert f[400] == pytest.approx(0.9) and f[550] == pytest.approx(0.9)   # flat from u0 - 100 to u0 + 50
    assert 0.9 < f[350] < 1.0 and np.all(np.diff(f[300:401]) <= 1e-12)     # a monotone taper in
    w = lower_before(np.ones_like(u), u, 1000.0, u0=50.0, cut=0.1, before_m=200.0, after_m=50.0, floor=0.8)
    assert w[950] == pytest.approx(0.9) and w[0] == pytest.approx(0.9) and w[99] == pytest.approx(0.9)
    assert w[500] == 1.0
    low = lower_before(np.full_like(u, 0.85), u, 1000.0, 500.0, 0.1, 200.0, 50.0, floor=0.8)
    assert low.min() == pytest.approx(0.8)


def test_practice_removes_the_incidents_of_a_too_fast_ai():
    from pixelracer.reference import builtin_driver, builtin_env
    from pixelracer.reference.driver import DriverConfig
    from pixelracer.reference.practice import practise
    ref = compute_reference("oval", "alfa_romeo_4c", "sport_medium")
    cfg = DriverConfig(speed_factor=1.03, practice_runs=8)
    plain = run_builtin_ai(ref, laps=2, config=dataclasses.replace(cfg, practice_runs=0))
    assert not all(plain.valid)            # 3 % over the profile: the 4C runs off
    pr = practise(ref, cfg, laps=2)
    assert pr.incidents[0] and pr.clean and pr.runs <= 8
    assert 0.8 <= pr.local_factor.min() < 1.0 and pr.local_factor.max() == 1.0
    protocol = ref.protocol(laps=2)
    env = builtin_env(ref, protocol)
    res = run_flying_laps(env, builtin_driver(ref, cfg, env.proprio_names), protocol)
    assert res.completed and all(res.valid), res.to_dict()
    assert res.best_lap < 1.1 * ref.lap_time


def test_min_time_refinement_is_faster_and_stays_inside_the_limits():
    from pixelracer.reference.min_time import refine_reference
    ref = compute_reference("oval", "alfa_romeo_4c", "sport_medium")
    fast, res = refine_reference(ref, schedule=((40.0, 0.5, 6, 1),))
    assert res.start_lap_time == pytest.approx(ref.lap_time)
    assert fast.lap_time == pytest.approx(res.lap_time) and fast.lap_time < ref.lap_time - 0.1   # 1.6 % here
    assert res.evaluations > 30
    assert np.all(fast.line.n >= fast.line.n_min - 1e-12) and np.all(fast.line.n <= fast.line.n_max + 1e-12)
    assert line_inside_limits(ref.track, fast.line, 0.5 * float(ref.car.params[8]))


def test_lap_book_records_where_the_car_left_the_course():
    """Scripted counters: off-course time in the out-lap is dropped; each lap lists its stretches."""
    from pixelracer.env.flying_lap import _LapBook

    def info(s, off, wall, laps, timing):
        return {"s": s, "off_course_time": off, "wall_time": wall, "lap_count": laps,
                "current_lap_time": 1.0 if timing else None}

    book = _LapBook(info(900.0, 0.0, 0.0, 0, False))
    steps = [info(950.0, 0.1, 0.0, 0, False),     # out-lap: off course, not counted
             info(5.0, 0.1, 0.0, 0, True),        # the line: timing starts
             info(100.0, 0.2, 0.0, 0, True), info(110.0, 0.3, 0.0, 0, True), info(120.0, 0.3, 0.0, 0, True),
             info(400.0, 0.4, 0.0, 0, True),      # a second, one-step excursion
             info(500.0, 0.4, 0.1, 0, True),      # wall contact
             info(3.0, 0.4, 0.2, 1, True),        # wall contact in the crossing step: both laps
             info(50.0, 0.4, 0.2, 1, True)]
    for i in steps:
        book.update(i)
    assert book.off == pytest.approx([0.3, 0.0])
    assert book.off_at == [[[100.0, 110.0], [400.0, 400.0]], []]
    assert book.wall == pytest.approx([0.2, 0.1])
    assert book.wall_at == [[[500.0, 3.0]], [[3.0, 3.0]]]
