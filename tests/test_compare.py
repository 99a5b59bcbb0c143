"""`pixelracer compare`: the gap along the lap on traces with a known answer, and the command end to end."""
import json

import numpy as np
import pytest
import torch

from pixelracer.analysis.compare import LapTrace, distance_grid, gap_traces, lap_from_flying, segment_times
from pixelracer.env.flying_lap import FlyingLapResult
from pixelracer.cli import main

torch.set_num_threads(1)

ORACLE = ["--track", "oval", "--car", "alfa_romeo_4c", "--tyre", "sport_medium", "--condition", "day_clear"]


def _trace(label, length, speed, slow=None, factor=1.0):
    """A lap at constant speed, `factor` times slower (time per metre) on the segment `slow`."""
    d = np.arange(1.0, length, 1.0)
    dt = np.full(len(d), 1.0 / speed)
    if slow is not None:
        mids = d - 0.5
        dt[(mids >= slow[0]) & (mids < slow[1])] *= factor
    t = np.cumsum(dt)
    lap = float(t[-1] + (length - d[-1]) / speed)
    zeros = np.zeros(len(d))
    return LapTrace(label, "synthetic", d, t, np.full(len(d), speed), d, zeros, lap, True, length)


def test_gap_grows_only_where_the_driver_is_slower():
    length, v = 1000.0, 50.0
    a = _trace("A", length, v)
    b = _trace("B", length, v, slow=(300.0, 500.0), factor=1.1)      # 10 % slower on 300-500 m only
    grid = distance_grid(length, 5.0)
    gap = gap_traces([a, b], grid)
    assert np.allclose(gap[0], 0.0)
    expected = 0.1 * np.clip(grid - 300.0, 0.0, 200.0) / v             # 0 before, 0.4 s after
    assert np.allclose(gap[1], expected, atol=1e-9)
    assert gap[1][-1] == pytest.approx(0.4)
    assert b.lap_s - a.lap_s == pytest.approx(0.4)
    seg = segment_times([a, b], [0.0, 300.0, 500.0, 1000.0])
    assert np.allclose(seg[1] - seg[0], [0.0, 0.4, 0.0], atol=1e-9)
    assert np.allclose(seg[0], [6.0, 4.0, 10.0])


def test_incomplete_lap_has_no_time_past_its_reach():
    tr = _trace("A", 1000.0, 50.0)
    part = LapTrace("P", "synthetic", tr.d[:400], tr.t[:400], tr.v[:400], tr.x[:400], tr.y[:400], None, False, 1000.0)
    t = part.time_at(np.array([0.0, 200.0, 399.0, 600.0]))
    assert t[:3] == pytest.approx([0.0, 4.0, 7.98]) and np.isnan(t[3])


def test_time_with_two_tyres_off_counts_the_timed_lap_only():
    """A run-up of 10 steps, then a 100 m lap of 20 steps: 3 steps of the lap with two tyres off (and 4 of
    the run-up, which do not count), 2 with one."""
    s = np.r_[np.linspace(60.0, 99.0, 10), np.linspace(1.0, 99.0, 20)]
    tyres = np.zeros(30, dtype=int)
    tyres[[2, 3, 4, 5]] = 2                       # in the run-up
    tyres[[12, 13]] = 1
    tyres[[15, 16]] = 2
    tyres[20] = 3
    trace = {"t": 0.1 * np.arange(1, 31), "s": s, "n": np.zeros(30), "speed": np.full(30, 50.0), "x": s,
             "y": np.zeros(30), "lap": np.r_[np.zeros(29, dtype=int), 1], "tyres_off": tyres}
    res = FlyingLapResult(lap_times=[2.0], valid=[True], sector_times=[[]], off_course_s=[0.0], wall_s=[0.0],
                          completed=True, elapsed_s=3.0, trace=trace, stop={"reason": "laps done"})
    lap = lap_from_flying(res, 100.0, "x", "checkpoint")
    assert lap.meta["two_tyres_off_s"] == pytest.approx(0.3)


def test_builtin_ai_against_the_reference_on_the_oval(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", "--builtin", "--reference", *ORACLE, "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    data = json.loads((out / "compare.json").read_text())
    assert (out / "compare.png").stat().st_size > 10_000
    ai, ref = data["drivers"]
    assert (ai["label"], ref["label"]) == ("built-in AI", "reference lap") and data["first_driver"] == "built-in AI"
    assert ai["valid"] and ref["valid"] and ai["lap_s"] > ref["lap_s"] > 15.0
    assert ai["two_tyres_off_s"] is not None and 0.0 <= ai["two_tyres_off_s"] <= ai["lap_s"]
    assert ref["lap_s"] == pytest.approx(data["reference_lap_s"], abs=1e-3)
    gap = np.array(data["traces"]["reference lap"]["gap_s"], dtype=float)
    grid = np.array(data["grid"]["distance_m"])
    assert grid[0] == 0.0 and grid[-1] == pytest.approx(data["track_length_m"], abs=0.1)
    assert len(gap) == len(grid) and gap[0] == 0.0
    assert gap[-1] == pytest.approx(ref["lap_s"] - ai["lap_s"], abs=2e-3)    # the gap at the finish is the lap-time difference
    assert np.allclose(data["traces"]["built-in AI"]["gap_s"], 0.0)
    # the sectors add up to the lap, per driver, and their deltas to the gap
    sectors = data["sectors"]
    for d in (ai, ref):
        assert sum(s["time_s"][d["label"]] for s in sectors) == pytest.approx(d["lap_s"], abs=3e-3)
    assert sum(s["delta_s"]["reference lap"] for s in sectors) == pytest.approx(gap[-1], abs=3e-3)
    assert 2 <= len(data["sections"]) <= 3
    assert "traces" not in summary and summary["drivers"][0]["lap_s"] == ai["lap_s"]
    # given sections are used as given; drivers keep their command-line order
    assert main(["compare", "--reference", "--builtin", *ORACLE, "--sections", "100-250", "--out", str(out)]) == 0
    data = json.loads((out / "compare.json").read_text())
    assert [s["from_m"] for s in data["sections"]] == [100.0] and data["first_driver"] == "reference lap"
    assert not list(out.glob("*.tmp*"))


def test_compare_refuses_bad_input(tmp_path, capsys):
    assert main(["compare", "--builtin", *ORACLE, "--out", str(tmp_path)]) == 2
    assert "two or more drivers" in capsys.readouterr().err
    assert main(["compare", "--builtin", "--reference", *ORACLE, "--sections", "300-100", "--out", str(tmp_path)]) == 2
    assert "FROM must be smaller" in capsys.readouterr().err


@pytest.fixture(scope="module")
def tiny_checkpoint(tmp_path_factory):
    from pixelracer.train import TrainConfig, train
    out = tmp_path_factory.mktemp("compare") / "run"
    cfg = TrainConfig(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear",
                      agent="privileged", epochs=1, grad_steps_per_epoch=20, warmup_steps=300, num_envs=2,
                      batch_size=32, eval_laps=0, threads=1, replay_capacity=20_000, progress=False, out=str(out))
    return train(cfg)["checkpoint"]


def test_a_checkpoint_against_the_reference_and_a_stored_lap(tiny_checkpoint, tmp_path, capsys):
    from pixelracer.analysis.lapstore import LapRecord, LapStore
    from pixelracer.reference import compute_reference
    from pixelracer.analysis.compare import reference_trace
    # a stored lap: the reference lap 5 % slower everywhere, recorded with its trajectory
    ref = reference_trace(compute_reference("oval", "alfa_romeo_4c", "sport_medium"))
    db = tmp_path / "laps.sqlite"
    with LapStore(db) as store:
        lap_id = store.add_lap(LapRecord(driver_kind="human", driver_name="alice", track="oval", car="alfa_romeo_4c",
                                         tyre="sport_medium", lap_time_s=ref.lap_s * 1.05, valid=True,
                                         trajectory={"t": ref.t * 1.05, "s": ref.d, "x": ref.x, "y": ref.y,
                                                     "speed": ref.v / 1.05}))
    out = tmp_path / "cmp"
    assert main(["compare", "--reference", "--checkpoint", tiny_checkpoint, "--lap", str(lap_id), "--db", str(db),
                 "--max-lap-s", "20", "--out", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    labels = [d["label"] for d in data["drivers"]]
    assert labels == ["reference lap", "run/last", f"lap {lap_id}: alice"]
    assert data["task"]["track"] == "oval" and data["task"]["scenario"] is None
    policy = data["drivers"][1]
    assert policy["kind"] == "checkpoint" and policy["variant"] == "privileged"
    assert policy["completed"] == (policy["lap_s"] is not None)
    stored = json.loads((out / "compare.json").read_text())
    gap = np.array(stored["traces"][labels[2]]["gap_s"], dtype=float)
    t_ref = np.array(stored["traces"]["reference lap"]["time_s"], dtype=float)
    assert np.allclose(gap, 0.05 * t_ref, atol=2e-3)               # 5 % slower everywhere: the gap is 5 % of the time
    assert data["drivers"][2]["gap_to_first_s"] == pytest.approx(0.05 * ref.lap_s, abs=2e-3)
    assert (out / "compare.png").exists()
    # a checkpoint drives its own task
    assert main(["compare", "--checkpoint", tiny_checkpoint, "--reference", "--track", "monza",
                 "--out", str(tmp_path / "x")]) == 2
    assert "trained on" in capsys.readouterr().err


def test_a_first_driver_that_does_not_finish_still_gets_its_plot(tiny_checkpoint, tmp_path, capsys):
    """Segments past the first driver's reach have no delta for the others: shown as times only."""
    out = tmp_path / "cmp"
    assert main(["compare", "--checkpoint", tiny_checkpoint, "--reference", "--max-lap-s", "3",
                 "--out", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    first = data["drivers"][0]
    assert not first["completed"] and first["lap_s"] is None       # 3 s is far too short for an oval lap
    late = [s for s in data["segments"] if s["time_s"]["run/last"] is None]
    assert late and all(s["delta_s"]["reference lap"] is None and s["time_s"]["reference lap"] > 0 for s in late)
    assert (out / "compare.png").stat().st_size > 10_000
