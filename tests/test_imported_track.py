"""A user's own track, imported from a racetrack-database CSV, driven end to end (issue 17, part 2).

Every test runs on a small track written here: a counter-clockwise rounded rectangle of about
1.8 km, 11 m wide, with the start/finish line far enough down its long straight that the
flying-lap run-up (300 m) lies on the straight. Reference lap, built-in AI with practice, a
rendered frame, a video, a short training run and its evaluation, all by file path (and a few by
`Track` object), and a config that records the track by absolute path.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from pixelracer.cli import main
from pixelracer.env import EnvConfig, RacingEnv
from pixelracer.reference import DriverConfig, compute_reference, run_builtin_ai
from pixelracer.reference.reference import practice_result
from pixelracer.sim import DataFileError, Track, load_track
from pixelracer.train import TrainConfig
from pixelracer.train.checkpoint import env_config_from_checkpoint

CAR, TYRE = "alfa_romeo_4c", "sport_medium"
TASK = ["--car", CAR, "--tyre", TYRE]


def rounded_rectangle(long_m: float = 600.0, short_m: float = 100.0, radius: float = 60.0, start_m: float = 450.0,
                      half_width: float = 5.5, step_m: float = 5.0) -> np.ndarray:
    """racetrack-database rows (x_m, y_m, w_tr_right_m, w_tr_left_m) of a counter-clockwise rounded
    rectangle, the first point `start_m` along the bottom straight (driving towards +x)."""
    hx, hy = long_m / 2, short_m / 2

    def line(p0, p1):
        n = max(1, int(np.ceil(np.hypot(p1[0] - p0[0], p1[1] - p0[1]) / step_m)))
        return [(p0[0] + (p1[0] - p0[0]) * k / n, p0[1] + (p1[1] - p0[1]) * k / n) for k in range(n)]

    def arc(cx, cy, a0):
        n = max(1, int(np.ceil(radius * np.pi / 2 / step_m)))
        return [(cx + radius * np.cos(a0 + np.pi / 2 * k / n), cy + radius * np.sin(a0 + np.pi / 2 * k / n))
                for k in range(n)]

    x0, y0 = -hx + start_m, -hy - radius
    pts = (line((x0, y0), (hx, y0)) + arc(hx, -hy, -np.pi / 2) + line((hx + radius, -hy), (hx + radius, hy))
           + arc(hx, hy, 0.0) + line((hx, hy + radius), (-hx, hy + radius)) + arc(-hx, hy, np.pi / 2)
           + line((-hx - radius, hy), (-hx - radius, -hy)) + arc(-hx, -hy, np.pi) + line((-hx, y0), (x0, y0)))
    xy = np.array(pts)
    return np.c_[xy, np.full(len(xy), half_width), np.full(len(xy), half_width)]


@pytest.fixture(scope="module")
def track_csv(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("tracks") / "Testring.csv"
    np.savetxt(path, rounded_rectangle(), delimiter=",", header="x_m,y_m,w_tr_right_m,w_tr_left_m", fmt="%.3f")
    return path


def _cfg(track, **kw) -> EnvConfig:
    return EnvConfig(scenario=None, track=track, car=CAR, tyre=TYRE, condition="day_clear", image=False, **kw)


def test_the_test_track_is_what_it_should_be(track_csv):
    track = load_track(str(track_csv))
    assert track.name == "Testring" and not track.clockwise
    assert 1700 < track.length < 1850
    assert track.origin == str(track_csv.resolve())


def test_a_config_records_the_track_file_by_absolute_path(track_csv, tmp_path, monkeypatch):
    monkeypatch.chdir(track_csv.parent)
    cfg = _cfg("Testring.csv")                                 # relative to the working directory now
    assert cfg.track == str(track_csv.resolve())
    saved = json.loads(json.dumps({"env_config": cfg.to_dict()}))  # as a checkpoint's config keeps it
    monkeypatch.chdir(tmp_path)                                # ... loaded from elsewhere
    again = env_config_from_checkpoint(saved)
    assert again == cfg
    env = RacingEnv(again)
    env.reset(seed=0)
    assert env.core.track.length == pytest.approx(load_track(str(track_csv)).length)
    moved = tmp_path / "moved.csv"
    shutil.copy(track_csv, moved)
    saved_moved = json.loads(json.dumps({"env_config": _cfg(str(moved)).to_dict()}))
    moved.unlink()
    with pytest.raises(DataFileError, match=r"moved\.csv: field '<file>': track file not found"):
        env_config_from_checkpoint(saved_moved)


def test_a_yaml_track_file_works_like_a_name(tmp_path, monkeypatch):
    shipped = load_track("oval")
    mine = tmp_path / "my_oval.yaml"
    shutil.copy(Path(__file__).resolve().parents[1] / "pixelracer" / "sim" / "data" / "tracks" / "oval.yaml", mine)
    monkeypatch.chdir(tmp_path)
    cfg = _cfg("my_oval.yaml")
    assert cfg.track == str(mine.resolve())
    env = RacingEnv(cfg)
    env.reset(seed=0)
    assert env.core.track.origin == str(mine.resolve())
    assert env.core.track.length == pytest.approx(shipped.length)


def test_track_objects_are_taken_where_a_track_is(track_csv):
    from_file = Track.from_csv(track_csv)                      # the loader's defaults: recorded by its file
    assert _cfg(from_file).track == str(track_csv.resolve())
    gravel = Track.from_csv(track_csv, runoff="gravel")        # other options: only the object describes it
    cfg = _cfg(gravel)
    assert cfg.track is gravel
    with pytest.raises(ValueError, match="built in memory and cannot be saved"):
        cfg.to_dict()
    res = run_builtin_ai(compute_reference(gravel, CAR, TYRE), laps=1)
    assert res.completed and res.valid == [True]


def test_reference_and_builtin_ai_with_practice_from_the_command_line(track_csv, capsys):
    rc = main(["reference", "--track", str(track_csv), *TASK, "--laps", "2", "--practice-runs", "3", "--json"])
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    assert data["track"] == "Testring" and 1700 < data["track_length_m"] < 1850
    assert 35.0 < data["reference_lap_s"] < 60.0
    assert data["builtin_ai_completed"] and data["builtin_ai_valid_laps"] == [True, True]
    assert 0.0 < data["builtin_ai_gap_pct"] < 15.0
    assert data["builtin_ai_practice"]["runs"] >= 1 and data["builtin_ai_practice"]["clean"]


def test_practice_makes_an_over_fast_builtin_ai_lap_cleanly(track_csv):
    """Over the profile (speed factor 1.1) the AI needs practice; the env rebuilt for the practice
    runs is on the imported track (this failed with "unknown track 'Testring'")."""
    ref = compute_reference(str(track_csv), CAR, TYRE)
    cfg = DriverConfig(speed_factor=1.1, practice_runs=8)
    res = run_builtin_ai(ref, laps=2, config=cfg)
    practice = practice_result(ref, cfg)
    assert practice.clean and practice.local_factor.min() < 1.0
    assert res.completed and res.valid == [True, True]
    assert min(res.lap_times) > ref.lap_time


def test_render_a_frame_of_the_imported_track(track_csv, tmp_path, capsys):
    from PIL import Image
    out = tmp_path / "frame.png"
    assert main(["render", "--track", str(track_csv), "--s", "100", "--size", "64", "--out", str(out)]) == 0
    assert "Testring" in capsys.readouterr().out
    img = np.asarray(Image.open(out).convert("RGB")).astype(float)
    assert img.shape == (64, 64, 3)
    top, bottom = img[:16].mean(axis=(0, 1)), img[-16:].mean(axis=(0, 1))
    assert img.std() > 10.0                                    # not a blank frame
    assert np.abs(top - bottom).sum() > 30.0                   # sky above, road and grass below
    road = img[-16:, 24:40]                                    # straight ahead, low in the frame: asphalt grey
    assert np.ptp(road.mean(axis=(0, 1))) < 25.0


def test_video_of_the_builtin_ai_on_the_imported_track(track_csv, tmp_path):
    from PIL import Image
    out = tmp_path / "lap.gif"
    assert main(["video", "--track", str(track_csv), "--driver", "builtin", "--seconds", "1", "--size", "64",
                 "--out", str(out)]) == 0
    assert Image.open(out).n_frames == 10


def test_train_and_evaluate_on_the_imported_track(track_csv, tmp_path, monkeypatch, capsys):
    from pixelracer.train.loop import train
    run = tmp_path / "run"
    cfg = TrainConfig(scenario=None, track=str(track_csv), car=CAR, tyre=TYRE, condition="day_clear",
                      agent="privileged", epochs=1, grad_steps_per_epoch=50, warmup_steps=500, warmup_driver="builtin",
                      num_envs=4, eval_laps=1, threads=1, progress=False, out=str(run))
    summary = train(cfg)
    assert summary["epochs"] == 1 and summary["grad_steps"] == 50
    saved = json.loads((run / "config.json").read_text())
    assert saved["env_config"]["track"] == str(track_csv.resolve())
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    capsys.readouterr()
    assert main(["eval", "--checkpoint", str(run / "last.pt"), "--laps", "1", "--no-store", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["task"]["track"] == str(track_csv.resolve())
    assert data["cars"] == 1 and data["progress_m"] > 100.0      # it drove on the imported track
    assert data["reference"]["available"] and 35.0 < data["reference"]["reference_lap_s"] < 60.0


def test_a_missing_track_file_is_a_clear_error(tmp_path, capsys):
    gone = tmp_path / "gone.csv"
    assert main(["render", "--track", str(gone), "--out", str(tmp_path / "x.png")]) == 2
    assert f"{gone}: field '<file>': track file not found" in capsys.readouterr().err
    assert main(["reference", "--track", str(gone), "--no-ai"]) == 2
    assert "track file not found" in capsys.readouterr().err
    with pytest.raises(DataFileError, match="track file not found"):
        _cfg(str(gone))
