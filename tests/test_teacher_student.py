"""The teacher-student recipe: unit checks of its pieces and a CI-sized learning test on the oval.

The learning test trains a privileged teacher from the built-in AI's demonstrations, then two vision
students for the same number of gradient steps: one with the teacher (the teacher's warm-up, its
critics, its actions distilled into the student's actor), one without (the built-in AI's warm-up,
the recipe otherwise unchanged). The student with the teacher must drive clearly further in 30 s.
"""
import json
import time

from pathlib import Path

import numpy as np
import pytest
import torch

from pixelracer.agent import QRSAC, AgentConfig
from pixelracer.agent.losses import distillation_loss
from pixelracer.agent.networks import Actor
from pixelracer.train import fixed_horizon_return, policy_from_checkpoint, train
from pixelracer.train.checkpoint import env_config_from_checkpoint
from pixelracer.train.config import TrainConfig, with_recipe
from pixelracer.train.loop import merge_batches, sample_batch
from pixelracer.train.recipe import needs_teacher_stage, stage_configs

# the learning tests' task: the 4C and sport medium as they were before their GT7 calibration
# (tests/data/quick_shift_4c.yaml says why)
DATA = Path(__file__).parent / "data"
OVAL = dict(scenario=None, track="oval", car=str(DATA / "quick_shift_4c.yaml"),
            tyre=str(DATA / "road_sport_medium.yaml"), condition="day_clear")
SHAPES = {"image": (64, 64, 3), "proprio": (17,), "course": (531,)}


def test_distillation_loss_on_known_values():
    s = torch.tensor([[0.0, 1.0], [0.5, -0.5]])
    t = torch.tensor([[1.0, 1.0], [0.5, 0.5]])
    assert distillation_loss(s, t).item() == pytest.approx((1.0 + 1.0) / 2)


def test_distil_weight_anneals_linearly():
    cfg = AgentConfig.from_preset("compact", "vision", distil_weight=1.0, distil_weight_final=0.2,
                                  distil_anneal_steps=100)
    assert cfg.distil_weight_at(0) == 1.0
    assert cfg.distil_weight_at(50) == pytest.approx(0.6)
    assert cfg.distil_weight_at(1000) == pytest.approx(0.2)
    with pytest.raises(ValueError, match="distil_weight"):
        AgentConfig(distil_weight=float("nan"))


def _random_batch(rng, b=32):
    def obs():
        return {"image": rng.integers(0, 256, (b, 64, 64, 3), dtype=np.uint8),
                "proprio": rng.normal(size=(b, 17)).astype(np.float32),
                "course": (rng.normal(size=(b, 531)) * 20).astype(np.float32)}
    return {"obs": obs(), "next_obs": obs(), "action": rng.uniform(-1, 1, (b, 2)).astype(np.float32),
            "returns": rng.normal(size=b).astype(np.float32), "discount": np.full(b, 0.93, np.float32),
            "steps": np.full(b, 7)}


@pytest.mark.parametrize("variant,teacher_variant", [("vision", "privileged"), ("privileged", "privileged"),
                                                     ("vision", "vision")])
def test_student_is_pulled_toward_the_teacher(variant, teacher_variant):
    """With a large distillation weight, a few hundred steps bring the student's actions to the teacher's
    (a vision student, or another generation of the teacher's own agent: privileged, or vision, whose
    teacher labels the batch's images)."""
    torch.manual_seed(0)
    teacher = Actor(teacher_variant, "compact", SHAPES)
    with torch.no_grad():                               # a teacher with a definite opinion: steer right, throttle
        teacher.head[-1].bias.copy_(torch.tensor([0.6, 1.5, 0.0, 0.0]))
    cfg = AgentConfig.from_preset("compact", variant, batch_size=32, distil_weight=50.0)
    shapes = SHAPES if variant == "vision" else {k: v for k, v in SHAPES.items() if k != "image"}
    learner = QRSAC(cfg, shapes, seed=0)
    learner.set_teacher(teacher)
    batch = _random_batch(np.random.default_rng(0))
    if variant == "privileged":
        for part in ("obs", "next_obs"):
            batch[part].pop("image")
    obs = {k: torch.as_tensor(v) for k, v in batch["obs"].items()}

    def gap():
        with torch.no_grad():
            return float(((learner.actor(obs).mode - teacher(obs).mode) ** 2).sum(-1).mean())
    before = gap()
    metrics = {}
    for _ in range(80):
        metrics = learner.update(batch)
    assert "distil_mse" in metrics and metrics["distil_weight"] == 50.0
    assert gap() < 0.1 * before


def test_demo_rows_are_cloned_and_only_they():
    """With --demo-bc-weight, the actor's actions on the demonstration rows move to the demonstrated ones."""
    cfg = AgentConfig.from_preset("compact", "privileged", batch_size=32, demo_bc_weight=50.0)
    learner = QRSAC(cfg, {"proprio": (17,), "course": (531,)}, seed=0)
    rng = np.random.default_rng(1)
    batch = _random_batch(rng)
    for part in ("obs", "next_obs"):
        batch[part].pop("image")
    batch["action"][:] = [0.7, -0.4]
    batch["demo"] = np.arange(32) >= 24
    obs = {k: torch.as_tensor(v) for k, v in batch["obs"].items()}
    for _ in range(150):
        m = learner.update(batch)
    assert m["demo_bc_weight"] == 50.0
    with torch.no_grad():
        mode = learner.actor(obs).mode.numpy()
    assert np.abs(mode[24:] - [0.7, -0.4]).max() < 0.1
    assert AgentConfig(demo_bc_weight=2.0, demo_bc_steps=10).demo_bc_weight_at(5) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="demo-share"):
        TrainConfig(demo_bc_weight=1.0)


def test_teacher_must_see_what_the_replay_stores():
    cfg = AgentConfig.from_preset("compact", "privileged")
    learner = QRSAC(cfg, {"proprio": (17,), "course": (531,)}, seed=0)
    vision_actor = Actor("vision", "compact", SHAPES)
    with pytest.raises(ValueError, match="does not store"):
        learner.set_teacher(vision_actor)


def test_critics_start_from_the_teachers():
    t = QRSAC(AgentConfig.from_preset("compact", "privileged", critic_layer_norm=True), SHAPES, seed=1)
    s = QRSAC(AgentConfig.from_preset("compact", "vision", critic_layer_norm=True), SHAPES, seed=2)
    s.init_critics_from(t.state_dict())
    for a, b in zip(s.critics.parameters(), t.critics.parameters()):
        assert torch.equal(a, b)
    plain = QRSAC(AgentConfig.from_preset("compact", "vision"), SHAPES, seed=2)
    with pytest.raises(ValueError, match="layer-norm"):
        plain.init_critics_from(t.state_dict())
    wide = QRSAC(AgentConfig.from_preset("compact", "vision", critic_layer_norm=True, critic_hidden=(512, 512)),
                 SHAPES, seed=2)
    with pytest.raises(ValueError, match="--critic-hidden"):
        wide.init_critics_from(t.state_dict())


def test_demo_share_mixes_batches():
    class Fake:
        def __init__(self, value):
            self.value = value

        def __len__(self):
            return 10

        def sample(self, n):
            return {"obs": {"proprio": np.full((n, 1), self.value)}, "action": np.full((n, 2), self.value)}
    b = sample_batch(Fake(0.0), Fake(1.0), 256, 0.25)
    assert b["action"].shape == (256, 2) and b["action"][:, 0].sum() == 64
    assert b["obs"]["proprio"].sum() == 64
    assert merge_batches({"a": np.zeros(2)}, {"a": np.ones(3)})["a"].tolist() == [0, 0, 1, 1, 1]
    assert sample_batch(Fake(0.0), None, 8, 0.5)["action"].sum() == 0


def test_recipe_sets_defaults_and_given_options_win():
    c = with_recipe({"recipe": "teacher-student", "agent": "privileged", "utd": 0.1})
    assert c.num_envs == 64 and c.warmup_steps == 40000 and c.warmup_driver == "builtin" and c.utd == 0.1
    assert with_recipe({}).demo_share == 0.0                      # the paper's recipe is unchanged
    s = with_recipe({"recipe": "teacher-student", "agent": "vision", "teacher": "t.pt"})
    assert s.warmup_driver == "teacher" and s.agent_config().distil_weight == 1.0 and s.demo_share == 0.25
    assert TrainConfig(agent="vision").agent_config().distil_weight == 0.0
    with pytest.raises(ValueError, match="needs --teacher"):
        TrainConfig(warmup_driver="teacher")
    with pytest.raises(ValueError, match="demo-share"):
        TrainConfig(demo_share=0.3)


def test_two_stage_split(tmp_path):
    given = {"recipe": "teacher-student", "agent": "vision", "hours": 3.0, "out": str(tmp_path / "ts")}
    assert needs_teacher_stage(given)
    teacher, student = stage_configs(given)
    assert teacher.agent == "privileged" and teacher.hours == 1.5 and teacher.out.endswith("teacher")
    assert student.teacher.endswith("teacher/last.pt") and student.hours == 1.5 and student.warmup_driver == "teacher"
    with pytest.raises(ValueError, match="--hours"):
        stage_configs({**given, "hours": 0.0})
    assert not (tmp_path / "ts").exists()              # nothing written by a rejected or planned run


def _progress_from_20_ms(checkpoint) -> float:
    pol, ck = policy_from_checkpoint(checkpoint, weights="current")
    return fixed_horizon_return(env_config_from_checkpoint(ck), pol.driver(deterministic=True), 300, (0.0, 300.0),
                                speed=20.0)["progress_m"]


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_student_with_teacher_drives_better_than_without(tmp_path):
    t0 = time.perf_counter()
    common = dict(**OVAL, recipe="teacher-student", preset="compact", num_envs=16, chunk_steps=8, batch_size=128,
                  eval_laps=0, threads=1, replay_capacity=60_000, progress=False, seed=0, warmup_noise=0.3)
    teacher = with_recipe(dict(common, agent="privileged", warmup_steps=10_000, utd=0.1, grad_steps_per_epoch=1000,
                               epochs=2, out=str(tmp_path / "teacher")))
    t_ck = train(teacher)["checkpoint"]
    t1 = time.perf_counter()
    student = dict(common, agent="vision", warmup_steps=2_000, utd=0.25, batch_size=64, grad_steps_per_epoch=1200,
                   epochs=1)
    with_t = train(with_recipe(dict(student, teacher=t_ck, out=str(tmp_path / "with"))))
    without = train(with_recipe(dict(student, warmup_driver="builtin", out=str(tmp_path / "without"))))
    p_teacher = _progress_from_20_ms(t_ck)
    p_with = _progress_from_20_ms(with_t["checkpoint"])
    p_without = _progress_from_20_ms(without["checkpoint"])
    print(f"\n30 s from 20 m/s: teacher {p_teacher:.0f} m, student with teacher {p_with:.0f} m, without "
          f"{p_without:.0f} m; teacher {t1 - t0:.0f} s, students {time.perf_counter() - t1:.0f} s")
    # measured under load (seed 0, 1,200 steps): teacher 344 m, with the teacher 245 m, without 25 m (it stops)
    assert p_with > p_without + 100.0


def test_sigterm_ends_training_with_a_checkpoint(tmp_path):
    """A background run stopped with SIGTERM (shells' background jobs ignore SIGINT) saves its state."""
    import os
    import signal
    import subprocess
    import sys
    out = tmp_path / "run"
    code = ("from pixelracer.train import TrainConfig, train\n"
            f"train(TrainConfig(scenario=None, track='oval', car='alfa_romeo_4c', tyre='sport_medium', "
            f"condition='day_clear', agent='privileged', warmup_steps=200, num_envs=2, eval_laps=0, threads=1, "
            f"batch_size=32, replay_capacity=20000, progress=False, out={str(out)!r}))\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stderr=subprocess.PIPE)
    deadline = time.time() + 240
    while not (out / "config.json").exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.5)
    time.sleep(3.0)
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=120)
    assert proc.returncode == 0, proc.stderr.read().decode()[-2000:]
    assert (out / "last.pt").exists() and (out / "summary.json").exists()
    import json
    assert json.loads((out / "summary.json").read_text())["interrupted"] is True
    assert os.path.getsize(out / "last.pt") > 0


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_two_stage_command_trains_teacher_then_student_and_resumes(tmp_path, capsys):
    from pixelracer.cli import main
    out = tmp_path / "ts"
    args = ["train", "--recipe", "teacher-student", "--agent", "vision", "--track", "oval", "--car", "alfa_romeo_4c",
            "--tyre", "sport_medium", "--condition", "day_clear", "--hours", "0.012", "--num-envs", "4",
            "--warmup-steps", "300", "--batch-size", "32", "--replay-capacity", "20000", "--eval-laps", "0",
            "--threads", "1", "--no-progress", "--out", str(out)]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "teacher: finished" in printed and "student: finished" in printed
    for stage in ("teacher", "student"):
        assert (out / stage / "last.pt").exists()
    student_cfg = (out / "student" / "config.json").read_text()
    assert '"teacher": "' in student_cfg and "teacher/last.pt" in student_cfg
    # running it again finds both stages done and trains nothing more
    assert main(["train", "--out", str(out), "--resume"]) == 0
    assert "teacher: finished" in capsys.readouterr().out


def test_env_options_reach_the_training_env(tmp_path):
    """--env-options (the ablations' conditions): a grayscale 32x32 vision agent trains and its
    checkpoint remembers the env it was trained in."""
    import json
    cfg = TrainConfig(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear",
                      agent="vision", epochs=1, grad_steps_per_epoch=5, warmup_steps=100, num_envs=2, batch_size=16,
                      eval_laps=0, threads=1, replay_capacity=5000, progress=False, out=str(tmp_path / "run"),
                      env_options=json.dumps({"grayscale": True, "image_size": 32}))
    summary = train(cfg)
    pol, ck = policy_from_checkpoint(summary["checkpoint"])
    assert tuple(ck["obs_shapes"]["image"]) == (32, 32, 1)
    assert env_config_from_checkpoint(ck).grayscale is True
    with pytest.raises(ValueError, match="unknown EnvConfig field"):
        TrainConfig(env_options='{"colour": false}')


def test_teacher_with_another_course_view_is_refused(tmp_path):
    """Same shapes, other meaning: a teacher trained on a 4 s view cannot start the critics of a 5.9 s run."""
    import json
    common = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear",
                  epochs=1, grad_steps_per_epoch=2, warmup_steps=50, num_envs=2, batch_size=16, eval_laps=0,
                  threads=1, replay_capacity=5000, progress=False)
    ck = train(TrainConfig(**common, agent="privileged", out=str(tmp_path / "teacher"),
                           env_options=json.dumps({"course_horizon_s": 4.0})))["checkpoint"]
    with pytest.raises(ValueError, match="course_horizon_s 4.0.*--env-options"):
        train(TrainConfig(**common, agent="vision", teacher=ck, out=str(tmp_path / "student")))


def test_teacher_with_another_discount_is_refused(tmp_path):
    """The student's critics start from the teacher's, which value the teacher's discounted return."""
    common = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear",
                  epochs=1, grad_steps_per_epoch=2, warmup_steps=50, num_envs=2, batch_size=16, eval_laps=0,
                  threads=1, replay_capacity=5000, progress=False)
    ck = train(TrainConfig(**common, agent="privileged", gamma=0.98, out=str(tmp_path / "teacher")))["checkpoint"]
    assert torch.load(ck, map_location="cpu", weights_only=False)["agent_config"]["gamma"] == 0.98
    with pytest.raises(ValueError, match="gamma 0.98, this run has 0.9896.*--gamma 0.98"):
        train(TrainConfig(**common, agent="vision", teacher=ck, out=str(tmp_path / "student")))


def test_teacher_with_another_tyres_off_weight_is_refused(tmp_path):
    """Likewise for the reward: the teacher's critics value its own reward's return."""
    common = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear",
                  epochs=1, grad_steps_per_epoch=2, warmup_steps=50, num_envs=2, batch_size=16, eval_laps=0,
                  threads=1, replay_capacity=5000, progress=False)
    ck = train(TrainConfig(**common, agent="privileged", w_tyres_off=1.0, out=str(tmp_path / "teacher")))["checkpoint"]
    with pytest.raises(ValueError, match="--w-tyres-off 1.0, this run has 0.0.*pass --w-tyres-off 1.0"):
        train(TrainConfig(**common, agent="privileged", teacher=ck, out=str(tmp_path / "student")))
    train(TrainConfig(**common, agent="privileged", teacher=ck, w_tyres_off=1.0, out=str(tmp_path / "student2")))
    with pytest.raises(ValueError, match="--edge-margin 0.0, this run has 0.3.*pass --edge-margin 0.0"):
        train(TrainConfig(**common, agent="privileged", teacher=ck, w_tyres_off=1.0, edge_margin=0.3,
                          out=str(tmp_path / "student3")))
    banded = train(TrainConfig(**common, agent="privileged", w_tyres_off=1.0, edge_margin=0.3,
                               out=str(tmp_path / "teacher_band")))["checkpoint"]
    with pytest.raises(ValueError, match="--edge-price flat, this run has rising.*pass --edge-price flat"):
        train(TrainConfig(**common, agent="privileged", teacher=banded, w_tyres_off=1.0, edge_margin=0.3,
                          edge_price="rising", out=str(tmp_path / "student4")))


def test_privileged_student_of_a_privileged_teacher_trains(tmp_path):
    """Another generation of the same agent: a fresh privileged actor distilled from a privileged teacher,
    its critics starting from the teacher's (a student of another seed, so not by chance)."""
    common = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear",
                  epochs=1, grad_steps_per_epoch=3, warmup_steps=50, num_envs=2, batch_size=16, eval_laps=0,
                  threads=1, replay_capacity=5000, progress=False, agent="privileged")
    ck = train(TrainConfig(**common, out=str(tmp_path / "teacher")))["checkpoint"]
    student = with_recipe(dict(common, recipe="teacher-student", teacher=ck, out=str(tmp_path / "student"),
                               critic_layer_norm=False, seed=1))     # another seed: another initialisation
    assert student.warmup_driver == "teacher" and student.agent_config().distil_weight == 1.0
    ck_s = train(student)["checkpoint"]
    t, s = (torch.load(f, map_location="cpu", weights_only=False)["learner"] for f in (ck, ck_s))
    gaps = [float((a - b).abs().max()) for a, b in zip(t["critics"].values(), s["critics"].values())]
    assert s["grad_steps"] == 3 and max(gaps) < 0.05, f"the critics did not start from the teacher's: {max(gaps)}"


def test_vision_student_of_a_vision_teacher_trains_and_a_privileged_one_is_refused(tmp_path):
    """Another generation of the vision agent: the teacher's actor labels the replay's images, its critics
    start the student's, it drives the warm-up from the image. A privileged student stores no images, so
    a vision teacher is refused with the reason."""
    common = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear",
                  epochs=1, grad_steps_per_epoch=3, warmup_steps=50, num_envs=2, batch_size=16, eval_laps=0,
                  threads=1, replay_capacity=5000, progress=False)
    ck = train(TrainConfig(**common, agent="vision", out=str(tmp_path / "teacher")))["checkpoint"]
    student = with_recipe(dict(common, recipe="teacher-student", agent="vision", teacher=ck, seed=1,
                               critic_layer_norm=False, out=str(tmp_path / "student")))
    summary = train(student)
    t, s = (torch.load(f, map_location="cpu", weights_only=False)["learner"] for f in (ck, summary["checkpoint"]))
    gaps = [float((a - b).abs().max()) for a, b in zip(t["critics"].values(), s["critics"].values())]
    assert s["grad_steps"] == 3 and max(gaps) < 0.05, f"the critics did not start from the teacher's: {max(gaps)}"
    with pytest.raises(ValueError, match="vision agent: it labels the replay's camera images"):
        train(TrainConfig(**common, agent="privileged", teacher=ck, out=str(tmp_path / "privileged")))
    with pytest.raises(ValueError, match="another camera image.*grayscale"):
        train(TrainConfig(**common, agent="vision", teacher=ck, env_options='{"grayscale": true}',
                          out=str(tmp_path / "grey")))


def test_exported_teacher_file_starts_a_student_and_a_policy_only_file_is_refused(tmp_path, capsys):
    """`pixelracer export --with-critics` keeps what a teacher needs (its actor and critics), so a student
    starts from the shipped file alone; a policy-only export has no critics to start from, and says so."""
    from pixelracer.cli import main
    common = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear",
                  epochs=1, grad_steps_per_epoch=3, warmup_steps=50, num_envs=2, batch_size=16, eval_laps=0,
                  threads=1, replay_capacity=5000, progress=False, agent="privileged")
    ck = train(TrainConfig(**common, out=str(tmp_path / "teacher")))["checkpoint"]
    teacher_file, policy_file = tmp_path / "teacher_file.pt", tmp_path / "policy_file.pt"
    assert main(["export", "--checkpoint", ck, "--out", str(teacher_file), "--with-critics", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["kept"] == ["actor", "avg_actor", "critics", "target_critics"]
    assert main(["export", "--checkpoint", ck, "--out", str(policy_file)]) == 0
    saved = torch.load(teacher_file, map_location="cpu", weights_only=False)
    assert saved["reason"] == "teacher" and "actor_opt" not in saved["learner"]
    student = with_recipe(dict(common, recipe="teacher-student", agent="vision", teacher=str(teacher_file), seed=1,
                               critic_layer_norm=False, out=str(tmp_path / "student")))
    s = torch.load(train(student)["checkpoint"], map_location="cpu", weights_only=False)["learner"]
    gaps = [float((a - b).abs().max()) for a, b in zip(saved["learner"]["critics"].values(), s["critics"].values())]
    assert s["grad_steps"] == 3 and max(gaps) < 0.05, f"the critics did not start from the teacher file's: {max(gaps)}"
    with pytest.raises(ValueError, match="holds no critics.*--with-critics"):
        train(TrainConfig(**dict(common, agent="vision"), teacher=str(policy_file), out=str(tmp_path / "refused")))
    assert main(["export", "--checkpoint", str(policy_file), "--out", str(tmp_path / "again.pt"), "--with-critics"]) == 2
    assert "holds no critics" in capsys.readouterr().err


def test_aux_course_head_trains_in_the_loop_and_resumes(tmp_path):
    """--aux-course-weight: the head's weights go into the run's checkpoint (not into the policy), and a
    resumed run continues them (its loss is TensorBoard's learner/aux_course_mse)."""
    common = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear",
                  agent="vision", grad_steps_per_epoch=5, warmup_steps=100, num_envs=2, batch_size=16,
                  eval_laps=0, threads=1, replay_capacity=5000, progress=False, out=str(tmp_path / "run"),
                  aux_course_weight=1.0)
    summary = train(TrainConfig(**common, epochs=1))
    ck = torch.load(summary["checkpoint"], map_location="cpu", weights_only=False)
    assert "course_head" in ck["learner"] and ck["agent_config"]["aux_course_weight"] == 1.0
    pol, _ = policy_from_checkpoint(summary["checkpoint"])
    assert not any("course_head" in k for k in pol.actor.state_dict())
    resumed = train(TrainConfig(**common, epochs=2, resume=True))
    ck2 = torch.load(resumed["checkpoint"], map_location="cpu", weights_only=False)
    assert ck2["learner"]["grad_steps"] == 10
    assert any(not torch.equal(a, b) for a, b in zip(ck["learner"]["course_head"].values(),
                                                     ck2["learner"]["course_head"].values()))


# ---- two teachers: each state labelled by the action the critics value highest ----
def test_q_filtered_labels_on_known_values():
    from pixelracer.agent.losses import q_filtered_labels
    actions = torch.tensor([[[0.1, 0.2], [0.3, 0.4], [0.5, 0.6]],        # teacher 0
                            [[-0.1, -0.2], [-0.3, -0.4], [-0.5, -0.6]]])  # teacher 1
    values = torch.tensor([[1.0, 5.0, 2.0], [3.0, 4.0, 2.0]])
    labels, choice = q_filtered_labels(actions, values)
    assert choice.tolist() == [1, 0, 0]                                    # the tie goes to the first
    assert torch.allclose(labels, torch.tensor([[-0.1, -0.2], [0.3, 0.4], [0.5, 0.6]]))
    with pytest.raises(ValueError, match=r"\(K, B, A\)"):
        q_filtered_labels(actions[0], values)


def test_two_teachers_label_each_state_with_the_critics_preferred_action():
    """With an extra teacher, the distillation label of each state is the teacher action of the higher
    clipped critic value, checked against the critics evaluated here, and the update reports the share."""
    torch.manual_seed(0)
    fast, slow = Actor("privileged", "compact", SHAPES), Actor("privileged", "compact", SHAPES)
    with torch.no_grad():
        fast.head[-1].bias.copy_(torch.tensor([0.6, 1.5, 0.0, 0.0]))
        slow.head[-1].bias.copy_(torch.tensor([-0.6, -1.5, 0.0, 0.0]))
    learner = QRSAC(AgentConfig.from_preset("compact", "vision", batch_size=32, distil_weight=1.0), SHAPES, seed=0)
    learner.set_teacher(fast, extra=[slow])
    obs = {k: torch.as_tensor(v) for k, v in _random_batch(np.random.default_rng(0))["obs"].items()}
    labels, choice = learner.teacher_labels(obs)
    with torch.no_grad():
        acts = [fast(obs).mode, slow(obs).mode]
        q = [torch.minimum(*(c(obs, a).mean(dim=1) for c in learner.critics)) for a in acts]
    want = torch.where((q[1] > q[0])[:, None], acts[1], acts[0])
    assert torch.equal(labels, want) and torch.equal(choice, (q[1] > q[0]).long())
    assert not torch.equal(acts[0], acts[1])
    metrics = learner.update(_random_batch(np.random.default_rng(1)))
    assert 0.0 <= metrics["distil_first_teacher_share"] <= 1.0
    single = QRSAC(AgentConfig.from_preset("compact", "vision", batch_size=32, distil_weight=1.0), SHAPES, seed=0)
    single.set_teacher(fast)
    assert single.teacher_labels(obs)[1] is None
    assert "distil_first_teacher_share" not in single.update(_random_batch(np.random.default_rng(1)))


def test_extra_teacher_trains_a_student_and_needs_a_teacher(tmp_path):
    """--extra-teacher through the trainer: a policy-only export is enough (its critics are not used), and
    without --teacher or distillation it is refused with the reason."""
    from pixelracer.train.checkpoint import export_policy
    common = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear",
                  epochs=1, grad_steps_per_epoch=3, warmup_steps=50, num_envs=2, batch_size=16, eval_laps=0,
                  threads=1, replay_capacity=5000, progress=False)
    a = train(TrainConfig(**common, agent="privileged", out=str(tmp_path / "a")))["checkpoint"]
    b = train(TrainConfig(**common, agent="privileged", seed=1, out=str(tmp_path / "b")))["checkpoint"]
    b_policy = str(tmp_path / "b_policy.pt")
    export_policy(b, b_policy)
    student = with_recipe(dict(common, recipe="teacher-student", agent="vision", teacher=a, extra_teacher=b_policy,
                               out=str(tmp_path / "student")))
    summary = train(student)
    hist = json.loads((tmp_path / "student" / "history.json").read_text())
    assert summary["grad_steps"] == 3 and hist
    saved = json.loads((tmp_path / "student" / "config.json").read_text())
    assert saved["extra_teacher"] == b_policy
    with pytest.raises(ValueError, match="--extra-teacher adds a second teacher"):
        TrainConfig(extra_teacher=b_policy)
    with pytest.raises(ValueError, match="--distil-weight > 0"):
        TrainConfig(teacher=a, extra_teacher=b_policy)
