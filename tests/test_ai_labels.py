"""DAgger through the replay with the built-in AI (`--ai-label-weight`): the collector labels every
state it visits with the AI's action, the replay keeps the label as the observation key `ai_action`,
and the learner pulls its actor toward it."""
from pathlib import Path

import numpy as np
import pytest
import torch

from pixelracer.agent import QRSAC, AgentConfig
from pixelracer.agent.replay import AI_ACTION_KEY
from pixelracer.env import EnvConfig, RacingVectorEnv
from pixelracer.train import TrainConfig, train
from pixelracer.train.collector import Collector
from pixelracer.train.demo import DemoDriver

DATA = Path(__file__).parent / "data"
OVAL = dict(scenario=None, track="oval", car=str(DATA / "quick_shift_4c.yaml"),
            tyre=str(DATA / "road_sport_medium.yaml"), condition="day_clear")


class CountingLabeller:
    """Labels step t of car e with (t / 100, e / 10) and records which cars it was told had ended."""

    def __init__(self, n):
        self.t, self.n, self.ended = 0, n, []

    def __call__(self, obs, infos):
        assert len(obs["proprio"]) == self.n and "position" in infos
        out = np.stack([np.full(self.n, self.t / 100), np.arange(self.n) / 10], axis=1).astype(np.float32)
        self.t += 1
        return out

    def episodes_ended(self, cars):
        self.ended.append(np.asarray(cars).tolist())


def _env(n=3, **kw):
    return RacingVectorEnv(n, EnvConfig(**OVAL, image=False, **kw))


def test_collector_stores_the_labeller_s_action_for_every_state():
    env = _env(3, episode_seconds=1.0)         # 10 steps: episodes end inside the chunk
    lab = CountingLabeller(3)
    col = Collector(env, policy=None, keys=("proprio", "course"), seed=0, labeller=lab)
    chunk = col.collect(14, random_actions=True)
    labels = chunk.obs[AI_ACTION_KEY]
    assert labels.shape == (14, 3, 2) and labels.dtype == np.float32
    # the labeller is told of the first reset too (all cars), then of each ended episode
    assert lab.ended[0] == [0, 1, 2] and any(len(e) for e in lab.ended[1:])
    assert np.allclose(labels[:, :, 0], (np.arange(14) / 100)[:, None])
    assert np.allclose(labels[:, :, 1], np.arange(3) / 10)
    k = len(chunk.final_index)
    assert k > 0 and chunk.final_obs[AI_ACTION_KEY].shape == (k, 2)


def test_collector_without_labeller_stores_no_label():
    chunk = Collector(_env(2), policy=None, keys=("proprio", "course"), seed=0).collect(3, random_actions=True)
    assert AI_ACTION_KEY not in chunk.obs and AI_ACTION_KEY not in chunk.final_obs


def test_noise_free_ai_labels_are_actions_and_repeat():
    env = _env(2)
    obs, infos = env.reset(seed=3)
    a1 = DemoDriver(env, noise=0.0)(obs, infos)
    a2 = DemoDriver(env, noise=0.0)(obs, infos)
    assert a1.shape == (2, 2) and np.all(np.abs(a1) <= 1.0)
    np.testing.assert_array_equal(a1, a2)
    assert a1[:, 1].max() > 0.0                    # from a standing start the AI asks for throttle


def _random_batch(rng, b=32):
    def obs():
        return {"proprio": rng.normal(size=(b, 17)).astype(np.float32),
                "course": (rng.normal(size=(b, 531)) * 20).astype(np.float32),
                AI_ACTION_KEY: np.tile(np.float32([-0.5, 0.8]), (b, 1))}
    return {"obs": obs(), "next_obs": obs(), "action": rng.uniform(-1, 1, (b, 2)).astype(np.float32),
            "returns": rng.normal(size=b).astype(np.float32), "discount": np.full(b, 0.93, np.float32),
            "steps": np.full(b, 7)}


def test_actor_is_pulled_toward_the_ai_labels():
    cfg = AgentConfig.from_preset("compact", "privileged", batch_size=32, ai_label_weight=50.0)
    learner = QRSAC(cfg, {"proprio": (17,), "course": (531,)}, seed=0)
    batch = _random_batch(np.random.default_rng(0))
    obs = {k: torch.as_tensor(v) for k, v in batch["obs"].items()}
    for _ in range(150):
        m = learner.update(batch)
    assert m["ai_label_weight"] == 50.0 and m["ai_label_mse"] < 0.01
    with torch.no_grad():
        mode = learner.actor(obs).mode.numpy()
    assert np.abs(mode - [-0.5, 0.8]).max() < 0.1
    # without the weight, the labels in the batch are ignored
    plain = QRSAC(AgentConfig.from_preset("compact", "privileged", batch_size=32), {"proprio": (17,), "course": (531,)})
    assert "ai_label_mse" not in plain.update(batch)


def test_steer_only_ai_labels_leave_the_pedal_alone():
    cfg = AgentConfig.from_preset("compact", "privileged", batch_size=32, ai_label_weight=50.0,
                                  ai_label_action="steer")
    learner = QRSAC(cfg, {"proprio": (17,), "course": (531,)}, seed=0)
    batch = _random_batch(np.random.default_rng(0))
    obs = {k: torch.as_tensor(v) for k, v in batch["obs"].items()}
    for _ in range(150):
        m = learner.update(batch)
    with torch.no_grad():
        mode = learner.actor(obs).mode.numpy()
    assert m["ai_label_mse"] < 0.01
    assert np.abs(mode[:, 0] + 0.5).max() < 0.1              # steering on the label
    assert np.abs(mode[:, 1] - 0.8).mean() > 0.2              # the pedal is the critics', not the label's
    with pytest.raises(ValueError, match="ai_label_action"):
        AgentConfig(ai_label_action="throttle")
    assert TrainConfig(ai_label_weight=1.0, ai_label_action="steer").agent_config().ai_label_action == "steer"


def test_ai_label_weight_schedule_and_validation():
    cfg = AgentConfig(ai_label_weight=2.0, ai_label_weight_final=0.5, ai_label_steps=100)
    assert cfg.ai_label_weight_at(0) == 2.0
    assert cfg.ai_label_weight_at(50) == pytest.approx(1.25)
    assert cfg.ai_label_weight_at(10_000) == pytest.approx(0.5)
    assert AgentConfig(ai_label_weight=0.3).ai_label_weight_at(10_000) == 0.3
    with pytest.raises(ValueError, match="ai_label_weight"):
        AgentConfig(ai_label_weight=-1.0)
    with pytest.raises(ValueError, match="ai_label_steps"):
        AgentConfig(ai_label_steps=-5)
    with pytest.raises(ValueError, match="--ai-label-weight"):
        TrainConfig(ai_label_weight=1.0, workers=2)
    assert TrainConfig(ai_label_weight=1.0, ai_label_steps=10).agent_config().ai_label_steps == 10


def test_training_with_ai_labels_keeps_them_in_the_replay(tmp_path):
    cfg = TrainConfig(**OVAL, agent="privileged", preset="compact", num_envs=4, chunk_steps=8, warmup_steps=256,
                      warmup_driver="builtin", utd=0.25, batch_size=32, grad_steps_per_epoch=40, epochs=1,
                      eval_laps=0, threads=1, replay_capacity=5000, progress=False, seed=0, save_replay=True,
                      ai_label_weight=1.0, out=str(tmp_path / "run"))
    summary = train(cfg)
    assert summary["grad_steps"] == 40
    stored = np.load(tmp_path / "run" / "replay.npz")
    names = [n for n in stored.files if AI_ACTION_KEY in n]
    assert names, stored.files
    labels = stored[names[0]]
    assert np.isfinite(labels).all() and np.abs(labels).max() <= 1.0 and np.abs(labels).max() > 0.0
