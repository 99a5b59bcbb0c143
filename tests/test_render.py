"""The ego-camera renderer: shapes, determinism and pixel-level sanity of the 64x64 view."""
from __future__ import annotations

import numpy as np
import pytest

from pixelracer.render import CONDITIONS, Renderer
from pixelracer.sim import Track
from pixelracer.sim.track import load_track


def hilly_track() -> Track:
    """A 977 m loop with a 30 m climb, a banked hairpin, walls on one straight and a tunnel."""
    desc = {
        "name": "hilly_test",
        "layout": [
            {"straight": 300}, {"arc": {"radius": 60, "angle": 180, "dir": "left"}},
            {"straight": 300}, {"arc": {"radius": 60, "angle": 180, "dir": "left"}},
        ],
        "width": {"left": 6.0, "right": 6.0},
        "elevation": [[0, 0.0], [150, 8.0], [300, 30.0], [490, 32.0], [700, 12.0], [900, 2.0]],
        "banking": [[0, 0.0], [310, 0.0], [395, 8.0], [480, 0.0]],
        "curbs": [{"from": 300, "to": 490, "side": "both", "width": 1.2}],
        "runoff": {"surface": "grass", "width": 12.0},
        "walls": [{"from": 40, "to": 200, "side": "both", "offset": 1.5}],
        "tunnels": [{"from": 120, "to": 180}],
        "scenery": {"grandstands": [{"from": 0, "to": 40, "side": "right"}],
                    "barriers": [{"from": 40, "to": 110, "side": "left", "type": "concrete", "height": 4.0}]},
    }
    return Track.from_description(desc, "<hilly_test>")


@pytest.fixture(scope="module")
def oval():
    return load_track("oval")


@pytest.fixture(scope="module")
def hilly():
    return hilly_track()


@pytest.fixture(scope="module")
def day(oval):
    return Renderer(oval, "day_clear", 64)


def test_shapes_and_dtypes(oval, day):
    img = day.render_at(np.array([10.0, 100.0, 300.0]))
    assert img.shape == (3, 64, 64, 3) and img.dtype == np.uint8
    for size, shape in ((32, (32, 32)), (256, (256, 256)), ((48, 80), (48, 80))):
        r = Renderer(oval, "day_clear", size)
        out = r.render_at(50.0)
        assert out.shape == (1, *shape, 3) and out.dtype == np.uint8
    # render() with explicit poses, single car
    x, y, z, yaw, pitch, roll = day.pose_at(20.0)
    assert day.render(x, y, z, yaw, pitch, roll).shape == (1, 64, 64, 3)


def test_deterministic(oval):
    a = Renderer(oval, "day_cloudy", 64, seed=3).render_at([10.0, 200.0])
    b = Renderer(oval, "day_cloudy", 64, seed=3).render_at([10.0, 200.0])
    assert np.array_equal(a, b)


def test_sky_above_horizon_and_asphalt_ahead(day):
    img = day.render_at(20.0)[0].astype(float)  # straight, flat ground
    top = img[12:16, 2:10]    # upper left: sky (outside the mirror notch)
    bottom = img[56:64, 24:40]  # lower centre: the road just ahead
    assert top[..., 2].mean() > top[..., 0].mean() + 20        # blue sky
    assert top.mean() > bottom.mean()
    road = bottom.reshape(-1, 3)
    assert np.all(np.abs(road[:, 0] - road[:, 1]) < 12) and 50 < road.mean() < 140  # grey asphalt
    # the horizon splits sky from ground near the middle rows
    col = img[:, 4].mean(axis=1)
    assert col[:20].mean() > col[44:].mean()


def test_wall_fills_view_when_facing_it(hilly):
    r = Renderer(hilly, "day_clear", 64, mirror="off")
    # a 4 m concrete wall 1.5 m beyond the left limit (7.5 m from the centre line); face it from 4 m
    x, y, z, yaw, pitch, roll = r.pose_at(80.0, 3.5, np.pi / 2)
    img = r.render(x, y, z, yaw, pitch, roll)[0].astype(float)
    free = r.render_at(80.0)[0].astype(float)
    sky = lambda im: (im[..., 2] > im[..., 0] + 25).mean()
    assert sky(free) > 0.03 and sky(img) < 0.005    # the wall hides the sky
    upper = img[:14].reshape(-1, 3)                  # plain concrete above the painted band
    assert upper.std(axis=0).max() < 20 and 60 < upper.mean() < 220


def test_mirror_on_masked_off(oval):
    on = Renderer(oval, "day_clear", 64, mirror="on")
    masked = Renderer(oval, "day_clear", 64, mirror="masked")
    off = Renderer(oval, "day_clear", 64, mirror="off")
    a, b, c = (r.render_at(30.0)[0] for r in (on, masked, off))
    m = masked.notch_mask
    assert m.any() and m[0, 32] and not m[-1].any()
    assert np.all(b[m] == 0)                       # masked notch is black
    assert np.abs(a[m].astype(int) - b[m]).mean() > 20  # the mirror shows something
    assert np.array_equal(a[~m], b[~m])
    assert np.array_equal(b[~m], c[~m])


def test_night_darker_than_day(oval):
    d = Renderer(oval, "day_clear", 64).render_at([20.0, 300.0]).mean()
    for cond in ("night", "night_clear", "dusk"):
        assert Renderer(oval, cond, 64).render_at([20.0, 300.0]).mean() < 0.7 * d
    for name in ("day_clear", "night_clear", "day_cloudy", "morning", "noon", "evening", "dusk", "night"):
        assert name in CONDITIONS


def test_no_flicker_small_motion(hilly):
    r = Renderer(hilly, "day_cloudy", 64)
    s = 230.0 + np.arange(12) * 0.6  # 36 m/s at 60 Hz
    imgs = r.render_at(s, 1.0).astype(float)
    diffs = np.abs(np.diff(imgs, axis=0)).mean(axis=(1, 2, 3))
    assert diffs.max() < 8.0, diffs
    # a standing car sees exactly the same frame
    assert np.array_equal(r.render_at(230.0), r.render_at(230.0))


def test_elevation_and_banking_show(hilly):
    r = Renderer(hilly, "day_clear", 64, mirror="off")
    # at the foot of the climb the road rises into the view: less sky than on the flat
    climb = r.render_at(20.0)[0].astype(float)  # the 30 m climb ahead
    flat = r.render_at(780.0)[0].astype(float)
    sky = lambda im: (im[..., 2] > im[..., 0] + 25).mean()
    assert sky(climb) < sky(flat)
    # on the banked hairpin the camera rolls with the car: the horizon tilts
    x, y, z, yaw, pitch, roll = r.pose_at(420.0)
    assert abs(roll[0]) > 0.05


def test_bad_condition_and_size(oval):
    with pytest.raises(ValueError, match="allowed"):
        Renderer(oval, "sunny", 64)
    for bad in (0, 3, -64, 100000, (64,), (64, 0), "big", 64.5):
        with pytest.raises(ValueError, match="allowed"):
            Renderer(oval, "day_clear", bad)
    with pytest.raises(ValueError, match="allowed"):
        Renderer(oval, "day_clear", 64, mirror="sometimes")
