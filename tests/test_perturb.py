"""The perturbation study (pixelracer.analysis.perturb): each perturbation applies the level it is
given (measured, not assumed), it changes what the policy sees and nothing else, and `pixelracer
perturb` end to end on a tiny checkpoint."""
import json
import os

import numpy as np
import pytest
import torch

from analysis_helpers import OVAL, QuadrantActor, train_tiny_privileged, train_tiny_vision
from pixelracer.analysis import perturb as P
from pixelracer.cli import main
from pixelracer.env import EnvConfig, RacingEnv

torch.set_num_threads(1)
H = W = 64


@pytest.fixture(scope="module")
def tiny_checkpoint(tmp_path_factory) -> str:
    return train_tiny_vision(str(tmp_path_factory.mktemp("perturb") / "run"))


def _env(**kw) -> RacingEnv:
    return RacingEnv(EnvConfig(**OVAL, **kw))


def _obs(rng=None) -> dict:
    rng = rng or np.random.default_rng(0)
    return {"image": np.full((H, W, 3), 200, np.uint8), "proprio": rng.uniform(1.0, 50.0, 17).astype(np.float32),
            "course": np.ones(531, np.float32)}


@pytest.mark.parametrize("pct", [2.0, 8.0])
def test_proprio_noise_has_the_std_of_its_level(pct):
    wrapped = P.ProprioNoise(_env(image=False), pct, seed=1)
    obs = _obs()
    rel = np.stack([wrapped.observation(obs)["proprio"] / obs["proprio"] - 1.0 for _ in range(3000)])
    assert rel.std() == pytest.approx(pct / 100, rel=0.03)              # 51,000 draws: within 3 %
    assert abs(rel.mean()) < 0.02 * pct / 100 + 3e-4
    assert abs(np.corrcoef(rel[:, 0], rel[:, 1])[0, 1]) < 0.05           # independent per value
    out = wrapped.observation(obs)
    assert out["course"] is obs["course"] and out["image"] is obs["image"]
    assert wrapped.applied()["noise_std_pct"] == pytest.approx(pct, rel=0.03)
    assert np.array_equal(P.ProprioNoise(_env(image=False), 0.0).observation(obs)["proprio"], obs["proprio"])


@pytest.mark.parametrize("pct", [5.0, 20.0])
def test_pixel_dropout_blacks_out_its_share_of_pixels(pct):
    wrapped = P.PixelDropout(_env(image=False), pct, seed=2)
    obs = _obs()
    shares = []
    for _ in range(200):
        img = wrapped.observation(obs)["image"]
        black = np.all(img == 0, axis=-1)
        assert np.array_equal(black, np.any(img == 0, axis=-1))          # all three channels together
        shares.append(black.mean())
    assert np.mean(shares) == pytest.approx(pct / 100, abs=0.004)      # 819,200 pixels
    assert np.std(shares) == pytest.approx(np.sqrt(pct / 100 * (1 - pct / 100) / (H * W)), rel=0.25)
    assert obs["image"].min() == 200                                     # the env's array is not touched
    assert wrapped.applied()["dropped_pct"] == pytest.approx(100 * np.mean(shares))
    assert np.array_equal(P.PixelDropout(_env(image=False), 0.0).observation(obs)["image"], obs["image"])


def test_gradcam_dropout_blacks_out_the_pixels_gradcam_marks():
    from pixelracer.analysis.gradcam import GuidedGradCamExplainer
    actor = QuadrantActor((slice(0, 32), slice(0, 32)))                  # it looks at the top-left quadrant only
    ex = GuidedGradCamExplainer(actor, layer=actor.convs[-1], keys=("image", "proprio"))
    rng = np.random.default_rng(3)
    obs = {"image": rng.integers(1, 256, (H, W, 3), dtype=np.uint8), "proprio": np.zeros(17, np.float32)}
    for pct in (1.0, 5.0, 20.0):
        wrapped = P.GradCamDropout(_env(image=False), ex, pct)
        black = np.all(wrapped.observation(obs)["image"] == 0, axis=-1)
        assert black.sum() == round(pct / 100 * H * W)                   # the quadrant has 1,024 marked pixels
        assert black[:32, :32].sum() == black.sum()                      # ... and only they are dropped
        sal = ex.saliency(obs["image"][None], [obs["proprio"][None]])[0][0].max(axis=0)
        assert sal[black].min() >= sal[~black].max()                     # the strongest ones
        assert wrapped.applied()["dropped_pct"] == pytest.approx(100 * black.mean())
    # a level above the share of marked pixels: only the marked ones go
    black = np.all(P.GradCamDropout(_env(image=False), ex, 50.0).observation(obs)["image"] == 0, axis=-1)
    assert black.sum() == (sal > 0).sum() <= 32 * 32 and black[:32, :32].sum() == black.sum()
    assert P.top_pixels(np.array([[0.0, 0.5], [0.2, 0.0]]), 100.0).tolist() == [[False, True], [True, False]]


def test_perturbations_change_what_the_driver_sees_and_nothing_else():
    """Same scripted driver, clean and perturbed: identical laps, the driver's view differs by the level."""
    seen: dict[str, list] = {"clean": [], "noisy": [], "dropped": []}

    def spy(key):
        def drive(obs):
            seen[key].append({k: np.array(v) for k, v in obs.items()})
            return np.array([0.02, 0.6])
        return drive

    cfg = EnvConfig(**OVAL)
    clean = P.drive_flying_laps(cfg, spy("clean"), laps=1, max_lap_s=8.0)
    noisy = P.drive_flying_laps(cfg, spy("noisy"), lambda e: P.ProprioNoise(e, 4.0, seed=0), 1, 8.0)
    dropped = P.drive_flying_laps(cfg, spy("dropped"), lambda e: P.PixelDropout(e, 10.0, seed=0), 1, 8.0)
    for run in (noisy, dropped):
        assert run.metres_driven == clean.metres_driven and run.stop_reason == clean.stop_reason
    assert len(seen["clean"]) == len(seen["noisy"]) > 50
    c = np.stack([o["proprio"] for o in seen["clean"]])
    n = np.stack([o["proprio"] for o in seen["noisy"]])
    ok = np.abs(c) > 1e-3
    assert (n[ok] / c[ok] - 1.0).std() == pytest.approx(0.04, rel=0.1)
    # the wrapper also perturbed the last observation, which no driver saw
    assert noisy.applied["noise_std_pct"] == pytest.approx(4.0, rel=0.1) and noisy.applied["frames"] == len(c) + 1
    black_clean = np.mean([np.all(o["image"] == 0, axis=-1).mean() for o in seen["clean"]])
    black = np.mean([np.all(o["image"] == 0, axis=-1).mean() for o in seen["dropped"]])
    assert black - black_clean == pytest.approx(0.10 * (1 - black_clean), abs=0.01)
    assert dropped.applied["dropped_pct"] == pytest.approx(10.0, abs=0.3)
    assert clean.course_coverage == pytest.approx(clean.metres_driven / clean.lap_length_m)


def test_time_of_day_and_cars_change_the_env():
    cfg = EnvConfig(**OVAL)
    night_cfg, wrap = P.level_setup("time-of-day", "night", cfg)
    assert night_cfg.resolved()["condition"] == "night" and wrap("env") == "env"
    day = _env().reset(options={"s": 10.0})[0]["image"]
    night = RacingEnv(night_cfg).reset(options={"s": 10.0})[0]["image"]
    assert night.mean() < 0.5 * day.mean()
    viper_cfg, _ = P.level_setup("cars", "dodge_viper_gts", cfg)
    assert RacingEnv(viper_cfg).core.world.car.name == "dodge_viper_gts"


def test_levels_and_the_kinds_refused():
    trained = {"condition": "day_cloudy", "car": "alfa_romeo_4c"}
    assert P.parse_levels("noise", None, trained) == [0, 2, 4, 6, 8]
    assert P.parse_levels("dropout", ["0", "12.5"], trained) == [0.0, 12.5]
    tod = P.parse_levels("time-of-day", None, trained)
    assert tod[0] == "day_cloudy" and len(tod) == 8 and len(set(tod)) == 8
    assert P.parse_levels("cars", None, trained) == ["alfa_romeo_4c", *P.PAPER_CARS]
    with pytest.raises(ValueError, match=r"percentages in \[0, 100\]"):
        P.parse_levels("noise", ["120"], trained)
    with pytest.raises(ValueError, match="unknown condition 'sunset'; allowed: day_clear"):
        P.parse_levels("time-of-day", ["sunset"], trained)
    with pytest.raises(ValueError, match="renderer draws no cars"):
        P.check_kind("traffic")
    with pytest.raises(ValueError, match="unknown perturbation kind"):
        P.check_kind("rain")


def test_perturb_command_end_to_end(tiny_checkpoint, tmp_path, capsys):
    out = str(tmp_path / "study")
    rc = main(["perturb", "--checkpoint", tiny_checkpoint, tiny_checkpoint, "--kind", "dropout", "--levels", "0", "20",
               "--laps", "2", "--max-lap-s", "12", "--out", out, "--json"])
    assert rc == 0
    res = json.loads(capsys.readouterr().out)
    assert json.load(open(os.path.join(out, "perturb_dropout.json")))["levels"] == res["levels"]
    with open(os.path.join(out, "perturb_dropout.png"), "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    assert [r["level"] for r in res["levels"]] == [0.0, 20.0]
    assert res["levels"][0]["applied"]["dropped_pct"] == 0.0
    assert res["levels"][1]["applied"]["dropped_pct"] == pytest.approx(20.0, abs=0.5)
    for row in res["levels"]:
        runs = row["runs"]
        assert len(runs) == 2 and row["laps_attempted"] == 4
        assert row["completion_share"] == sum(r["laps_completed"] for r in runs) / 4
        assert row["lap_times_s"] == [t for r in runs for t in r["lap_times_s"]]
        for r in runs:
            assert r["course_coverage"] == pytest.approx(r["metres_driven"] / r["lap_length_m"], abs=1e-3)
            assert r["attempted_m"] == pytest.approx(300.0 + 2 * r["lap_length_m"], abs=0.1)
            assert r["applied"]["frames"] > 0
        assert row["course_coverage_mean"] == pytest.approx(np.mean([r["course_coverage"] for r in runs]), abs=1e-4)
    # Grad-CAM dropout through the command (magnitudes: the tiny policy's maps are not empty then)
    rc = main(["perturb", "--checkpoint", tiny_checkpoint, "--kind", "gradcam-dropout", "--levels", "0", "5",
               "--explain", "magnitude", "--laps", "1", "--max-lap-s", "4", "--out", out, "--json"])
    assert rc == 0
    res = json.loads(capsys.readouterr().out)
    assert res["explain"] == "magnitude"
    assert res["levels"][0]["applied"]["dropped_pct"] == 0.0
    assert res["levels"][1]["applied"]["dropped_pct"] == pytest.approx(100 * round(0.05 * H * W) / (H * W), abs=0.3)


def test_perturb_command_errors(tiny_checkpoint, tmp_path, capsys):
    assert main(["perturb", "--checkpoint", tiny_checkpoint, "--kind", "traffic", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "other cars on track are not supported" in err
    assert main(["perturb", "--checkpoint", tiny_checkpoint, "--kind", "cars", "--levels", "ferrari",
                 "--out", str(tmp_path)]) == 2
    assert "unknown car 'ferrari'; allowed:" in capsys.readouterr().err
    assert main(["perturb", "--checkpoint", str(tmp_path / "x.pt"), "--kind", "noise", "--out", str(tmp_path)]) == 2
    assert "no checkpoint at" in capsys.readouterr().err
    assert not os.path.exists(os.path.join(tmp_path, "perturb_noise.json"))
    # a policy that sees no image: the image perturbations are refused, Grad-CAM too
    privileged = train_tiny_privileged(str(tmp_path / "privileged"))
    assert main(["perturb", "--checkpoint", privileged, "--kind", "dropout", "--out", str(tmp_path)]) == 2
    assert "changes the image, and the policy of" in capsys.readouterr().err
    assert main(["gradcam", "--checkpoint", privileged, "--out", str(tmp_path)]) == 2
    assert "explains a policy that sees the image" in capsys.readouterr().err
