"""`--recipe teacher-student-v2`: the shipped Monza policies' options and step budgets, the two-stage run,
and the selection of the student's kept policies at the end of `pixelracer train`."""
import json
import os
import shutil
from pathlib import Path

import pytest
import torch

from pixelracer.cli import main
from pixelracer.commands.train import select_kept_policies
from pixelracer.train import TrainConfig
from pixelracer.train.config import with_recipe
from pixelracer.train.recipe import needs_teacher_stage, stage_configs, teacher_checkpoint, train_teacher_student

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "teacher_student"
V2 = {"recipe": "teacher-student-v2", "scenario": "monza", "agent": "vision"}
# what differs between the recipe's stages and the committed configs of the runs behind the shipped policies
RUN_ONLY = {"out", "seed", "threads", "branch_from", "branched_from", "parameters", "replay", "recipe", "hours",
            "lr_decay_start", "snapshot_steps", "teacher", "teacher_epochs", "select_laps", "select_from_step",
            "keep_policies_every", "pedal_noise_share", "pedal_noise_until_step", "pedal_noise_late_from_step",
            "pedal_noise_late_share", "epochs", "lr_decay_start_step"}


# options added after the shipped runs, with the defaults that keep the old behaviour (None: the top level)
_ADDED_SINCE = {None: {"edge_margin": 0.0, "edge_price": "flat", "teachers": 1}, "env_config": {"line_start_braking_share": 0.0},
                "env_config.reward": {"edge_margin_m": 0.0, "edge_price": "flat"},
                "agent_config": {"aux_course_weight": 0.0, "steer_noise": 0.0, "steer_noise_rho": 0.9,
                                 "steer_noise_share": 1.0, "actor_course_noise_lat": 0.0,
                                 "actor_course_noise_long": 0.0, "actor_course_noise_yaw": 0.0}}


def _with_added_defaults(shipped: dict) -> dict:
    """The shipped run's config with the options added since at their old-behaviour defaults."""
    out = json.loads(json.dumps(shipped))
    for path, added in _ADDED_SINCE.items():
        node = out
        for key in (path.split(".") if path else []):
            node = node.get(key) if isinstance(node, dict) else None
        if isinstance(node, dict):
            for k, v in added.items():
                node.setdefault(k, v)
    return out


def _differences(resolved: dict, shipped: dict) -> dict:
    """{key: (recipe's, shipped run's)} over the config keys, nested dicts key by key, JSON strings parsed."""
    shipped = _with_added_defaults(shipped)
    out = {}
    for k in set(resolved) | set(shipped):
        a, b = resolved.get(k), shipped.get(k)
        if k == "env_options":
            a, b = (json.loads(v) if v else None for v in (a, b))
        if isinstance(a, dict) and isinstance(b, dict):
            out.update({f"{k}.{kk}": (a.get(kk), b.get(kk)) for kk in set(a) | set(b)
                        if json.dumps(a.get(kk), sort_keys=True) != json.dumps(b.get(kk), sort_keys=True)})
        elif a != b:
            out[k] = (a, b)
    return out


def test_v2_stages_are_the_runs_behind_the_shipped_monza_policies():
    """The teacher stage resolves to the settings of the run behind policies/teachers/monza_pn25_teacher.pt
    (its prefix to step 100,000, then the branch), the student stage to those of policies/monza_vision.pt's
    run; only the run's own bookkeeping and the pedal-noise schedule, here in one run, differ."""
    teacher, student = stage_configs(dict(V2, out="runs/x"))
    prefix = json.loads((BENCH / "monza_p_ls50_s0_config.json").read_text())
    branch = json.loads((BENCH / "monza_p_ls50br_pn25_s0_config.json").read_text())
    shipped_student = json.loads((BENCH / "monza_v_pn25keep_s0_config.json").read_text())
    for resolved, shipped in ((teacher.resolved(), prefix), (teacher.resolved(), branch),
                              (student.resolved(), shipped_student)):
        diff = {k: v for k, v in _differences(resolved, shipped).items()
                if k not in RUN_ONLY and k != "agent_config.pedal_noise_share"}
        assert diff == {}
    # the schedule: the prefix's noise on every car until 80k, the branch's on a quarter from 100k
    assert (teacher.pedal_noise_until_step, prefix["pedal_noise_until_step"]) == (80000, 80000)
    assert (teacher.pedal_noise_late_from_step, branch["branched_from"]["grad_steps"]) == (100000, 100000)
    assert (teacher.pedal_noise_late_share, branch["pedal_noise_share"]) == (0.25, 0.25)
    assert (teacher.epochs, teacher.lr_decay_start_step) == (branch["epochs"], branch["lr_decay_start_step"])
    assert student.epochs == shipped_student["epochs"] == 11
    assert student.keep_policies_every == shipped_student["keep_policies_every"] == 1000
    assert (student.select_laps, student.select_from_step) == (10, 5000)


def test_v2_routes_each_option_to_its_stage():
    given = dict(V2, out="runs/x", seed=3, teacher_epochs=50, epochs=6, std_min=0.05, pedal_noise_late_share=0.5,
                 env_options='{"grayscale": true}', threads=1)
    assert needs_teacher_stage(given)
    teacher, student = stage_configs(given)
    assert (teacher.epochs, student.epochs) == (50, 6)
    # the teacher's schedule switches move with its budget: 80k, 100k, 121.5k of 173k steps
    assert (teacher.pedal_noise_until_step, teacher.pedal_noise_late_from_step, teacher.lr_decay_start_step) == \
        (round(80000 * 50 / 173), round(100000 * 50 / 173), round(121500 * 50 / 173))
    assert (teacher.seed, student.seed, teacher.threads, student.threads) == (3, 3, 1, 1)
    assert (teacher.std_min, student.std_min) == (0.05, None)                 # exploration: the teacher's only
    assert (teacher.pedal_noise_late_share, student.pedal_noise) == (0.5, None)
    assert json.loads(teacher.env_options) == {"line_start_speed_min": 0.5, "grayscale": True}   # merged
    assert json.loads(student.env_options) == {"grayscale": True}
    assert teacher.keep_policies_every is None and teacher.select_laps == 0   # selection: the student's only
    assert teacher.out.endswith("teacher") and student.out.endswith("student")
    with pytest.raises(ValueError, match="gradient steps"):
        stage_configs(dict(V2, hours=3.0))
    with pytest.raises(ValueError, match="--lr-decay-start-step N, not --lr-decay-start 1.0"):
        stage_configs(dict(V2, lr_decay_start=1.0))
    # one stage at a time: a privileged agent gets the teacher's defaults, an agent with --teacher the student's
    assert with_recipe(dict(V2, agent="privileged")).pedal_noise_late_from_step == 100000
    assert with_recipe(dict(V2, teacher="t.pt")).select_laps == 10
    # the first teacher-student recipe keeps its meaning
    old = with_recipe({"recipe": "teacher-student", "agent": "privileged"})
    assert old.line_start_share is None and old.pedal_noise is None and old.epochs == 0


def test_v2_run_takes_a_teacher_only_schedule_option(tmp_path, monkeypatch):
    # --lr-decay-start-step is the teacher's only; the whole command once refused it for want of
    # --lr-final, which only the teacher's defaults give
    started = []
    monkeypatch.setattr("pixelracer.train.loop.train",
                        lambda cfg: started.append(cfg) or {"interrupted": True})
    given = dict(V2, out=str(tmp_path / "run"), seed=4, lr_decay_start_step=80000)
    train_teacher_student(given)
    assert [c.out for c in started] == [str(tmp_path / "run" / "teacher")]         # stopped after the teacher
    assert (started[0].lr_decay_start_step, started[0].lr_final) == (80000, 0.1)
    assert json.loads((tmp_path / "run" / "recipe.json").read_text())["lr_decay_start_step"] == 80000


def test_v2_student_is_taught_by_the_teachers_best_epoch(tmp_path):
    assert teacher_checkpoint(str(tmp_path), "teacher-student-v2").endswith("last.pt")    # no valid lap yet
    (tmp_path / "best.pt").write_bytes(b"")
    assert teacher_checkpoint(str(tmp_path), "teacher-student-v2").endswith("best.pt")
    assert teacher_checkpoint(str(tmp_path), "teacher-student").endswith("last.pt")       # unchanged


def test_select_options_are_checked():
    with pytest.raises(ValueError, match="--keep-policies-every"):
        TrainConfig(select_laps=10)
    with pytest.raises(ValueError, match=">= 0"):
        TrainConfig(keep_policies_every=10, select_laps=-1)
    with pytest.raises(ValueError, match="teacher_epochs"):
        TrainConfig(teacher_epochs=-1)


def test_a_selection_that_could_find_no_kept_policy_is_refused_before_training():
    assert TrainConfig(epochs=11, keep_policies_every=1000, select_laps=10,
                       select_from_step=5000).kept_policy_steps() == list(range(1000, 11001, 1000))
    assert TrainConfig(epochs=3, grad_steps_per_epoch=400, keep_policies_every=1000).kept_policy_steps() == [1200]
    with pytest.raises(ValueError, match=r"steps 1,000-4,000\. Lower --keep-policies-every"):
        TrainConfig(epochs=4, keep_policies_every=1000, select_laps=10, select_from_step=5000)
    with pytest.raises(ValueError, match="keeps no policy at all"):
        TrainConfig(epochs=2, grad_steps_per_epoch=10, keep_policies_every=50, select_laps=1)
    TrainConfig(epochs=5, keep_policies_every=1000, select_laps=10, select_from_step=5000)   # step 5,000: kept
    TrainConfig(hours=0.1, keep_policies_every=10 ** 6, select_laps=1)        # a clock budget: not known ahead
    with pytest.raises(ValueError, match="select-from-step"):                 # the v2 student's 5,000, 2 epochs
        stage_configs(dict(V2, out="runs/x", epochs=2))


def test_a_run_that_kept_no_policy_skips_its_selection_with_the_reason(tmp_path, capsys):
    cfg = TrainConfig(hours=0.1, keep_policies_every=1000, select_laps=1, out=str(tmp_path))
    assert select_kept_policies(cfg, quiet=True) is None
    err = capsys.readouterr().err
    assert "selection skipped" in err and "no policies/ folder" in err and "best.pt" in err


def test_the_run_exports_its_fastest_valid_kept_policy_once(tmp_path):
    shipped = "policies/tokyo_privileged.pt"                # 77.5 s laps, every one valid (policies/README.md)
    kept = tmp_path / "policies"
    kept.mkdir()
    shutil.copyfile(shipped, kept / "step_1000.pt")
    cfg = TrainConfig(scenario="tokyo", agent="privileged", keep_policies_every=1000, select_laps=1,
                      out=str(tmp_path))
    result = select_kept_policies(cfg, quiet=True)
    assert result["chosen"].endswith("step_1000.pt") and result["rows"][0]["qualifies"]
    saved = torch.load(tmp_path / "selected.pt", weights_only=False)
    assert set(saved["learner"]) == {"actor", "avg_actor"}
    assert json.loads((tmp_path / "select.json").read_text())["chosen"] == result["chosen"]
    os.remove(kept / "step_1000.pt")                          # a finished selection is read back, not redone
    assert select_kept_policies(cfg, quiet=True)["chosen"] == result["chosen"]


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_two_stage_v2_command_trains_teacher_student_and_selects(tmp_path, capsys):
    out = tmp_path / "ts"
    args = ["train", "--recipe", "teacher-student-v2", "--agent", "vision", "--track", "oval", "--car",
            "alfa_romeo_4c", "--tyre", "sport_medium", "--condition", "day_clear", "--teacher-epochs", "2",
            "--epochs", "2", "--grad-steps-per-epoch", "10", "--keep-policies-every", "10",
            "--select-laps", "1", "--select-from-step", "0", "--num-envs", "4", "--warmup-steps", "300",
            "--batch-size", "32", "--replay-capacity", "20000", "--eval-laps", "1", "--eval-max-lap-s", "60",
            "--threads", "1", "--no-progress", "--out", str(out)]
    assert main(args) == 0
    printed = capsys.readouterr()
    assert "teacher: finished" in printed.out and "student: finished" in printed.out
    assert "kept policies on 1 laps each" in printed.out
    teacher_cfg = json.loads((out / "teacher" / "config.json").read_text())
    student_cfg = json.loads((out / "student" / "config.json").read_text())
    assert teacher_cfg["epochs"] == 2 and teacher_cfg["pedal_noise_late_share"] == 0.25
    assert (teacher_cfg["pedal_noise_until_step"], teacher_cfg["pedal_noise_late_from_step"],
            teacher_cfg["lr_decay_start_step"]) == (9, 12, 14)      # 80k, 100k, 121.5k of 173k, scaled to 20
    assert teacher_cfg["lr_final"] == 0.1 and student_cfg["lr_final"] == 1.0
    assert student_cfg["teacher"].endswith(("teacher/best.pt", "teacher/last.pt"))
    assert sorted(os.listdir(out / "student" / "policies")) == ["step_10.pt", "step_20.pt"]
    selection = json.loads((out / "student" / "select.json").read_text())
    assert len(selection["rows"]) == 2
    assert (out / "student" / "selected.pt").exists() == bool(selection["chosen"])
    # running it again finds both stages and the selection done
    assert main(["train", "--out", str(out), "--resume", "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["selection"]["rows"] == selection["rows"]


def test_two_teachers_are_planned_side_by_side_and_checked():
    """--teachers 2: a second teacher of the next seed into OUT/teacher_2, the threads split; refused where it
    would do nothing."""
    from pixelracer.train.recipe import teacher_stage_configs
    first, second = teacher_stage_configs(dict(V2, out="runs/x", seed=3, threads=2, teachers=2))
    assert (first.seed, second.seed, first.threads, second.threads) == (3, 4, 1, 1)
    assert first.out.endswith("teacher") and second.out == os.path.join("runs/x", "teacher_2")
    assert first.teachers == second.teachers == 1 and first.epochs == second.epochs == 173
    assert stage_configs(dict(V2, out="runs/x", teachers=2))[1].teachers == 1      # not the student's option
    assert len(teacher_stage_configs(dict(V2, out="runs/x"))) == 1
    for given in (dict(V2, teachers=2, teacher="t.pt"), dict(V2, teachers=2, agent="privileged"),
                  {"recipe": "teacher-student", "agent": "vision", "hours": 1.0, "teachers": 2}):
        with pytest.raises(ValueError, match="--teachers 2 trains the teachers of a two-stage run"):
            stage_configs(given)
    with pytest.raises(ValueError, match="1 or 2"):
        TrainConfig(teachers=3)


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_two_teachers_train_side_by_side_and_teach_one_student(tmp_path, capsys):
    out = tmp_path / "ts2"
    args = ["train", "--recipe", "teacher-student-v2", "--agent", "vision", "--track", "oval", "--car",
            "alfa_romeo_4c", "--tyre", "sport_medium", "--condition", "day_clear", "--teacher-epochs", "1",
            "--teachers", "2", "--epochs", "1", "--grad-steps-per-epoch", "5", "--keep-policies-every", "5",
            "--select-laps", "1", "--select-from-step", "0", "--num-envs", "2", "--warmup-steps", "100",
            "--batch-size", "16", "--replay-capacity", "5000", "--eval-laps", "1", "--eval-max-lap-s", "30",
            "--threads", "2", "--no-progress", "--out", str(out)]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "teacher: finished" in printed and "teacher_2: finished" in printed and "student: finished" in printed
    configs = {n: json.loads((out / n / "config.json").read_text()) for n in ("teacher", "teacher_2", "student")}
    assert (configs["teacher"]["seed"], configs["teacher_2"]["seed"]) == (0, 1)
    assert configs["teacher"]["threads"] == configs["teacher_2"]["threads"] == 1
    choice = json.loads((out / "teacher_choice.json").read_text())
    assert sorted(os.path.basename(os.path.dirname(r["checkpoint"])) for r in choice["rows"]) == ["teacher", "teacher_2"]
    assert configs["student"]["teacher"] == choice["rows"][0]["checkpoint"] and configs["student"]["extra_teacher"] is None
    assert (out / "teacher_2.log").is_file()
    assert main(["train", "--out", str(out), "--resume", "--json"]) == 0       # found done, nothing retrained
    again = json.loads(capsys.readouterr().out)
    assert set(again) >= {"teacher", "teacher_2", "student"}
