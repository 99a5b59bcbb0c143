"""`pixelracer ablate`: the variants' options, resuming a study, the plan check, the aggregated numbers."""
from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from pixelracer.analysis import ablate as ab
from pixelracer.cli import main
from pixelracer.train import TrainConfig

torch.set_num_threads(1)

TINY = {"epochs": 1, "grad_steps_per_epoch": 20, "warmup_steps": 200, "num_envs": 2, "batch_size": 32,
        "replay_capacity": 20000, "eval_laps": 0, "threads": 1, "progress": False, "scenario": None,
        "track": "oval", "car": "alfa_romeo_4c", "tyre": "sport_medium", "condition": "day_clear"}
BASE = {k: v for k, v in TINY.items() if k != "epochs"}


def test_every_variant_builds_a_valid_train_config():
    for name, v in ab.variants(workers_ray=3).items():
        rv = ab.variants(3)[v.run_variant]
        if ab.missing(rv):
            assert rv.env and not ab.env_supported()
            assert "needs env option" in ab.missing(rv)
            # what the env needs exists in EnvConfig today: only TrainConfig cannot pass it yet
            from pixelracer.env import EnvConfig
            EnvConfig(**{**TrainConfig(**BASE).env_config().to_dict(), "reward": EnvConfig().reward, **rv.env})
            with pytest.raises(ValueError, match="cannot be trained yet"):
                ab.make_plan([name], [0], epochs=1, base=BASE)
            continue
        cfg = ab.run_config({**BASE, **ab.train_options(rv), "seed": 0, "out": "x", "epochs": 1})
        assert isinstance(cfg, TrainConfig)
        for k, val in rv.train.items():
            assert getattr(cfg, k) == val
    vs = ab.variants(3)
    assert vs["symmetric"].train == {"agent": "symmetric"} and vs["asymmetric"].train == {"agent": "vision"}
    assert vs["workers_async"].train["workers"] == 3 and vs["workers_sync"].train["sync"] is True
    assert vs["sync_async"].runs_of == "asymmetric" and vs["sync_async"].eval_env == {"timing": "realtime"}
    assert vs["small_image"].env == {"image_size": 32} and vs["masked_mirror"].env == {"mirror": "masked"}
    plan = ab.make_plan(["symmetric", "sync_async"], [0, 1], epochs=1, base=BASE)
    runs = ab.plan_runs(plan, "S")
    # sync_async trains nothing of its own: the asymmetric runs it evaluates are planned instead
    assert [(r["variant"], r["seed"]) for r in runs] == [("symmetric", 0), ("symmetric", 1),
                                                         ("asymmetric", 0), ("asymmetric", 1)]
    with pytest.raises(ValueError, match="set by variant"):
        ab.make_plan(["symmetric"], [0], epochs=1, base={**BASE, "agent": "vision"})
    with pytest.raises(ValueError, match="set by the study"):
        ab.make_plan(["symmetric"], [0], epochs=1, base={**BASE, "seed": 3})
    with pytest.raises(ValueError, match="unknown variant"):
        ab.make_plan(["nope"], [0], epochs=1)
    assert ab.parse_option("num-envs=4") == ("num_envs", 4)
    assert ab.parse_option("progress=false") == ("progress", False)
    assert ab.parse_option("scenario=none") == ("scenario", None)


def test_interrupted_study_resumes_without_redoing_finished_runs(tmp_path, monkeypatch):
    study = tmp_path / "study"
    plan = ab.make_plan(["asymmetric", "symmetric"], [0, 1], epochs=1, base=BASE)
    real = ab._train_run
    calls = []

    def counting(options):
        calls.append((options["out"], bool(options.get("resume"))))
        if len(calls) == 1:
            return real(options)                     # one real tiny run
        # the others: a finished run's files without the training (the test is about the study's bookkeeping)
        from pathlib import Path
        out = Path(options["out"])
        out.mkdir(parents=True, exist_ok=True)
        (out / "last.pt").write_bytes(b"x")
        (out / "summary.json").write_text(json.dumps({"interrupted": False, "epochs": 1, "grad_steps": 20,
                                                      "wall_s": 0.0}))
        return {"interrupted": False, "epochs": 1, "grad_steps": 20, "wall_s": 0.0}

    monkeypatch.setattr(ab, "_train_run", counting)
    # the "interrupted" study: only the asymmetric variant got trained (seed 0 for real)
    first = ab.make_plan(["asymmetric", "symmetric"], [0, 1], epochs=1, base=BASE)
    ab.check_or_write_plan(study, first, resume=False)
    for run in ab.plan_runs(first, study)[:2]:
        ab._train_run(run["options"])
    assert ab.run_state(study / "asymmetric" / "seed0") == "finished"
    summary = json.loads((study / "asymmetric" / "seed0" / "summary.json").read_text())
    assert summary["interrupted"] is False and summary["grad_steps"] == 20
    # seed 1 of symmetric: stopped mid-run (a last.pt, an interrupted summary) -> resumed, not restarted
    s1 = study / "symmetric" / "seed1"
    s1.mkdir(parents=True)
    (s1 / "last.pt").write_bytes(b"x")
    (s1 / "summary.json").write_text(json.dumps({"interrupted": True}))
    calls.clear()
    res = ab.run_study(study, plan, resume=True, log=lambda s: None)
    assert sorted(res["skipped"]) == sorted([str(study / "asymmetric" / "seed0"), str(study / "asymmetric" / "seed1")])
    assert calls == [(str(study / "symmetric" / "seed0"), False), (str(s1), True)]
    calls.clear()
    res = ab.run_study(study, plan, resume=True, log=lambda s: None)       # all done: nothing trained
    assert calls == [] and len(res["skipped"]) == 4
    # an existing study without --resume is refused
    with pytest.raises(FileExistsError, match="--resume"):
        ab.run_study(study, plan, resume=False, log=lambda s: None)


def test_a_different_plan_is_refused(tmp_path, capsys):
    study = tmp_path / "s"
    plan = ab.make_plan(["asymmetric"], [0], epochs=1, base=BASE)
    ab.check_or_write_plan(study, plan, resume=False)
    assert json.loads((study / "study.json").read_text()) == plan
    for other in (ab.make_plan(["asymmetric"], [0, 1], epochs=1, base=BASE),
                  ab.make_plan(["asymmetric"], [0], epochs=2, base=BASE),
                  ab.make_plan(["asymmetric", "symmetric"], [0], epochs=1, base=BASE),
                  ab.make_plan(["asymmetric"], [0], epochs=1, base={**BASE, "num_envs": 4})):
        with pytest.raises(ValueError, match="planned differently; refusing"):
            ab.run_study(study, other, resume=True, log=lambda s: None)
    # on the command line: one line, exit status 2
    args = ["ablate", "--study", str(study), "--resume", "--seeds", "0", "1"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "refusing to resume" in err and "seeds" in err
    assert json.loads((study / "study.json").read_text()) == plan          # untouched


def _synthetic(times, valid=None):
    return {"lap_times_s": list(times), "valid": list(valid if valid is not None else [True] * len(times)),
            "laps_requested": len(times), "laps_completed": len(times), "checkpoint": "x/last.pt",
            "stop_reason": "laps done"}


def test_aggregation_numbers(tmp_path):
    plan = ab.make_plan(["asymmetric", "symmetric", "sync_async"], [0, 1], epochs=1, base=BASE)
    study = tmp_path / "agg"
    ab.check_or_write_plan(study, plan, resume=False)
    fed = {("asymmetric", 0): _synthetic([30.0, 31.0, 32.0]), ("asymmetric", 1): _synthetic([34.0, 99.0], [True, False]),
           ("symmetric", 0): _synthetic([40.0, 42.0]), ("symmetric", 1): _synthetic([50.0]),
           ("sync_async", 0): _synthetic([33.0]), ("sync_async", 1): _synthetic([35.0, 36.0])}
    for v, s in fed:
        out = ab.run_dir(study, plan["variants"][v]["runs_of"] or v, s)
        out.mkdir(parents=True, exist_ok=True)
        (out / "last.pt").write_bytes(b"x")
        (out / "summary.json").write_text(json.dumps({"interrupted": False}))
    seen = []

    def evaluator(out, laps, eval_env, policy):
        v = out.parent.name if not eval_env else "sync_async"
        seen.append((v, eval_env))
        return fed[(v, int(out.name[4:]))]

    ref = {"reference_lap_s": 31.5, "builtin_ai_best_lap_s": 33.5}
    summary = ab.aggregate(study, laps=3, evaluator=evaluator, reference=ref, log=lambda s: None)
    assert ("sync_async", {"timing": "realtime"}) in seen
    rows = {r["variant"]: r for r in summary["variants"]}
    for v in ("asymmetric", "symmetric", "sync_async"):
        laps = [t for s in (0, 1) for t, ok in zip(fed[(v, s)]["lap_times_s"], fed[(v, s)]["valid"]) if ok]
        assert rows[v]["mean_s"] == pytest.approx(np.mean(laps))
        assert rows[v]["median_s"] == pytest.approx(np.median(laps))
        assert rows[v]["best_s"] == pytest.approx(min(laps))
        run_means = [np.mean([t for t, ok in zip(fed[(v, s)]["lap_times_s"], fed[(v, s)]["valid"]) if ok]) for s in (0, 1)]
        assert rows[v]["mean_of_runs_s"] == pytest.approx(np.mean(run_means))
        assert rows[v]["share_faster_than_reference"] == pytest.approx(np.mean(np.array(laps) < 31.5))
    assert rows["asymmetric"]["valid_laps"] == 4 and rows["asymmetric"]["laps_completed"] == 5
    assert rows["asymmetric"]["std_s"] == pytest.approx(np.std([30, 31, 32, 34], ddof=1))
    # the files, and the table holds the same means
    for name in ("ablation.png", "ablation.md", "ablation.json"):
        assert (study / name).is_file()
    md = (study / "ablation.md").read_text()
    assert f"| {np.mean([30, 31, 32, 34]):.3f} |" in md and f"| {np.mean([40, 42, 50]):.3f} |" in md
    on_disk = json.loads((study / "ablation.json").read_text())
    assert on_disk["variants"][1]["mean_s"] == pytest.approx(44.0)
    # the evaluations are kept: a second aggregation evaluates nothing again
    seen.clear()
    ab.aggregate(study, laps=3, evaluator=evaluator, reference=ref, log=lambda s: None)
    assert seen == []
    # an unfinished run is left out and counted
    (ab.run_dir(study, "symmetric", 1) / "summary.json").write_text(json.dumps({"interrupted": True}))
    rows = {r["variant"]: r for r in ab.aggregate(study, laps=3, evaluator=evaluator, reference=ref,
                                                   log=lambda s: None)["variants"]}
    assert rows["symmetric"]["runs_evaluated"] == 1 and rows["symmetric"]["mean_s"] == pytest.approx(41.0)


def test_list_command(capsys):
    assert main(["ablate", "--list", "--json"]) == 0
    rows = {r["variant"]: r for r in json.loads(capsys.readouterr().out)}
    assert rows["asymmetric"]["runnable"] and rows["symmetric"]["runnable"] and rows["sync_async"]["runnable"]
    assert set(rows) >= {"no_acceleration", "no_velocity", "no_image", "grayscale", "small_image", "course_2s",
                         "course_4s", "async_async", "masked_mirror", "workers_async", "workers_sync"}
    for name in ("no_velocity", "grayscale", "masked_mirror"):
        assert rows[name]["runnable"] is ab.env_supported()


def test_command_trains_resumes_and_aggregates(tmp_path, capsys):
    """One real tiny study through the command line: train, the figure and table, then a resume
    that trains nothing."""
    study = tmp_path / "cli"
    base = []
    for k, v in BASE.items():
        base += ["--base-option", f"{k}={'none' if v is None else v}"]
    args = ["ablate", "--study", str(study), "--variants", "asymmetric", "sync_async", "--seeds", "0",
            "--epochs", "1", *base, "--laps", "1", "--max-lap-s", "20", "--json"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["runs"]["trained"] == [str(study / "asymmetric" / "seed0")]
    rows = {r["variant"]: r for r in out["aggregate"]["variants"]}
    assert rows["asymmetric"]["runs_evaluated"] == 1 and rows["sync_async"]["runs_evaluated"] == 1
    kept = json.loads((study / "asymmetric" / "seed0" / "ablation_eval_sync_async.json").read_text())
    assert kept["eval_env"] == {"timing": "realtime"}
    assert (study / "ablation.png").stat().st_size > 0 and (study / "ablation.md").is_file()
    assert main(["ablate", "--study", str(study), "--resume", "--json", "--laps", "1", "--max-lap-s", "20"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["runs"]["trained"] == [] and again["runs"]["skipped"] == [str(study / "asymmetric" / "seed0")]
    assert main(args) == 2                                   # an existing study without --resume
    assert "--resume" in capsys.readouterr().err
