"""Kept policies (`train --keep-policies-every`) and `pixelracer select`, which ranks them on many laps."""
import json

import pytest
import torch

from pixelracer.analysis.select import kept_policies, rank_rows
from pixelracer.cli import main
from pixelracer.train import TrainConfig, policy_from_checkpoint, train

OVAL = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear",
            agent="privileged", warmup_steps=300, num_envs=2, batch_size=32, eval_laps=0, threads=1,
            replay_capacity=20_000, progress=False)


def row(name, completed, valid, mean, laps=10):
    return {"checkpoint": name, "grad_steps": 0, "laps_requested": laps, "laps_completed": completed,
            "valid_laps": valid, "mean_valid_lap_s": mean}


def test_ranking_puts_every_lap_valid_first_then_more_valid_laps():
    rows = [row("fast_but_fragile", 10, 8, 109.0), row("slow", 10, 10, 112.0), row("steady", 10, 10, 110.5),
            row("stopped", 3, 3, 108.0), row("nothing", 0, 0, None), row("seven", 10, 7, 108.5)]
    ranked = rank_rows(rows)
    assert [r["checkpoint"] for r in ranked] == ["steady", "slow", "fast_but_fragile", "seven", "stopped", "nothing"]
    assert [r["rank"] for r in ranked] == [1, 2, 3, 4, 5, 6]
    assert [r["qualifies"] for r in ranked] == [True, True, False, False, False, False]
    assert "rank" not in rows[0]                                  # the input is left as it was


def test_keep_policy_schedule_crosses_multiples_of_n():
    cfg = TrainConfig(**OVAL, keep_policies_every=2500)
    assert [s for s in range(1000, 11000, 1000) if cfg.keeps_policy_at(s, 1000)] == [3000, 5000, 8000, 10000]
    assert not TrainConfig(**OVAL).keeps_policy_at(1000, 1000)
    with pytest.raises(ValueError, match="keep-policies-every"):
        TrainConfig(**OVAL, keep_policies_every=0)


@pytest.fixture(scope="module")
def run_with_kept_policies(tmp_path_factory):
    out = tmp_path_factory.mktemp("select") / "run"
    train(TrainConfig(**OVAL, epochs=3, grad_steps_per_epoch=20, keep_policies_every=40, out=str(out)))
    return out


def test_a_run_keeps_policies_with_critics_that_drive_like_its_checkpoint(run_with_kept_policies):
    kept = kept_policies(run_with_kept_policies)
    assert [p.rsplit("/", 1)[1] for p in kept] == ["step_40.pt"]       # 20, 40, 60 steps: 40 crosses a multiple
    saved = torch.load(kept[0], weights_only=False)
    assert set(saved["learner"]) == {"actor", "avg_actor", "critics", "target_critics"}
    assert saved["train_state"]["grad_steps"] == 40 and "history" not in saved["train_state"]
    policy, _ = policy_from_checkpoint(kept[0])
    assert policy.weights == "average"
    with pytest.raises(FileNotFoundError, match="from step 41 on"):
        kept_policies(run_with_kept_policies, from_step=41)
    with pytest.raises(FileNotFoundError, match="--keep-policies-every"):
        kept_policies(run_with_kept_policies / "missing")


def test_select_ranks_the_candidates_and_exports_the_choice(run_with_kept_policies, tmp_path, capsys):
    out, exported = tmp_path / "select.json", tmp_path / "chosen.pt"
    rc = main(["select", "--run", str(run_with_kept_policies), "--include-run-files", "--laps", "1",
               "--max-lap-s", "5", "--out", str(out), "--export", str(exported)])
    printed = capsys.readouterr()
    result = json.loads(out.read_text())
    names = sorted(r["checkpoint"].rsplit("/", 1)[1] for r in result["rows"])
    assert names == ["last.pt", "step_40.pt"]                      # no best.pt without evaluations
    assert all(r["laps_requested"] == 1 for r in result["rows"])
    from pixelracer.analysis.checkpoint_eval import EVAL_TORCH_THREADS
    assert result["torch_threads"] == EVAL_TORCH_THREADS         # what the laps were driven on, recorded
    # 5 s is no lap on the oval: nothing qualifies, nothing is exported, and the command says so
    assert result["chosen"] is None and rc == 1 and not exported.exists()
    assert "no candidate drove every lap valid" in printed.err


def test_select_rejects_bad_input(run_with_kept_policies, tmp_path, capsys):
    assert main(["select", "--checkpoint", str(tmp_path / "none.pt")]) == 2
    assert "no such checkpoint" in capsys.readouterr().err
    assert main(["select", "--run", str(run_with_kept_policies), "--laps", "0"]) == 2
    assert "--laps must be >= 1" in capsys.readouterr().err
    assert main(["select", "--run", str(run_with_kept_policies), "--with-critics"]) == 2
    assert "--with-critics goes with --export" in capsys.readouterr().err
    assert main(["select", "--run", str(run_with_kept_policies), "--export", "x.zip"]) == 2
    assert "ends in .pt" in capsys.readouterr().err


def test_select_chooses_a_policy_that_drives_every_lap_valid(tmp_path, capsys):
    shipped = "policies/tokyo_privileged.pt"                # 77.5 s laps, every one valid (policies/README.md)
    exported = tmp_path / "chosen.pt"
    assert main(["select", "--checkpoint", shipped, "--laps", "1", "--cars", "1", "--export", str(exported),
                 "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["chosen"] == shipped and result["rows"][0]["qualifies"]
    assert result["rows"][0]["mean_valid_lap_s"] < result["reference"]["builtin_ai_best_lap_s"]
    saved = torch.load(exported, weights_only=False)
    assert set(saved["learner"]) == {"actor", "avg_actor"}
