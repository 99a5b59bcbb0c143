"""Training machinery: config and CLI, checkpoints (round-trip, atomic, resume), eval, clear errors."""
import json
import os

import numpy as np
import pytest

from pixelracer.cli import main
from pixelracer.train import TrainConfig, policy_from_checkpoint, train
from pixelracer.train.checkpoint import load_checkpoint

OVAL = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear")
TINY = dict(OVAL, agent="privileged", num_envs=4, chunk_steps=4, warmup_steps=64, grad_steps_per_epoch=12,
            batch_size=16, replay_capacity=4000, eval_laps=1, eval_max_lap_s=5.0, threads=1, progress=False,
            log_every=5)


def test_config_defaults_and_errors():
    c = TrainConfig()
    assert c.agent == "vision" and c.preset == "compact" and c.epoch_steps == 1000
    assert TrainConfig(preset="paper").epoch_steps == 6000
    assert TrainConfig(preset="paper").agent_config().batch_size == 512
    assert not TrainConfig(agent="privileged").uses_image and TrainConfig().uses_image
    with pytest.raises(ValueError, match="unknown agent variant"):
        TrainConfig(agent="pixels")
    with pytest.raises(ValueError, match="needs images"):
        TrainConfig(agent="vision", image=False)
    r = TrainConfig(agent="privileged").resolved()
    assert r["agent_config"]["n_step"] == 7 and r["env_config"]["image"] is False
    # reward weights reach the env (default: the paper's 10 and 10)
    assert TrainConfig().env_config().reward.w_off_course == 10.0
    rw = TrainConfig(w_off_course=40.0, w_wall=20.0).env_config().reward
    assert (rw.w_off_course, rw.w_wall, rw.w_steer_change) == (40.0, 20.0, 3.0)
    with pytest.raises(ValueError, match="w_off_course must be a finite weight >= 0"):
        TrainConfig(w_off_course=-1.0)


def test_learning_rate_schedule():
    assert TrainConfig().lr_scale(5.0) == 1.0                                # constant by default (the paper)
    c = TrainConfig(hours=2.0, lr_final=0.2, lr_decay_start=1.0)
    assert [c.lr_scale(h) for h in (0.0, 0.5, 1.0)] == [1.0, 1.0, 1.0]     # flat until the decay starts
    assert c.lr_scale(1.5) == pytest.approx(0.6) and c.lr_scale(2.0) == pytest.approx(0.2)
    assert c.lr_scale(3.0) == pytest.approx(0.2)                             # held after --hours (a resume past it)
    assert TrainConfig(hours=4.0, lr_final=0.5).lr_scale(1.0) == pytest.approx(0.875)
    with pytest.raises(ValueError, match="lr_final must lie in"):
        TrainConfig(hours=1.0, lr_final=0.0)
    with pytest.raises(ValueError, match="needs a wall-clock budget"):
        TrainConfig(lr_final=0.5)
    with pytest.raises(ValueError, match="lr_decay_start must lie in"):
        TrainConfig(hours=1.0, lr_final=0.5, lr_decay_start=1.0)
    with pytest.raises(ValueError, match="actor_avg_tau must lie in"):
        TrainConfig(actor_avg_tau=1.5).agent_config()
    assert TrainConfig().agent_config().actor_avg_tau == 0.001
    assert TrainConfig(preset="paper").agent_config().actor_avg_tau == 0.0   # the paper evaluates its actor


def test_checkpoint_round_trip_and_resume(tmp_path):
    out = str(tmp_path / "run")
    s1 = train(TrainConfig(**TINY, epochs=1, out=out))
    assert s1["epochs"] == 1 and s1["grad_steps"] == 12 and not s1["interrupted"]
    for f in ("config.json", "last.pt", "history.json", "summary.json"):
        assert os.path.isfile(os.path.join(out, f))
    assert not [f for f in os.listdir(out) if ".tmp" in f]           # atomic writes leave no temp files
    cfgj = json.load(open(os.path.join(out, "config.json")))
    assert cfgj["agent_config"]["variant"] == "privileged" and cfgj["replay"]["capacity"] == 4000
    assert os.listdir(os.path.join(out, "tb"))                        # TensorBoard events
    # round trip: the policy from the file acts exactly like the learner's actor
    ck = load_checkpoint(os.path.join(out, "last.pt"))
    pol, _ = policy_from_checkpoint(os.path.join(out, "last.pt"))
    from pixelracer.agent import QRSAC, AgentConfig
    learner = QRSAC(AgentConfig(**ck["agent_config"]), ck["obs_shapes"], ck["proprio_names"])
    learner.load_state_dict(ck["learner"])
    rng = np.random.default_rng(0)
    obs = {"proprio": rng.normal(size=(5, 17)).astype(np.float32), "course": rng.normal(size=(5, 531)).astype(np.float32)}
    assert pol.weights == "average" and "avg_actor" in ck["learner"]       # compact keeps an averaged actor
    assert np.array_equal(pol.act(obs, True), learner.make_policy(average=True).act(obs, True))
    cur, _ = policy_from_checkpoint(os.path.join(out, "last.pt"), weights="current")
    assert cur.weights == "current"
    assert np.array_equal(cur.act(obs, True), learner.make_policy().act(obs, True))
    assert not np.array_equal(cur.act(obs, True), pol.act(obs, True))    # 12 steps apart from the average
    with pytest.raises(ValueError, match="allowed: average, current"):
        policy_from_checkpoint(os.path.join(out, "last.pt"), weights="best")
    assert learner.grad_steps == 12
    # an existing run folder without --resume is refused
    with pytest.raises(FileExistsError, match="--resume"):
        train(TrainConfig(**TINY, epochs=1, out=out))
    # resume continues the counters and the history
    s2 = train(TrainConfig(**TINY, epochs=2, out=out, resume=True))
    assert s2["epochs"] == 2 and s2["grad_steps"] == 24 and s2["env_steps"] > s1["env_steps"]
    hist = json.load(open(os.path.join(out, "history.json")))["history"]
    assert [h["epoch"] for h in hist] == [1, 2] and "eval_progress_m" in hist[0]
    # best.pt only once an evaluation drove a valid lap
    any_valid = any(h.get("eval_best_valid_lap_s") is not None for h in hist)
    assert os.path.isfile(os.path.join(out, "best.pt")) == any_valid


def test_a_resume_without_the_saved_replay_refills_it_before_learning():
    from pixelracer.train.loop import learning_starts
    assert learning_starts(256, 300_000, 40_000, resumed_without_replay=False) == 256
    assert learning_starts(256, 300_000, 40_000, resumed_without_replay=True) == 40_000
    assert learning_starts(256, 10_000, 40_000, resumed_without_replay=True) == 10_000    # capped by capacity
    assert learning_starts(256, 300_000, 0, resumed_without_replay=True) == 256          # at least a batch


def test_resume_restores_the_learner_exactly(tmp_path):
    out = str(tmp_path / "run")
    train(TrainConfig(**TINY, epochs=1, out=out))
    ck1 = load_checkpoint(os.path.join(out, "last.pt"))
    train(TrainConfig(**TINY, epochs=1, out=out, resume=True))      # already done: nothing more to train
    ck2 = load_checkpoint(os.path.join(out, "last.pt"))
    assert ck2["train_state"]["grad_steps"] == ck1["train_state"]["grad_steps"]
    for k, v in ck1["learner"]["actor"].items():
        assert np.array_equal(v.numpy(), ck2["learner"]["actor"][k].numpy())


def test_cli_train_eval_and_errors(tmp_path, capsys):
    out = str(tmp_path / "cli")
    args = ["train", "--track", "oval", "--car", "alfa_romeo_4c", "--tyre", "sport_medium", "--condition", "day_clear",
            "--agent", "privileged", "--num-envs", "4", "--chunk-steps", "4", "--warmup-steps", "64",
            "--grad-steps-per-epoch", "8", "--batch-size", "16", "--replay-capacity", "4000", "--eval-laps", "1",
            "--eval-max-lap-s", "5", "--threads", "1", "--no-progress", "--epochs", "1", "--out", out, "--json"]
    # the dataclass's scenario default (monza) is overridden by the track/car/tyre/condition given
    assert main(args) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["epochs"] == 1
    assert main(args) == 2
    assert "exists; pass --resume" in capsys.readouterr().err
    assert main(["eval", "--checkpoint", os.path.join(out, "last.pt"), "--laps", "1", "--max-lap-s", "5", "--json"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert ev["agent"] == "privileged" and ev["laps_requested"] == 1 and "reference" in ev
    assert "valid_laps" in ev and "best_valid_lap_s" in ev and "protocol" in ev
    assert len(ev["off_course_s"]) == len(ev["wall_contact_s"]) == ev["laps_completed"]
    assert len(ev["off_course_at_m"]) == len(ev["wall_contact_at_m"]) == ev["laps_completed"]
    # no lap of the oval fits in 5 s: the run ends on the lap time limit, and the text says where
    assert ev["stop_reason"] == "lap time limit" and ev["stop"]["s_m"] >= 0.0
    assert main(["eval", "--checkpoint", os.path.join(out, "last.pt"), "--laps", "1", "--max-lap-s", "5"]) == 0
    text = capsys.readouterr().out
    assert "laps: 0 of 1 completed" in text and "ended in" in text and "lap time limit (5 s)" in text
    assert main(["eval", "--checkpoint", str(tmp_path / "nothing.pt")]) == 2
    assert "no checkpoint" in capsys.readouterr().err
    assert main(["train", "--out", str(tmp_path / "none"), "--resume"]) == 2
    assert "--resume" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["train", "--agent", "pixels"])
    assert "invalid choice: 'pixels'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["train", "--preset", "huge"])
    assert "invalid choice: 'huge'" in capsys.readouterr().err


def test_replay_budget_error_before_training(tmp_path, capsys):
    rc = main(["train", "--track", "oval", "--car", "alfa_romeo_4c", "--tyre", "sport_medium", "--condition",
               "day_clear", "--agent", "privileged", "--replay-capacity", "2000000000", "--out", str(tmp_path / "big"),
               "--no-progress"])
    assert rc == 2
    assert "RAM is available" in capsys.readouterr().err


def test_new_best_only_on_a_faster_valid_lap():
    from pixelracer.train.loop import is_new_best
    state: dict = {}
    assert not is_new_best(state, {"epoch": 1, "eval_best_valid_lap_s": None})   # no valid lap
    assert is_new_best(state, {"epoch": 2, "eval_best_valid_lap_s": 150.0})
    assert not is_new_best(state, {"epoch": 3, "eval_best_valid_lap_s": 151.0})
    assert not is_new_best(state, {"epoch": 4, "eval_best_valid_lap_s": 150.0})  # ties keep the older
    assert is_new_best(state, {"epoch": 5, "eval_best_valid_lap_s": 140.5})
    assert state == {"best_valid_lap_s": 140.5, "best_epoch": 5}


def test_reference_times_for_a_custom_track_car_and_tyre():
    from pixelracer.train import reference_times
    ref = reference_times("monza", track="oval", car="alfa_romeo_4c", tyre="sport_medium")
    assert ref["available"] and ref["track"] == "oval" and ref["car"] == "alfa_romeo_4c"
    assert 15.0 < ref["reference_lap_s"] < ref["builtin_ai_best_lap_s"] < 40.0
    assert not reference_times(None)["available"]


def test_learning_rate_schedule_in_gradient_steps():
    c = TrainConfig(epochs=10, grad_steps_per_epoch=100, lr_final=0.2, lr_decay_start_step=500)
    assert [c.lr_scale(99.0, g) for g in (0, 250, 500)] == [1.0, 1.0, 1.0]   # hours do not matter
    assert c.lr_scale(0.0, 750) == pytest.approx(0.6) and c.lr_scale(0.0, 1000) == pytest.approx(0.2)
    assert c.lr_scale(0.0, 5000) == pytest.approx(0.2)                        # held after --epochs
    hourly = TrainConfig(hours=2.0, epochs=10, grad_steps_per_epoch=100, lr_final=0.2, lr_decay_start=1.0)
    assert hourly.lr_scale(0.5, 900) == 1.0                                   # the hours' schedule ignores steps
    base = dict(epochs=10, grad_steps_per_epoch=100, lr_final=0.2, lr_decay_start_step=500)
    for bad, match in [(dict(epochs=0, hours=1.0), "give --epochs"), (dict(lr_decay_start_step=1000), r"\[0, epochs"),
                       (dict(lr_decay_start_step=-1), r"\[0, epochs"), (dict(lr_final=1.0), "--lr-final F"),
                       (dict(hours=2.0, lr_decay_start=1.0), "not both")]:
        with pytest.raises(ValueError, match=match):
            TrainConfig(**(base | bad))


def test_learning_rate_decay_can_end_before_the_budget_and_hold():
    c = TrainConfig(epochs=10, grad_steps_per_epoch=100, lr_final=0.2, lr_decay_start_step=400,
                    lr_decay_end_step=600)
    assert [c.lr_scale(0.0, g) for g in (400, 500, 600, 800, 1000)] == pytest.approx([1.0, 0.6, 0.2, 0.2, 0.2])
    base = dict(epochs=10, grad_steps_per_epoch=100, lr_final=0.2, lr_decay_start_step=400)
    for end in (400, 300, 1001):
        with pytest.raises(ValueError, match=r"lr_decay_end_step must lie in \(lr_decay_start_step = 400, "):
            TrainConfig(**base, lr_decay_end_step=end)
    with pytest.raises(ValueError, match="give --lr-decay-start-step too"):
        TrainConfig(epochs=10, lr_decay_end_step=600)


def test_critic_hidden_option_reaches_the_agent():
    assert TrainConfig(critic_hidden="512,512,512").agent_config().critic_hidden == (512, 512, 512)
    assert TrainConfig().agent_config().critic_hidden is None                # the preset's
    for bad in ("512,x", "512,0", ""):
        with pytest.raises(ValueError, match="critic_hidden"):
            TrainConfig(critic_hidden=bad)


def test_n_step_option_reaches_the_learner_and_the_replay(tmp_path, capsys, monkeypatch):
    """--n-step sets the critics' return window: the agent's config, and the replay the loop builds."""
    from pixelracer.agent import replay as replay_module
    assert TrainConfig(n_step=20).agent_config().n_step == 20
    assert TrainConfig().agent_config().n_step == 7                           # the paper's
    built = []
    original = replay_module.SequenceReplay.__init__

    def recording_init(self, *args, **kwargs):
        original(self, *args, **kwargs)
        built.append(self.n_step)
    monkeypatch.setattr(replay_module.SequenceReplay, "__init__", recording_init)
    cfg = TrainConfig(**OVAL, agent="privileged", n_step=3, epochs=1, grad_steps_per_epoch=2, warmup_steps=60,
                      num_envs=2, batch_size=16, eval_laps=0, threads=1, replay_capacity=5000, progress=False,
                      out=str(tmp_path / "run"))
    ck = load_checkpoint(train(cfg)["checkpoint"])
    assert ck["agent_config"]["n_step"] == 3 and built == [3]
    assert main(["train", "--n-step", "0", "--out", str(tmp_path / "bad")]) == 2
    assert "n_step must be >= 1 control step, got 0" in capsys.readouterr().err


def test_gamma_option_reaches_the_learner(capsys, tmp_path):
    """--gamma sets the discount of the agent's config; outside (0, 1] it is a clear error."""
    assert TrainConfig(gamma=0.98).agent_config().gamma == 0.98
    assert TrainConfig().agent_config().gamma == 0.9896                       # the paper's
    assert main(["train", "--gamma", "1.5", "--out", str(tmp_path / "bad")]) == 2
    assert "gamma must lie in (0, 1], got 1.5" in capsys.readouterr().err
