"""Walls (no tunnelling, plausible impacts) and the per-car timing and accounting."""
import math

import numpy as np
import pytest

from helpers import drag_strip, hold_line_steer
from pixelracer.sim import Track, World
from pixelracer.sim import state as S


def _walled_straight(wall_offset=2.0):
    desc = {"name": "walled", "layout": [{"straight": 1500}, {"arc": {"radius": 200, "angle": 180}},
                                          {"straight": 1500}, {"arc": {"radius": 200, "angle": 180}}],
            "width": {"left": 6, "right": 6}, "runoff": {"surface": "asphalt_runoff", "width": wall_offset}}
    return Track.from_description(desc, "<walled>")


@pytest.mark.parametrize("angle_deg", [90, 45, 10])
def test_no_tunnelling_at_300_kmh(angle_deg):
    track = _walled_straight()
    w = World(track, "ferrari_330_p4", "racing_soft", num_cars=2)
    a = math.radians(angle_deg)
    w.reset(s=[300, 300], n=[0, 0], speed=300 / 3.6, heading_offset=[a, -a])
    wall_l, wall_r = 8.0, 8.0
    for _ in range(60 * 3):
        w.step(0.0, 1.0, 0.0, frames=1)
        n = w.state[:, S.ST_N]
        # the body's centre can never get closer to the wall line than its half-width (plus a slack
        # of one substep's travel)
        assert np.all(n < wall_l - 0.4) and np.all(n > -wall_r + 0.4), n
    assert np.all(w.state[:, S.ST_WALL_TIME] > 0)
    assert np.all(w.state[:, S.ST_WALL_HITS] >= 1)


def test_head_on_impact_loses_speed_and_bounces():
    w = World(_walled_straight(), "alfa_romeo_4c", "sport_medium", num_cars=1)
    w.reset(s=300, n=0, speed=30.0, heading_offset=math.pi / 2)
    v_in = None
    for _ in range(60):
        v_in = w.speed[0]
        w.step(0.0, 0.0, 0.0, frames=1)
        if w.state[0, S.ST_WALL_HITS] >= 1:
            break
    w.step(0.0, 0.0, 0.0, frames=3)
    # restitution 0.25: moving away from the wall at a fraction of the impact speed
    v_lat = w.state[0, S.ST_VX] * math.cos(w.state[0, S.ST_YAW] - math.pi / 2) \
        - w.state[0, S.ST_VY] * math.sin(w.state[0, S.ST_YAW] - math.pi / 2)
    assert v_in is not None and v_in > 25
    assert w.speed[0] < 0.5 * v_in
    assert v_lat < 0  # now moving back towards the centre (negative along +n)


def test_glancing_contact_keeps_most_speed():
    w = World(_walled_straight(), "alfa_romeo_4c", "sport_medium", num_cars=1)
    w.reset(s=300, n=3, speed=50.0, heading_offset=math.radians(4))
    for _ in range(90):
        w.step(0.0, 0.5, 0.0, frames=1)
    assert w.state[0, S.ST_WALL_TIME] > 0
    assert w.speed[0] > 40.0


def _drive(w, steps, speed=22.0, gain=0.05):
    for _ in range(steps):
        v = w.speed
        w.step(hold_line_steer(w, gain), np.clip((speed - v) * 0.3, 0, 1), np.clip((v - speed) * 0.3, 0, 1))


def test_laps_counted_with_wrap_around_and_sectors():
    w = World("oval", "alfa_romeo_4c", "sport_medium", num_cars=1)
    w.reset(s=580, speed=20)
    _drive(w, 1000)
    laps = w.laps[0]
    assert len(laps) >= 2
    assert all(lap.valid for lap in laps)
    # a flying lap of the oval at ~22 m/s
    assert laps[1].time == pytest.approx(w.track.length / 21.5, rel=0.05)
    for lap in laps:
        assert sum(lap.sectors) == pytest.approx(lap.time, abs=1e-6)
        assert all(t > 0 for t in lap.sectors)
    # the progress counter is continuous across the line: distance driven = whole laps + the rest
    progress = w.state[0, S.ST_PROGRESS]
    assert progress > len(laps) * w.track.length
    rest = (progress - (w.state[0, S.ST_S] - 580)) / w.track.length
    assert rest == pytest.approx(round(rest), abs=1e-6)


def test_reversing_over_the_line_never_counts_a_lap():
    w = World("oval", "alfa_romeo_4c", "sport_medium", num_cars=1)
    w.reset(s=20, speed=0.0, heading_offset=math.pi)  # facing backwards just past the line
    w.step(0.0, 1.0, 0.0, frames=120)
    w.step(0.0, 0.0, 1.0, frames=120)
    assert w.state[0, S.ST_S] > w.track.length - 60  # drove backwards over the line
    assert w.state[0, S.ST_PROGRESS] < -20
    assert w.laps[0] == []
    # now turn around and drive forwards over the line again: still no lap
    w.reset(s=w.track.length - 40, speed=15.0)
    _drive(w, 60)
    assert w.laps[0] == [] and w.state[0, S.ST_TIMING] == 1.0


def test_cutting_across_the_infield_never_counts_a_lap():
    """A car that drives from one straight across the infield to the other gets no lap."""
    desc = {"name": "open_oval", "layout": [{"straight": 100}, {"arc": {"radius": 60, "angle": 180}},
                                             {"straight": 200}, {"arc": {"radius": 60, "angle": 180}},
                                             {"straight": 100}],
            "width": {"left": 6, "right": 6}, "walls": [{"from": 0, "to": 0, "side": "both", "none": True}],
            "runoff": {"surface": "grass", "width": 10}}
    track = Track.from_description(desc, "<open_oval>")
    w = World(track, "alfa_romeo_4c", "sport_medium", num_cars=2)
    w.reset(s=[track.length - 30] * 2, speed=[20.0, 20.0])
    _drive(w, 20)  # both over the line: timing starts
    assert np.all(w.state[:, S.ST_TIMING] == 1.0)
    # car 1 turns left across the infield (the track is counter-clockwise: the infield is on the left)
    w.state[1, S.ST_YAW] += math.pi / 2
    w.state[1, S.ST_VX], w.state[1, S.ST_VY] = 20.0, 0.0
    for _ in range(420):
        steer = hold_line_steer(w)
        if w.state[1, S.ST_Y] < 100:
            steer[1] = 0.0
        v = w.speed
        w.step(steer, np.clip((22 - v) * 0.3, 0, 1), np.clip((v - 22) * 0.3, 0, 1))
    assert len(w.laps[0]) >= 1          # the honest car completed a lap
    assert w.state[1, S.ST_TIMING] == 1.0 and w.laps[1] == []  # the cutter crossed the line, no lap
    assert not bool(w.state[1, S.ST_LAP_VALID]) or w.state[1, S.ST_OFF_TIME] > 0


def test_off_course_counts_three_tyres_and_curbs_are_inside():
    w = World("oval", "alfa_romeo_4c", "sport_medium", num_cars=3)
    # centre on track; on the curb (limit 6 m, curb 1.2 m: n=6.6 keeps all tyres inside limit+curb);
    # fully on the grass beyond it
    w.reset(s=[150, 150, 150], n=[0.0, 6.3, 9.5], speed=5.0)
    w.step(0.0, 0.2, 0.0)
    assert w.state[0, S.ST_TYRES_OFF] == 0 and w.state[0, S.ST_OFF_TIME] == 0
    assert w.state[1, S.ST_TYRES_OFF] < 3 and w.state[1, S.ST_OFF_TIME] == 0
    assert w.state[2, S.ST_TYRES_OFF] == 4
    assert w.state[2, S.ST_OFF_TIME] == pytest.approx(0.1, abs=1e-6)


def test_off_course_invalidates_the_lap():
    w = World("oval", "alfa_romeo_4c", "sport_medium", num_cars=1)
    w.reset(s=600, speed=20)
    _drive(w, 20)
    assert w.state[0, S.ST_TIMING] == 1 and w.state[0, S.ST_LAP_VALID] == 1
    w.state[0, S.ST_Y] += 9.0 * 1.0  # onto the grass beside the first straight (left side)
    w.relocate()
    w.step(0.0, 0.0, 0.0)
    assert w.state[0, S.ST_LAP_VALID] == 0
    w.state[0, S.ST_Y] -= 9.0
    w.relocate()
    _drive(w, 700)
    assert w.laps[0][0].valid is False
    assert w.laps[0][1].valid is True
