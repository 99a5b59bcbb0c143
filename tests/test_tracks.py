"""Shipped tracks: loading, lengths, shape against the public centre lines, elevation, Tokyo's
design rules, the racetrack-database importer and clear errors for malformed files.

The reference centre lines live outside the project (../shared/reference/tracks, LGPL data that
is never committed here); the tests that need them skip when that folder is absent.
"""
from __future__ import annotations

import copy
import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from pixelracer.sim.errors import DataFileError
from pixelracer.sim.track import Track, load_track, track_names

SHARED = Path(__file__).resolve().parents[2] / "shared"
REF_TRACKS = SHARED / "reference" / "tracks"
SHAPE_TOOL = SHARED / "tools" / "track_shape_error.py"

OFFICIAL = {"monza": 5793.0, "spa": 7004.0}
REF_FILE = {"monza": "Monza.csv", "spa": "Spa.csv"}


def _ref_points(name: str) -> np.ndarray | None:
    path = REF_TRACKS / REF_FILE[name]
    if not path.exists():
        return None
    return np.loadtxt(path, delimiter=",", comments="#", ndmin=2)


def _loop_length(xy: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(np.vstack([xy, xy[:1]]), axis=0), axis=1).sum())


def _shape_error_fn():
    if not SHAPE_TOOL.exists():
        pytest.skip(f"{SHAPE_TOOL} not available")
    spec = importlib.util.spec_from_file_location("track_shape_error", SHAPE_TOOL)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.shape_error


# ---------------------------------------------------------------- every track
@pytest.mark.parametrize("name", ["monza", "spa", "tokyo", "oval", "skidpad"])
def test_shipped_track_loads(name):
    assert name in track_names()
    track = load_track(name)
    assert track.length > 0
    pts = track.sample(np.linspace(0.0, track.length, 50, endpoint=False))
    assert pts.shape == (50, 3) and np.all(np.isfinite(pts))
    assert 0 < track.sectors[0] < track.sectors[1] < track.length
    wl, wr = track.width(np.arange(0.0, track.length, 5.0))
    assert np.all(wl > 0) and np.all(wr > 0)


@pytest.mark.parametrize("name", ["monza", "spa", "tokyo"])
def test_scenery_block_present(name):
    scenery = load_track(name).meta["scenery"]
    for key in ("trees", "grandstands", "buildings", "bridges", "gantry"):
        assert key in scenery, key
    assert scenery["gantry"]["s"] == 0


# ---------------------------------------------------------------- Monza and Spa
@pytest.mark.parametrize("name", ["monza", "spa"])
def test_length(name):
    track = load_track(name)
    ref = _ref_points(name)
    target = _loop_length(ref[:, :2]) if ref is not None else OFFICIAL[name]
    assert abs(track.length / target - 1.0) <= 0.005, (track.length, target)
    assert abs(track.length / OFFICIAL[name] - 1.0) <= 0.005


@pytest.mark.parametrize("name", ["monza", "spa"])
def test_shape_matches_reference(name):
    shape_error = _shape_error_fn()
    ref = _ref_points(name)
    if ref is None:
        pytest.skip("reference centre line not available")
    track = load_track(name)
    ours = track.sample(np.arange(0.0, track.length, 5.0))[:, :2]
    err = shape_error(ours, ref[:, :2])
    assert err is not None, "no proper rotation aligns them (mirrored?)"
    length_err, mean_d, max_d = err
    assert abs(length_err) <= 0.005
    assert mean_d <= 10.0, mean_d
    assert max_d <= 30.0, max_d
    # the start line and driving direction are the reference's
    assert np.hypot(*(ours[0] - ref[0, :2])) < 5.0
    t_ref = ref[3, :2] - ref[0, :2]
    t_ours = track.tangent(np.array([0.0]))[0]
    assert np.dot(t_ref / np.linalg.norm(t_ref), t_ours) > 0.99


def test_monza_is_nearly_flat():
    track = load_track("monza")
    zmin, zmax = track.elevation_range
    assert 8.0 <= zmax - zmin <= 16.0
    assert 139.0 <= zmin and zmax <= 154.0
    assert track.clockwise


def test_spa_elevation():
    track = load_track("spa")
    s = np.arange(0.0, track.length, 1.0)
    z, g = track.elevation(s), track.slope(s)
    assert abs(z.min() - 365.6) <= 3.0
    assert abs(z.max() - 467.8) <= 3.0
    assert np.abs(g).max() <= 0.19                      # physically sane grades
    raidillon = (s > 1040) & (s < 1360)
    assert 0.12 <= g[raidillon].max() <= 0.20
    # Eau Rouge: downhill into the dip, a compression at the bottom, then the climb
    vc = track.vertical_curvature(s)
    assert g[(s > 600) & (s < 900)].min() < -0.07
    assert vc[(s > 1000) & (s < 1120)].max() > 0.001
    # the lowest point is at Stavelot, the highest after Les Combes
    assert 4900 < s[np.argmin(z)] < 5400
    assert 2450 < s[np.argmax(z)] < 2900
    assert track.clockwise


# ---------------------------------------------------------------- Tokyo
def test_tokyo_design_rules():
    track = load_track("tokyo")
    assert track.clockwise
    assert 3500.0 <= track.length <= 4500.0
    s = np.arange(0.0, track.length, 1.0)
    wall_l, wall_r = track.walls(s)
    wl, wr = track.width(s)
    assert np.all(wall_l < 50) and np.all(wall_r < 50)   # a wall on both sides everywhere
    gap = wall_l + wall_r
    assert gap.min() >= 8.0 and gap.max() <= 12.0
    assert np.all(wall_l - wl <= 1.0) and np.all(wall_r - wr <= 1.0)
    tunnels = track.meta["tunnels"]
    assert tunnels and all(0 <= t["from"] < t["to"] <= track.length for t in tunnels)
    assert np.abs(track.slope(s)).max() <= 0.05
    zmin, zmax = track.elevation_range
    assert zmax - zmin <= 20.0
    radius = 1.0 / np.maximum(np.abs(track.curvature(s)), 1e-9)
    assert radius.min() >= 60.0                           # no hairpin


# ---------------------------------------------------------------- importer
def test_from_csv_reference_monza():
    path = REF_TRACKS / "Monza.csv"
    if not path.exists():
        pytest.skip("reference Monza.csv not available")
    track = Track.from_csv(path)
    ref = _ref_points("monza")
    assert abs(track.length / _loop_length(ref[:, :2]) - 1.0) < 0.002
    assert track.clockwise
    wl, wr = track.width(np.arange(0.0, track.length, 10.0))
    assert 2.0 < wl.mean() < 8.0 and 2.0 < wr.mean() < 8.0


def test_from_csv_synthetic_circle(tmp_path):
    radius, n = 100.0, 126
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    rows = np.c_[radius * np.cos(a), radius * np.sin(a), np.full(n, 5.0), np.full(n, 6.0)]
    path = tmp_path / "circle.csv"
    np.savetxt(path, rows, delimiter=",", header="x_m,y_m,w_tr_right_m,w_tr_left_m", fmt="%.6f")
    track = Track.from_csv(path)
    assert track.length == pytest.approx(2 * math.pi * radius, rel=2e-3)
    assert not track.clockwise
    s = np.linspace(0.0, track.length, 40, endpoint=False)
    assert np.allclose(track.curvature(s), 1.0 / radius, rtol=0.02)
    wl, wr = track.width(s)
    assert np.allclose(wl, 6.0) and np.allclose(wr, 5.0)
    assert track.name == "circle"


# ---------------------------------------------------------------- malformed files
def _oval_desc() -> dict:
    return copy.deepcopy(yaml.safe_load((Path(__file__).resolve().parents[1] / "pixelracer" / "sim" / "data"
                                         / "tracks" / "oval.yaml").read_text()))


def _expect_error(desc, field_part, tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(desc))
    with pytest.raises(DataFileError) as info:
        Track.from_file(path)
    assert field_part in info.value.field, (info.value.field, str(info.value))
    assert str(path) in str(info.value)
    return info.value


def test_good_oval_desc_loads(tmp_path):
    path = tmp_path / "good.yaml"
    path.write_text(yaml.safe_dump(_oval_desc()))
    assert Track.from_file(path).length > 0


def test_missing_width(tmp_path):
    desc = _oval_desc()
    del desc["width"]
    _expect_error(desc, "width", tmp_path)


def test_negative_width(tmp_path):
    desc = _oval_desc()
    desc["width"] = {"left": 6.0, "right": -1.0}
    _expect_error(desc, "width", tmp_path)
    desc["width"] = [[0, 6.0, 6.0], [100, 6.0, -2.0]]
    _expect_error(desc, "width", tmp_path)


def test_layout_that_does_not_close(tmp_path):
    desc = _oval_desc()
    desc["layout"][4] = {"straight": 250}   # one straight 100 m longer than the other
    err = _expect_error(desc, "layout", tmp_path)
    assert "close" in err.problem


def test_unknown_runoff_surface(tmp_path):
    desc = _oval_desc()
    desc["runoff"] = {"surface": "lava", "width": 10.0}
    err = _expect_error(desc, "runoff.surface", tmp_path)
    assert "gravel" in err.problem
    desc["runoff"] = {"surface": "grass", "width": 10.0,
                      "sections": [{"from": 0, "to": 50, "side": "left", "surface": "sand"}]}
    _expect_error(desc, "runoff.sections.surface", tmp_path)


def test_unknown_piece(tmp_path):
    desc = _oval_desc()
    desc["layout"][0] = {"spiral": 75}
    err = _expect_error(desc, "layout[0]", tmp_path)
    assert "straight" in err.problem


def test_piece_names_are_accepted(tmp_path):
    desc = _oval_desc()
    desc["layout"][0] = {"straight": 75, "name": "front straight"}
    desc["layout"][2] = {"arc": {"radius": 45, "length": 121.37, "dir": "left", "name": "T1"}}
    path = tmp_path / "named.yaml"
    path.write_text(yaml.safe_dump(desc))
    assert Track.from_file(path).length == pytest.approx(Track.from_description(_oval_desc()).length)
