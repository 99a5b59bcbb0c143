"""Bad input is a clear error (issue 17, part 3): each case checks the message, not only the type.

Track files that are empty, a list or not UTF-8; NaN and infinity in numeric options; nothing left
behind in --out by a rejected command; actions that are not actions; CSV tracks too tight to drive.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from pixelracer.cli import build_parser, main
from pixelracer.env import RacingEnv, RacingVectorEnv
from pixelracer.sim.car import load_car
from pixelracer.sim.errors import DataFileError
from pixelracer.sim.track import Track
from pixelracer.train.config import TrainConfig, _type_of

OVAL_YAML = Path(__file__).resolve().parents[1] / "pixelracer" / "sim" / "data" / "tracks" / "oval.yaml"


# ---------------------------------------------------------------- track and car files
@pytest.mark.parametrize("content, expected", [
    (b"", "the file is empty; expected a YAML mapping of track fields"),
    (b"# only a comment\n", "the file is empty; expected a YAML mapping of track fields"),
    (b"- straight: 100\n- arc: {radius: 50, length: 100}\n", "the top level is a list; expected a YAML mapping"),
    (b"just a sentence\n", "the top level is a str; expected a YAML mapping"),
    (b"name: caf\xe9\nwidth: {left: 5, right: 5}\n", "not UTF-8 text"),
])
def test_malformed_track_yaml_names_the_file_and_what_was_expected(tmp_path, content, expected):
    path = tmp_path / "bad.yaml"
    path.write_bytes(content)
    with pytest.raises(ValueError) as info:
        Track.from_file(path)
    assert isinstance(info.value, DataFileError)
    msg = str(info.value)
    assert msg.startswith(f"{path}: ") and expected in msg, msg
    assert "docs/tracks.md" in msg


def test_malformed_track_yaml_is_one_line_through_the_cli(tmp_path, capsys):
    path = tmp_path / "empty.yaml"
    path.write_bytes(b"")
    out = tmp_path / "frame.png"
    assert main(["render", "--track", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"pixelracer render: error: {path}: field '<root>': the file is empty" in err
    assert not out.exists()


def test_car_yaml_that_is_not_utf8_names_the_file(tmp_path):
    path = tmp_path / "car.yaml"
    path.write_bytes(b"full_name: Citro\xebn\n")
    with pytest.raises(DataFileError, match=r"car\.yaml: field '<file>': not UTF-8 text"):
        load_car(str(path))


# ---------------------------------------------------------------- NaN and infinity in options
FLOAT_FIELDS = [f.name for f in dataclasses.fields(TrainConfig) if _type_of(f) is float]


def test_every_float_field_of_train_config_is_checked():
    assert {"hours", "utd", "replay_gb", "w_wall", "actor_lr", "eval_max_lap_s"} <= set(FLOAT_FIELDS)


@pytest.mark.parametrize("name", FLOAT_FIELDS)
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_train_config_rejects_nan_and_infinity(name, value):
    flag = "--" + name.replace("_", "-")
    with pytest.raises(ValueError, match=rf"^{name} \({flag}\) must be a finite number, got {value}$"):
        TrainConfig(**{name: value})


@pytest.mark.parametrize("text", ["nan", "inf"])
def test_train_hours_nan_or_inf_is_rejected_before_anything_is_written(tmp_path, capsys, text):
    out = tmp_path / "run"
    assert main(["train", "--hours", text, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"pixelracer train: error: hours (--hours) must be a finite number, got {float(text)}" in err
    assert not out.exists()


@pytest.mark.parametrize("argv", [
    ["eval", "--checkpoint", "x.pt", "--max-lap-s", "nan"],
    ["reference", "--speed-factor", "inf"],
    ["render", "--out", "x.png", "--s", "nan"],
    ["render", "--out", "x.png", "--offset", "inf"],
    ["render", "--out", "x.png", "--heading=-inf"],
    ["video", "--seconds", "inf"],
    ["bench", "sim", "--seconds", "nan"],
    ["bench", "env", "--seconds", "inf"],
    ["bench", "render", "--seconds", "nan"],
    ["bench", "learner", "--seconds", "inf"],
    ["bench", "distributed", "--utd", "nan"],
])
def test_other_commands_reject_nan_and_infinity(capsys, argv):
    with pytest.raises(SystemExit) as info:
        build_parser().parse_args(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    flag = next(a for a in argv if a.startswith("--") and a not in ("--checkpoint", "--out")).split("=")[0]
    assert f"argument {flag}: must be a finite number" in err, err


def test_durations_must_be_positive(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["video", "--seconds", "0"])
    assert "argument --seconds: must be a finite number > 0, got '0'" in capsys.readouterr().err


@pytest.mark.parametrize("kwargs, name", [({"episode_seconds": math.nan}, "episode_seconds"),
                                          ({"stuck_seconds": math.inf}, "stuck_seconds"),
                                          ({"max_launch_speed_kmh": math.nan}, "max_launch_speed_kmh")])
def test_env_config_rejects_nan_and_infinity(kwargs, name):
    with pytest.raises(ValueError, match=rf"^{name} must be a finite number, got {list(kwargs.values())[0]}$"):
        RacingEnv(scenario="monza", track="oval", image=False, **kwargs)


def test_env_reward_weights_reject_nan():
    from pixelracer.env import EnvConfig, RewardConfig
    with pytest.raises(ValueError, match=r"^reward\.w_wall must be a finite number, got nan$"):
        EnvConfig(reward=RewardConfig(w_wall=math.nan))


# ---------------------------------------------------------------- nothing written by a rejected command
@pytest.fixture
def keep_torch_threads():
    """`train` sets torch's thread count (--threads 1 here); put it back for the tests after."""
    import torch
    before = torch.get_num_threads()
    yield
    torch.set_num_threads(before)


def test_rejected_train_leaves_no_run_folder(tmp_path, capsys, keep_torch_threads):
    out = tmp_path / "run"
    # passes the config's checks, fails when the env is built (after the run folder used to be made)
    assert main(["train", "--agent", "privileged", "--track", "nowhere", "--threads", "1", "--out", str(out)]) == 2
    assert "unknown track 'nowhere'" in capsys.readouterr().err
    assert not out.exists()


def test_train_with_a_replay_too_big_for_memory_leaves_no_run_folder(tmp_path, capsys, keep_torch_threads):
    out = tmp_path / "big"
    assert main(["train", "--track", "oval", "--agent", "privileged", "--replay-capacity", "2000000000",
                 "--threads", "1", "--no-progress", "--out", str(out)]) == 2
    assert "RAM is available" in capsys.readouterr().err
    assert not out.exists()


def test_rejected_train_on_a_missing_gpu_leaves_no_run_folder(tmp_path, capsys, keep_torch_threads):
    import torch
    if torch.cuda.is_available():
        pytest.skip("a CUDA device is available")
    out = tmp_path / "run"
    assert main(["train", "--agent", "privileged", "--device", "cuda", "--threads", "1", "--out", str(out)]) == 2
    assert "no CUDA device" in capsys.readouterr().err
    assert not out.exists()


def test_train_out_that_is_a_file_is_a_clear_error(tmp_path, capsys):
    out = tmp_path / "run"
    out.write_text("not a folder")
    assert main(["train", "--agent", "privileged", "--threads", "1", "--out", str(out)]) == 2
    assert f"--out {str(out)!r} is a file, not a run folder" in capsys.readouterr().err


def test_rejected_video_writes_no_file(tmp_path, capsys):
    out, frames = tmp_path / "lap.gif", tmp_path / "frames"
    assert main(["video", "--scenario", "nowhere", "--out", str(out), "--frames-dir", str(frames)]) == 2
    assert "unknown scenario 'nowhere'" in capsys.readouterr().err
    assert not out.exists() and not frames.exists()
    assert main(["video", "--out", str(tmp_path / "lap.avi")]) == 2
    assert "--out must end in .mp4 or .gif, got 'lap.avi'" in capsys.readouterr().err
    missing = tmp_path / "no_such_folder" / "lap.gif"
    assert main(["video", "--out", str(missing)]) == 2
    assert f"the folder {str(missing.parent)!r} does not exist" in capsys.readouterr().err


def test_reference_plot_path_is_checked_before_the_computation(tmp_path, capsys):
    assert main(["reference", "--scenario", "nowhere", "--plot", str(tmp_path / "line.xyz")]) == 2
    assert "unknown image format '.xyz'; allowed: " in capsys.readouterr().err     # not the scenario error
    missing = tmp_path / "no_such_folder" / "line.png"
    assert main(["reference", "--scenario", "nowhere", "--plot", str(missing)]) == 2
    assert f"the folder {str(missing.parent)!r} does not exist" in capsys.readouterr().err


# ---------------------------------------------------------------- actions
ACTION_TEXT = "an action must be a float array of shape (2,): delta steering"


@pytest.fixture(scope="module")
def oval_env():
    env = RacingEnv(scenario="monza", track="oval", image=False)
    env.reset(seed=0)
    return env


@pytest.mark.parametrize("action, got", [
    ("left", "got 'left' (a str)"),
    (None, "got None (a NoneType)"),
    ({"steer": 0.1}, "got {'steer': 0.1} (a dict)"),
    (np.zeros(3), "got an array of shape (3,) and dtype float64"),
    ([[0.0, 1.0]], "got [[0.0, 1.0]] (a list, shape (1, 2))"),
    (0.5, "got 0.5 (a float)"),
    ([np.nan, 0.0], "got NaN or infinite values in [nan, 0.0] (a list, shape (2,))"),
])
def test_a_bad_action_says_what_an_action_is(oval_env, action, got):
    with pytest.raises(ValueError) as info:
        oval_env.step(action)
    msg = str(info.value)
    assert msg.startswith(ACTION_TEXT), msg
    assert "throttle if > 0, brake if < 0" in msg and "in [-1, 1]" in msg
    assert msg.endswith(got), msg
    assert "could not convert" not in msg


def test_a_bad_batch_of_actions_says_what_the_vector_env_wants():
    vec = RacingVectorEnv(4, scenario="monza", track="oval", image=False)
    vec.reset(seed=0)
    want = "the actions of 4 cars must be a float array of shape (4, 2), one action per car: delta steering"
    for actions, got in (("left", "got 'left' (a str)"), (np.zeros(2), "got an array of shape (2,)"),
                         (np.zeros((4, 3)), "got an array of shape (4, 3)")):
        with pytest.raises(ValueError) as info:
            vec.step(actions)
        assert str(info.value).startswith(want) and got in str(info.value), str(info.value)
    vec.step(np.zeros((4, 2)))   # and a good batch still steps


# ---------------------------------------------------------------- tracks too tight to drive
def _write_csv(path: Path, xy: np.ndarray, w_right: float, w_left: float) -> Path:
    rows = np.c_[xy, np.full(len(xy), w_right), np.full(len(xy), w_left)]
    np.savetxt(path, rows, delimiter=",", header="x_m,y_m,w_tr_right_m,w_tr_left_m", fmt="%.6f")
    return path


def _circle(radius: float, n: int) -> np.ndarray:
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    return np.c_[radius * np.cos(a), radius * np.sin(a)]


def test_a_loop_tighter_than_its_half_width_is_rejected(tmp_path):
    path = _write_csv(tmp_path / "loop.csv", _circle(3.0, 24), 5.0, 5.0)   # 3 m radius, 5 m each side
    with pytest.raises(ValueError) as info:
        Track.from_csv(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: ") and "cannot be driven at" in msg and "m along the lap" in msg
    assert "the turn radius there is 3.0 m, smaller than the 5.0 m half-width on the inside of the bend (left)" in msg


def test_the_same_loop_narrower_than_its_radius_loads(tmp_path):
    path = _write_csv(tmp_path / "loop.csv", _circle(3.0, 24), 2.5, 2.5)
    assert Track.from_csv(path).length == pytest.approx(2 * math.pi * 3.0, rel=0.01)


def _rounded_rectangle(radii: tuple[float, float, float, float], a: float = 100.0, b: float = 40.0) -> np.ndarray:
    """Counter-clockwise points about 1 m apart from (a/2, 0), the corners (a, 0), (a, b), (0, b),
    (0, 0) rounded by arcs of these radii."""
    corners = [((a, 0.0), 0.0), ((a, b), 0.5 * math.pi), ((0.0, b), math.pi), ((0.0, 0.0), 1.5 * math.pi)]
    pts: list[tuple[float, float]] = []
    x, y = a / 2.0, 0.0
    for ((cx, cy), h), r in zip(corners, radii):
        dx, dy = math.cos(h), math.sin(h)                        # heading on the straight into the corner
        ex, ey = cx - r * dx, cy - r * dy                        # where the straight meets the arc
        n = max(1, int(math.hypot(ex - x, ey - y)))
        pts += [(x + (ex - x) * t / n, y + (ey - y) * t / n) for t in range(n)]
        ox, oy = ex - r * dy, ey + r * dx                        # the arc's centre, to the left
        m = max(2, int(0.5 * math.pi * r))
        pts += [(ox + r * math.sin(h + 0.5 * math.pi * t / m), oy - r * math.cos(h + 0.5 * math.pi * t / m))
                for t in range(m)]
        x, y = ox + r * dx, oy + r * dy                          # the arc's end
    n = max(1, int(abs(a / 2.0 - x)))
    pts += [(x + (a / 2.0 - x) * t / n, 0.0) for t in range(n)]  # back to the start
    return np.array(pts)


def test_one_tight_hairpin_is_reported_where_it_is(tmp_path):
    xy = _rounded_rectangle((15.0, 15.0, 15.0, 3.0))
    seg = np.linalg.norm(np.diff(np.vstack([xy, xy[:1]]), axis=0), axis=1)
    s = np.r_[0.0, np.cumsum(seg)][:-1]
    corner = s[np.argmin(np.linalg.norm(xy - np.array([3.0 - 3.0 * math.sqrt(0.5), 3.0 - 3.0 * math.sqrt(0.5)]),
                                        axis=1))]
    path = _write_csv(tmp_path / "hairpin.csv", xy, 5.0, 5.0)
    with pytest.raises(DataFileError) as info:
        Track.from_csv(path)
    msg = str(info.value)
    at = float(msg.split("cannot be driven at ")[1].split(" m along the lap")[0])
    assert abs(at - corner) < 4.0, (at, corner, msg)
    radius = float(msg.split("the turn radius there is ")[1].split(" m")[0])
    assert 2.0 < radius < 4.0 and "5.0 m half-width on the inside of the bend (left)" in msg
    # the same corners with 2 m each side drive fine
    assert Track.from_csv(_write_csv(tmp_path / "fine.csv", xy, 2.0, 2.0)).length > 250.0


def test_a_yaml_track_wider_than_its_bends_is_rejected(tmp_path):
    desc = yaml.safe_load(OVAL_YAML.read_text())
    desc["width"] = {"left": 50.0, "right": 6.0}       # the oval's bends have a 45 m radius, to the left
    desc["runoff"] = {"surface": "grass", "width": 10.0}
    desc.pop("curbs")
    path = tmp_path / "wide.yaml"
    path.write_text(yaml.safe_dump(desc))
    with pytest.raises(DataFileError, match=r"field 'layout': cannot be driven at .* the turn radius there is "
                                            r"45\.\d m, smaller than the 50\.0 m half-width .* \(left\)"):
        Track.from_file(path)
