"""Distributed training on Ray (docs/distributed.md): both modes train, a killed worker is restarted,
resume continues the counters, and a Ctrl-C'd run leaves no Ray processes behind.

Tiny runs on the oval (privileged agent, compact preset): 2 workers x 2 cars, 40 gradient steps an epoch.
"""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

ray = pytest.importorskip("ray")

from pixelracer.train import TrainConfig, train  # noqa: E402
from pixelracer.train.checkpoint import load_checkpoint  # noqa: E402
from pixelracer.train.distributed import DistributedTrainer  # noqa: E402

OVAL = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear")
TINY = dict(OVAL, agent="privileged", preset="compact", num_envs=2, chunk_steps=4, warmup_steps=64,
            grad_steps_per_epoch=40, batch_size=16, replay_capacity=4000, eval_laps=1, eval_max_lap_s=5.0,
            threads=1, progress=False, log_every=10, workers=2, worker_cpus=0.5, publish_every=8)


@pytest.fixture(scope="module")
def ray_local():
    """One local Ray instance for the module (train() uses it and leaves it running)."""
    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level="WARNING")
    yield
    if started:
        ray.shutdown()


def _initial_actor(cfg: TrainConfig):
    from pixelracer.agent import QRSAC
    from pixelracer.env import RacingVectorEnv
    env = RacingVectorEnv(1, cfg.env_config())
    space = env.single_observation_space
    learner = QRSAC(cfg.agent_config(), {k: tuple(space[k].shape) for k in space.spaces}, list(env.proprio_names),
                    seed=cfg.seed)
    return learner.policy_weights()


def _changed(a: dict, b: dict) -> bool:
    return any(not np.array_equal(a[k].numpy(), b[k].numpy()) for k in a)


def _actor(out: str) -> dict:
    return load_checkpoint(os.path.join(out, "last.pt"))["learner"]["actor"]


def test_config_options_and_errors():
    from pixelracer.train.config import add_arguments, from_args
    import argparse
    p = argparse.ArgumentParser()
    add_arguments(p)
    cfg = from_args(p.parse_args(["--workers", "3", "--sync", "--ray-address", "auto", "--publish-every", "5"]))
    assert (cfg.workers, cfg.sync, cfg.ray_address, cfg.publish_every) == (3, True, "auto", 5)
    assert TrainConfig().workers == 0 and not TrainConfig().sync           # the single-process loop by default
    with pytest.raises(ValueError, match="need --workers"):
        TrainConfig(ray_address="auto")
    with pytest.raises(ValueError, match="need --workers"):
        TrainConfig(sync=True)


def _ray_pids() -> set[int]:
    r = subprocess.run(["pgrep", "-f", "raylet|gcs_server|ray::"], capture_output=True, text=True)
    return {int(x) for x in r.stdout.split()}


@pytest.mark.parametrize("how", ["ctrl-c", "sigterm"])
def test_ctrl_c_shuts_down_and_leaves_no_ray_processes(tmp_path, how):
    """A CLI run with its own local Ray, interrupted like a terminal Ctrl-C (SIGINT to its process group)
    or stopped like `kill PID` (SIGTERM to the process): a checkpoint, a summary, no Ray left."""
    before = _ray_pids()
    out = str(tmp_path / "cli")
    args = ["train", "--track", "oval", "--car", "alfa_romeo_4c", "--tyre", "sport_medium", "--condition", "day_clear",
            "--agent", "privileged", "--num-envs", "2", "--chunk-steps", "4", "--warmup-steps", "64",
            "--grad-steps-per-epoch", "20", "--batch-size", "16", "--replay-capacity", "4000", "--eval-laps", "0",
            "--threads", "1", "--no-progress", "--epochs", "100000", "--workers", "1", "--worker-cpus", "0.5",
            "--out", out, "--json"]
    code = f"import sys; from pixelracer.cli import main; sys.exit(main({args!r}))"
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        deadline = time.time() + 120
        hist = os.path.join(out, "history.json")
        while time.time() < deadline and proc.poll() is None and not os.path.isfile(hist):
            time.sleep(0.5)                                 # the first epoch's checkpoint: training runs
        assert proc.poll() is None, proc.communicate()
        assert _ray_pids() - before, "the run started no Ray processes"
        if how == "ctrl-c":
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 0, stderr[-3000:]
    summary = json.loads(stdout[stdout.index("{"):])
    assert summary["interrupted"] and summary["grad_steps"] >= 20
    assert ("SIGINT" if how == "ctrl-c" else "SIGTERM") + ": stopping training" in stderr
    assert load_checkpoint(os.path.join(out, "last.pt"))["reason"] == "interrupted"
    deadline = time.time() + 30
    while time.time() < deadline and (_ray_pids() - before):
        time.sleep(0.5)
    left = _ray_pids() - before
    assert not left, subprocess.run(["ps", "-o", "pid,args", "-p", ",".join(map(str, left))],
                                    capture_output=True, text=True).stdout


def test_rollout_worker_chunks_without_ray():
    """The worker class on its own: uint8 images, version tags, its own streams, weights loaded once per version."""
    from pixelracer.train.workers import RolloutWorker
    cfg = TrainConfig(**dict(TINY, agent="vision"))
    w = RolloutWorker(cfg.env_config(), cfg.agent_config(), 2, stream_offset=4, seed=3, worker_index=2)
    weights = w.policy.actor.state_dict()
    r1 = w.collect([weights], 7, 2)
    chunk = r1["chunk"]
    assert chunk.obs["image"].dtype == np.uint8 and chunk.obs["image"].shape[:2] == (2, 2)
    assert list(chunk.stream_ids) == [4, 5] and chunk.fresh
    assert r1["version"] == 7 and chunk.policy_version == 7 and w.weight_loads == 1
    r2 = w.collect([weights], 7, 2)
    assert w.weight_loads == 1 and not r2["chunk"].fresh                  # same version: no reload
    w.collect([weights], 9, 2)
    assert w.weight_loads == 2


def test_synchronous_mode_trains(ray_local, tmp_path):
    out = str(tmp_path / "sync")
    cfg = TrainConfig(**TINY, sync=True, epochs=1, out=out)
    s = train(cfg)
    assert s["mode"] == "sync" and s["epochs"] == 1 and s["grad_steps"] == 40 and not s["interrupted"]
    assert s["worker_restarts"] == 0 and s["median_weight_lag"] == 0 and s["max_weight_lag"] == 0
    assert s["env_steps_per_s"] > 0 and s["grad_steps_per_s"] > 0
    assert _changed(_initial_actor(cfg), _actor(out))                     # the learner's weights moved
    conf = json.load(open(os.path.join(out, "config.json")))
    assert conf["replay"]["streams"] == 4 and conf["distributed"]["mode"] == "sync"
    hist = json.load(open(os.path.join(out, "history.json")))["history"]
    assert hist[0]["eval_policy_version"] == 40 and "eval_progress_m" in hist[0]   # evaluated by the eval worker


def test_asynchronous_mode_trains_and_resumes(ray_local, tmp_path):
    out = str(tmp_path / "async")
    cfg = TrainConfig(**TINY, epochs=1, out=out)
    s1 = train(cfg)
    assert s1["mode"] == "async" and s1["epochs"] == 1 and s1["grad_steps"] == 40
    assert s1["median_weight_lag"] is not None and s1["median_weight_lag"] >= 0 and s1["publishes"] >= 40 // 8
    a1 = _actor(out)
    assert _changed(_initial_actor(cfg), a1)
    # resume: the counters and the history continue
    s2 = train(TrainConfig(**TINY, epochs=2, out=out, resume=True))
    assert s2["epochs"] == 2 and s2["grad_steps"] == 80 and s2["env_steps"] > s1["env_steps"]
    assert s2["run_grad_steps"] == 40
    assert _changed(a1, _actor(out))
    hist = json.load(open(os.path.join(out, "history.json")))["history"]
    assert [h["epoch"] for h in hist] == [1, 2] and [h["grad_steps"] for h in hist] == [40, 80]


@pytest.mark.parametrize("sync", [False, True], ids=["async", "sync"])
def test_killed_worker_is_restarted(ray_local, tmp_path, sync):
    out = str(tmp_path / "kill")
    seen: dict = {}

    def kill_once(trainer):
        if not seen and trainer.state["grad_steps"] >= 10:
            seen["count"] = trainer.replay.count.copy()
            seen["added"] = trainer.replay.transitions_added
            ray.kill(trainer.rollout_actors[0])

    trainer = DistributedTrainer(TrainConfig(**dict(TINY, eval_laps=0), sync=sync, epochs=1, out=out), callback=kill_once)
    s = trainer.run()
    assert seen, "the worker was never killed"
    assert s["worker_restarts"] == 1 and s["epochs"] == 1 and s["grad_steps"] == 40 and not s["interrupted"]
    assert load_checkpoint(os.path.join(out, "last.pt"))["train_state"]["worker_restarts"] == 1
    # nothing stored was lost: every stream only grew, and the killed worker's streams got new data
    assert (trainer.replay.count >= seen["count"]).all()
    assert trainer.replay.transitions_added == s["env_steps"] > seen["added"]
    if sync:   # each round waits for every worker: the new worker 0 has delivered chunks to its streams
        assert (trainer.replay.count[:2] > seen["count"][:2]).all()
    # reported in TensorBoard
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    acc = EventAccumulator(os.path.join(out, "tb"))
    acc.Reload()
    assert max(e.value for e in acc.Scalars("workers/restarts")) == 1


def test_stop_request_records_a_signal_instead_of_raising():
    from pixelracer.train.distributed import StopRequest
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    with StopRequest() as stop:
        assert stop.active and stop.signal is None
        signal.raise_signal(signal.SIGINT)                  # no KeyboardInterrupt
        signal.raise_signal(signal.SIGTERM)                 # the first signal is the one kept
        assert stop.signal == "SIGINT"
    assert not stop.active
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
