"""Snapshots of a run (--snapshot-steps) and branches from them (--branch-from)."""
import json
import os

import pytest
import torch

from pixelracer.train import TrainConfig
from pixelracer.train.loop import train

OVAL = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear")
TINY = dict(**OVAL, agent="privileged", warmup_steps=200, num_envs=2, batch_size=16, grad_steps_per_epoch=10,
            utd=0.25, eval_laps=0, threads=1, replay_capacity=5_000, progress=False)


def test_snapshot_options_are_checked():
    with pytest.raises(ValueError, match="separated by commas"):
        TrainConfig(**OVAL, snapshot_steps="40k")
    with pytest.raises(ValueError, match=">= 1"):
        TrainConfig(**OVAL, snapshot_steps="0")
    assert TrainConfig(**OVAL, snapshot_steps="500, 100,500").snapshot_step_list() == [100, 500]
    with pytest.raises(ValueError, match="single-process"):
        TrainConfig(**OVAL, snapshot_steps="100", workers=2)
    with pytest.raises(ValueError, match="give one of them"):
        TrainConfig(**OVAL, branch_from="x", resume=True)


def _actor_weights(path: str) -> dict:
    ck = torch.load(path, map_location="cpu", weights_only=False)
    return {k: v for k, v in ck["learner"]["actor"].items()}


def test_two_branches_of_a_snapshot_are_identical_and_continue_its_history(tmp_path, monkeypatch):
    from pixelracer.train import loop
    monkeypatch.setattr(loop, "is_new_best", lambda state, entry: entry["epoch"] == 1)   # best.pt at epoch 1
    run = str(tmp_path / "run")
    train(TrainConfig(**TINY, epochs=2, snapshot_steps="10", out=run))
    assert torch.load(os.path.join(run, "best.pt"), weights_only=False)["train_state"]["epoch"] == 1
    snap = os.path.join(run, "snapshots", "step_10")
    assert sorted(os.listdir(snap)) == ["best.pt", "config.json", "history.json", "last.pt", "replay.npz"]
    assert [e["grad_steps"] for e in json.load(open(os.path.join(snap, "history.json")))["history"]] == [10]

    branches = [str(tmp_path / f"branch{i}") for i in range(2)]
    for out in branches:
        summary = train(TrainConfig(**TINY, epochs=3, branch_from=snap, out=out))
        assert summary["grad_steps"] == 30 and summary["epochs"] == 3
    assert os.path.isfile(os.path.join(branches[0], "best.pt"))              # the snapshot's best epoch, kept
    history = json.load(open(os.path.join(branches[0], "history.json")))["history"]
    assert [e["grad_steps"] for e in history] == [10, 20, 30]
    assert json.load(open(os.path.join(branches[0], "config.json")))["branched_from"]["grad_steps"] == 10
    a, b = (_actor_weights(os.path.join(out, "last.pt")) for out in branches)
    assert all(torch.equal(a[k], b[k]) for k in a)                         # paired: step for step the same
    snap_actor = _actor_weights(os.path.join(snap, "last.pt"))
    assert not all(torch.equal(a[k], snap_actor[k]) for k in a)           # and they did learn past it


def test_branching_needs_a_snapshot_and_a_new_folder(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such folder"):
        train(TrainConfig(**TINY, epochs=1, branch_from=str(tmp_path / "nothing"), out=str(tmp_path / "b")))
    (tmp_path / "notsnap").mkdir()
    with pytest.raises(FileNotFoundError, match="replay.npz missing"):
        train(TrainConfig(**TINY, epochs=1, branch_from=str(tmp_path / "notsnap"), out=str(tmp_path / "b")))
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    for f in ("last.pt", "replay.npz"):
        (tmp_path / "notsnap" / f).write_text("")
    with pytest.raises(FileExistsError, match="new --out for the branch"):
        train(TrainConfig(**TINY, epochs=1, branch_from=str(tmp_path / "notsnap"), out=str(tmp_path / "full")))


def test_a_branch_resumes_from_its_own_checkpoint(tmp_path):
    from pixelracer.cli import main
    run, branch = str(tmp_path / "run"), str(tmp_path / "branch")
    train(TrainConfig(**TINY, epochs=1, snapshot_steps="10", out=run))
    train(TrainConfig(**TINY, epochs=2, branch_from=os.path.join(run, "snapshots", "step_10"), out=branch))
    # the branch's saved config names the snapshot it started from; --resume continues the branch itself
    assert main(["train", "--out", branch, "--resume", "--epochs", "3", "--no-progress"]) == 0
    history = json.load(open(os.path.join(branch, "history.json")))["history"]
    assert [e["grad_steps"] for e in history] == [10, 20, 30]


def test_a_snapshot_the_disk_cannot_hold_is_skipped_and_the_run_goes_on(tmp_path, monkeypatch, capsys):
    """A snapshot holds the whole replay: on a disk without room for it (and a gigabyte more for the run's own
    checkpoints) it is skipped with a warning that says what it needs, and training finishes."""
    from collections import namedtuple
    from pixelracer.train import loop
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(loop.shutil, "disk_usage", lambda path: usage(10**12, 10**12 - 10**8, 10**8))
    run = str(tmp_path / "run")
    summary = train(TrainConfig(**TINY, epochs=2, snapshot_steps="10", out=run))
    assert summary["grad_steps"] == 20 and os.path.isfile(os.path.join(run, "last.pt"))
    assert not os.path.exists(os.path.join(run, "snapshots", "step_10"))
    err = capsys.readouterr().err
    assert "snapshot at step 10 skipped: it needs about" in err and "has 0.1 GB" in err


def test_a_snapshot_that_fails_midway_leaves_no_partial_folder(tmp_path, monkeypatch):
    from pixelracer.train import loop

    class FullDisk:
        def nbytes(self):
            return 0

        def save(self, path):
            with open(path, "wb") as f:
                f.write(b"partial")
            raise OSError(28, "No space left on device")

    out = str(tmp_path / "run")
    os.makedirs(out)
    with pytest.raises(OSError, match="No space left"):
        loop.write_snapshot(out, 10, {"x": 1}, FullDisk(), {"history": []}, {})
    assert os.listdir(os.path.join(out, "snapshots")) == []
