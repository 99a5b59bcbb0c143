"""`pixelracer export`: a policy-only file that drives exactly like the checkpoint it came from."""
import numpy as np
import pytest
import torch

from pixelracer.cli import main
from pixelracer.train import TrainConfig, policy_from_checkpoint, train


@pytest.fixture(scope="module")
def tiny_checkpoint(tmp_path_factory):
    out = tmp_path_factory.mktemp("export") / "run"
    cfg = TrainConfig(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear",
                      agent="privileged", epochs=1, grad_steps_per_epoch=20, warmup_steps=300, num_envs=2,
                      batch_size=32, eval_laps=0, threads=1, replay_capacity=20_000, progress=False, out=str(out))
    return train(cfg)["checkpoint"]


def test_exported_policy_acts_like_the_checkpoint(tiny_checkpoint, tmp_path, capsys):
    out = tmp_path / "policy.pt"
    assert main(["export", "--checkpoint", tiny_checkpoint, "--out", str(out)]) == 0
    assert "actor, avg_actor" in capsys.readouterr().out
    saved = torch.load(out, weights_only=False)
    assert set(saved["learner"]) == {"actor", "avg_actor"}       # no critics, optimisers or replay
    rng = np.random.default_rng(0)
    obs = {"proprio": rng.normal(size=(5, 17)).astype(np.float32),
           "course": (rng.normal(size=(5, 531)) * 10).astype(np.float32)}
    for weights in ("average", "current"):
        a, _ = policy_from_checkpoint(tiny_checkpoint, weights=weights)
        b, _ = policy_from_checkpoint(str(out), weights=weights)
        assert np.array_equal(a.act(obs, deterministic=True), b.act(obs, deterministic=True))


def test_export_rejects_a_bad_output_name(tiny_checkpoint, tmp_path, capsys):
    assert main(["export", "--checkpoint", tiny_checkpoint, "--out", str(tmp_path / "p.zip")]) == 2
    assert "ends in .pt" in capsys.readouterr().err
    assert main(["export", "--checkpoint", str(tmp_path / "missing.pt"), "--out", str(tmp_path / "p.pt")]) == 2


def test_video_of_an_exported_policy(tiny_checkpoint, tmp_path, capsys):
    from PIL import Image
    policy = tmp_path / "policy.pt"
    assert main(["export", "--checkpoint", tiny_checkpoint, "--out", str(policy)]) == 0
    gif = tmp_path / "lap.gif"
    assert main(["video", "--checkpoint", str(policy), "--seconds", "1", "--size", "48", "--out", str(gif)]) == 0
    assert "10 frames" in capsys.readouterr().out
    with Image.open(gif) as im:
        assert im.n_frames == 10 and im.size == (96, 48)       # ego view beside the track map
    assert main(["video", "--checkpoint", str(policy), "--track", "monza", "--out", str(tmp_path / "x.gif")]) == 2
    assert "trained on" in capsys.readouterr().err


def test_average_of_policies_is_the_mean_of_their_weights(tmp_path, capsys):
    """Two runs of the same config (different seeds) stand in for two kept policies of one run."""
    paths = []
    for seed in (0, 1):
        out = tmp_path / f"run{seed}"
        cfg = TrainConfig(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium",
                          condition="day_clear", agent="privileged", epochs=1, grad_steps_per_epoch=5,
                          warmup_steps=300, num_envs=2, batch_size=16, eval_laps=0, threads=1,
                          replay_capacity=5_000, progress=False, seed=seed, out=str(out))
        paths.append(train(cfg)["checkpoint"])
    avg = tmp_path / "avg.pt"
    assert main(["export", "--checkpoint", *paths, "--out", str(avg)]) == 0
    assert "weight average of 2 policies" in capsys.readouterr().out
    saved = torch.load(avg, weights_only=False)
    a, b = (torch.load(p, weights_only=False)["learner"] for p in paths)
    for name in ("actor", "avg_actor"):
        for k, v in saved["learner"][name].items():
            assert torch.allclose(v, (a[name][k] + b[name][k]) / 2)
        assert not torch.equal(a[name]["head.0.weight"], b[name]["head.0.weight"])   # the mean is not either one
    assert len(saved["averaged_from"]) == 2 and set(saved["learner"]) == {"actor", "avg_actor"}
    pol, _ = policy_from_checkpoint(str(avg))
    obs = {"proprio": np.zeros((2, 17), np.float32), "course": np.zeros((2, 531), np.float32)}
    assert pol.act(obs, deterministic=True).shape == (2, 2)


def test_average_refuses_policies_of_different_tasks(tiny_checkpoint, tmp_path, capsys):
    other = tmp_path / "other"
    cfg = TrainConfig(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_soft", condition="day_clear",
                      agent="privileged", epochs=1, grad_steps_per_epoch=2, warmup_steps=300, num_envs=2,
                      batch_size=16, eval_laps=0, threads=1, replay_capacity=5_000, progress=False, out=str(other))
    path = train(cfg)["checkpoint"]
    assert main(["export", "--checkpoint", tiny_checkpoint, path, "--out", str(tmp_path / "a.pt")]) == 2
    assert "differs" in capsys.readouterr().err and not (tmp_path / "a.pt").exists()
    assert main(["export", "--checkpoint", tiny_checkpoint, tiny_checkpoint, "--with-critics",
                 "--out", str(tmp_path / "b.pt")]) == 2
    assert "weight average" in capsys.readouterr().err
