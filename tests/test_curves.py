"""Training curves over seeds (pixelracer.analysis.curves, `pixelracer curves`): the t band, alignment, the CLI."""
import json
import os

import numpy as np
import pytest
from scipy import stats

from pixelracer.analysis.curves import load_history, seed_curve, t_interval
from pixelracer.cli import main


def _entry(epoch, lap, wall=60.0, grad=1000, env=5000):
    return {"epoch": epoch, "wall_s": wall * epoch, "grad_steps": grad * epoch, "env_steps": env * epoch,
            "eval_best_valid_lap_s": lap, "eval_lap_times": [] if lap is None else [lap, lap + 1.0],
            "eval_valid": [] if lap is None else [True, True]}


RUNS = [  # three seeds: one without a valid lap at epoch 1, one that stopped after epoch 2
    [_entry(1, 150.0), _entry(2, 140.0), _entry(3, 130.0)],
    [_entry(1, None, wall=90.0), _entry(2, 144.0, wall=90.0), _entry(3, 128.0, wall=90.0)],
    [_entry(1, 158.0), _entry(2, 139.0)],
]


def _write_runs(root) -> list[str]:
    dirs = []
    for i, hist in enumerate(RUNS):
        d = root / f"seed{i}"
        d.mkdir()
        (d / "history.json").write_text(json.dumps({"epoch": len(hist), "history": hist}))
        dirs.append(str(d))
    return dirs


def test_t_interval_matches_scipy():
    v = [140.0, 144.0, 139.0]
    lo, hi = t_interval(v)
    want = stats.t.interval(0.95, len(v) - 1, loc=np.mean(v), scale=stats.sem(v))
    assert (lo, hi) == (pytest.approx(want[0]), pytest.approx(want[1]))
    half = stats.t.ppf(0.975, 2) * np.std(v, ddof=1) / np.sqrt(3)          # 4.303 s / sqrt(n)
    assert hi - lo == pytest.approx(2 * half)
    assert t_interval([150.0]) is None and t_interval([]) is None


def test_curve_aligns_runs_by_epoch_and_counts_valid_runs():
    pts = seed_curve(RUNS, x="grad")
    assert [p.epoch for p in pts] == [1, 2, 3] and [p.runs for p in pts] == [3, 3, 2]
    assert [p.valid_runs for p in pts] == [2, 3, 2]
    assert pts[0].mean_s == pytest.approx(154.0) and pts[1].mean_s == pytest.approx(141.0)
    assert pts[2].mean_s == pytest.approx(129.0) and pts[2].x == 3000.0
    want = stats.t.interval(0.95, 2, loc=141.0, scale=stats.sem([140.0, 144.0, 139.0]))
    assert (pts[1].ci_low_s, pts[1].ci_high_s) == (pytest.approx(want[0]), pytest.approx(want[1]))
    assert pts[1].std_s == pytest.approx(np.std([140.0, 144.0, 139.0], ddof=1))
    wall = seed_curve(RUNS, x="wall")
    assert wall[0].x == pytest.approx(np.mean([60.0, 90.0, 60.0]))        # the mean over the runs at that epoch
    assert seed_curve(RUNS, x="env")[1].x == 10000.0
    with pytest.raises(ValueError, match="x must be one of"):
        seed_curve(RUNS, x="epochs")


def test_curve_with_one_run_has_no_band():
    pts = seed_curve([RUNS[0]])
    assert all(p.ci_low_s is None and p.valid_runs == 1 for p in pts)
    assert [p.mean_s for p in pts] == [150.0, 140.0, 130.0]


def test_cli_curves(tmp_path, capsys):
    dirs = _write_runs(tmp_path)
    png = tmp_path / "out" / "curves.png"
    png.parent.mkdir()
    assert main(["curves", *dirs, "--out", str(png), "--x", "grad", "--builtin-ai", "120", "--reference", "110",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["x"] == "grad" and out["builtin_ai_s"] == 120.0 and out["reference_s"] == 110.0
    assert [e["valid_runs"] for e in out["epochs"]] == [2, 3, 2]
    assert out["epochs"][1]["mean_s"] == pytest.approx(141.0)
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert json.loads((tmp_path / "out" / "curves.json").read_text()) == out     # the figure's data beside it
    assert sorted(os.listdir(png.parent)) == ["curves.json", "curves.png"]      # no temporary files
    # a history file works as well as its run folder; the text table
    assert main(["curves", os.path.join(dirs[0], "history.json"), dirs[1], "--out", str(png)]) == 0
    text = capsys.readouterr().out
    assert "2 runs, 3 epochs" in text and "141.000" not in text and "142.000" in text   # (140 + 144) / 2


def test_cli_curves_errors(tmp_path, capsys):
    assert main(["curves", str(tmp_path / "nowhere"), "--out", str(tmp_path / "c.png")]) == 2
    assert "no training history at" in capsys.readouterr().err
    dirs = _write_runs(tmp_path)
    assert main(["curves", *dirs, "--out", str(tmp_path / "c.nope")]) == 2
    assert "unknown image format" in capsys.readouterr().err
    (tmp_path / "bad.json").write_text("{\"history\": 3}")
    assert main(["curves", str(tmp_path / "bad.json"), "--out", str(tmp_path / "c.png")]) == 2
    assert "is not a training history" in capsys.readouterr().err
    assert load_history(dirs[0])[0]["epoch"] == 1
