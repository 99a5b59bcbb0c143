"""Guided Grad-CAM (pixelracer.analysis.gradcam): Captum on a toy actor with a known answer, the
wiring into the pixelracer actor, track positions and sections, and `pixelracer gradcam` end to end."""
import json
import os
import sys

import numpy as np
import pytest
import torch

from analysis_helpers import QuadrantActor, train_tiny_vision
from pixelracer.analysis import gradcam as G
from pixelracer.cli import main

torch.set_num_threads(1)
QUADRANTS = {"top-left": (slice(0, 32), slice(0, 32)), "bottom-right": (slice(32, 64), slice(32, 64)),
             "top-right": (slice(0, 32), slice(32, 64))}


def _inputs(n: int = 3, seed: int = 0):
    rng = np.random.default_rng(seed)
    return rng.integers(1, 256, (n, 64, 64, 3), dtype=np.uint8), rng.normal(size=(n, 17)).astype(np.float32)


@pytest.fixture(scope="module")
def tiny_checkpoint(tmp_path_factory) -> str:
    return train_tiny_vision(str(tmp_path_factory.mktemp("gradcam") / "run"))


@pytest.mark.parametrize("where", sorted(QUADRANTS))
def test_attribution_mass_lies_where_the_toy_actor_looks(where):
    rows, cols = QUADRANTS[where]
    actor = QuadrantActor(QUADRANTS[where])
    ex = G.GuidedGradCamExplainer(actor, layer=actor.convs[-1], keys=("image", "proprio"))
    images, proprio = _inputs()
    maps, peaks = ex.saliency(images, [proprio])
    steer = maps[:, 0]
    assert np.all(peaks[:, 0] > 0) and steer.max() == pytest.approx(1.0)
    inside = steer[:, rows, cols].sum(axis=(1, 2))
    assert np.allclose(inside / steer.sum(axis=(1, 2)), 1.0)          # all the mass in the quadrant
    assert (steer[:, rows, cols] > 0).mean() > 0.5                    # ... spread over it, not one pixel
    # the pedal falls with what the quadrant shows: nothing raises it, so its map is empty (the paper keeps
    # positive influences only) ...
    assert np.all(peaks[:, 1] == 0) and not maps[:, 1].any()
    # ... and explaining magnitudes (what pushes it further down) finds the same quadrant
    mag, mpeaks = G.GuidedGradCamExplainer(actor, actor.convs[-1], ("image", "proprio"), "magnitude").saliency(
        images, [proprio])
    assert np.all(mpeaks[:, 1] > 0)
    assert np.allclose(mag[:, 1, rows, cols].sum(axis=(1, 2)) / mag[:, 1].sum(axis=(1, 2)), 1.0)


def test_captum_sees_the_actor_and_the_layer_of_the_paper():
    from pixelracer.agent import Actor
    shapes = {"image": (64, 64, 3), "proprio": (17,), "course": (531,)}
    torch.manual_seed(1)
    actor = Actor("vision", "compact", shapes)
    actor.eval()
    layer = G.last_conv_layer(actor)
    convs = actor.inputs.encoder.convs
    assert layer is convs[5] and isinstance(convs[4], torch.nn.Conv2d)   # the ReLU after the last convolution
    assert G.module_name(actor, layer) == "inputs.encoder.convs.5"
    model = G.ActionModel(actor)
    assert model.keys == ("image", "proprio")
    images, proprio = _inputs(4)
    with torch.no_grad():
        out = model(torch.as_tensor(images, dtype=torch.float32).permute(0, 3, 1, 2), torch.as_tensor(proprio))
        mode = actor({"image": torch.as_tensor(images), "proprio": torch.as_tensor(proprio)}).mode
    np.testing.assert_allclose(out.numpy(), mode.numpy(), atol=1e-6)   # the deterministic action, as Policy.act
    # a privileged actor reads no pixels: refused with a reason
    with pytest.raises(ValueError, match="sees the image"):
        G.ActionModel(Actor("privileged", "compact", shapes))
    with pytest.raises(ValueError, match="no image encoder"):
        G.last_conv_layer(Actor("privileged", "compact", shapes))


def test_normalise_marks_the_top_of_the_range_and_paints_it_pink():
    vals = np.array([[[0.0, 1.0], [3.0, 4.0]], [[0.0, 0.0], [0.0, 0.0]]])
    maps, peaks = G.normalise(vals)
    assert peaks.tolist() == [4.0, 0.0] and maps[0].tolist() == [[0.0, 0.25], [0.75, 1.0]] and not maps[1].any()
    assert G.marked(maps[0]).tolist() == [[False, True], [True, True]]          # >= 20 % of the peak
    assert G.marked(maps[0], top=0.5).tolist() == [[False, False], [True, True]]
    frame = np.full((2, 2, 3), 100, np.uint8)
    img = G.overlay(frame, maps[0], 0.5)
    assert img[0, 0].tolist() == [80, 80, 80]                                  # unmarked: only dimmed
    assert img[1, 1].tolist() == G.PINK.astype(int).tolist()                   # the peak: fully pink
    assert G.positive_per_pixel(np.array([[[[1.0, -2.0, 0.5]]]])).tolist() == [[[1.5]]]
    with pytest.raises(ValueError, match="top must be a fraction"):
        G.marked(maps[0], top=1.5)


def test_sections_and_positions():
    from pixelracer.reference import compute_reference
    from pixelracer.sim import load_track
    monza = load_track("monza")
    assert G.resolve_section(monza, "899-993") == ("899-993 m", 899.0, 993.0)
    label, a, b = G.resolve_section(monza, "roggia")
    assert "Variante della Roggia" in label and (a, b) == (2129 - 50.0, 2129 + 100.0)
    with pytest.raises(ValueError, match="matches several corners"):
        G.resolve_section(monza, "curva")
    with pytest.raises(ValueError, match="named corners: Variante del Rettifilo"):
        G.resolve_section(monza, "eau rouge")
    oval = load_track("oval")
    with pytest.raises(ValueError, match="no named corners"):
        G.resolve_section(oval, "hairpin")
    strips = G.strips_for(oval, [10.0, 20.0], ["100-200"], frames=3)
    assert [s.s for s in strips] == [(10.0, 20.0), (100.0, 150.0, 200.0)]
    assert G.strips_for(oval, [], [], frames=2)[0].s == pytest.approx((oval.length / 4, 3 * oval.length / 4), abs=0.05)
    ref = compute_reference(oval, "alfa_romeo_4c", "sport_medium")
    racing, centre = G.line_positions(ref, [120.0], "racing")[0], G.line_positions(ref, [120.0], "centre")[0]
    assert racing.offset == pytest.approx(float(ref.line.offset_at(120.0))) and racing.offset != 0.0
    assert (centre.offset, centre.heading_offset) == (0.0, 0.0)
    assert racing.speed == centre.speed == pytest.approx(float(ref.profile.speed_at(ref.u_at(120.0))))
    assert G.line_positions(ref, [120.0], "centre", speed=12.0)[0].speed == 12.0


def test_gradcam_command_end_to_end(tiny_checkpoint, tmp_path, capsys):
    from pixelracer.env import RacingEnv
    from pixelracer.train.checkpoint import env_config_from_checkpoint, policy_from_checkpoint
    out = str(tmp_path / "ggc")
    rc = main(["gradcam", "--checkpoint", tiny_checkpoint, "--s", "50", "300", "--sections", "100-200",
               "--frames", "3", "--explain", "magnitude", "--out", out, "--json"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert [len(s["frames"]) for s in summary["strips"]] == [2, 3]
    assert [f["s_m"] for f in summary["strips"][1]["frames"]] == [100.0, 150.0, 200.0]
    assert summary["layer"] == "inputs.encoder.convs.5" and summary["task"]["track"] == "oval"
    for fig in summary["figures"]:
        with open(fig, "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    assert json.load(open(os.path.join(out, "gradcam.json")))["strips"] == summary["strips"]
    # the numbers are those of the policy at those poses: recompute the first frame
    pol, ck = policy_from_checkpoint(tiny_checkpoint)
    env = RacingEnv(env_config_from_checkpoint(ck))
    fr = summary["strips"][0]["frames"][0]
    obs, _ = env.reset(options={"s": fr["s_m"], "offset": fr["offset_m"], "speed": fr["speed_mps"],
                                "heading_offset": fr["heading_offset_rad"]})
    act = pol.act({k: obs[k][None] for k in pol.keys}, True)[0]
    assert [fr["action"]["steering"], fr["action"]["pedal"]] == pytest.approx(act.tolist(), abs=2e-4)
    maps, peaks = G.GuidedGradCamExplainer(pol.actor, explain="magnitude").saliency(obs["image"][None],
                                                                                  [obs["proprio"][None]])
    for i, a in enumerate(G.ACTIONS):
        got = fr["attribution"][a]
        assert got["peak"] == pytest.approx(peaks[0, i], rel=1e-3) and got["peak"] > 0
        assert got["marked_share"] == pytest.approx(G.marked(maps[0, i]).mean(), abs=2 / 4096)
        assert 0.0 <= got["mirror_share"] <= 1.0 and 0.0 <= got["upper_half_share"] <= 1.0


def test_gradcam_command_errors(tiny_checkpoint, tmp_path, capsys, monkeypatch):
    assert main(["gradcam", "--checkpoint", tiny_checkpoint, "--sections", "hairpin", "--out", str(tmp_path)]) == 2
    assert "oval' has no named corners" in capsys.readouterr().err
    assert main(["gradcam", "--checkpoint", str(tmp_path / "none.pt"), "--out", str(tmp_path)]) == 2
    assert "no checkpoint at" in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, "captum", None)                 # as if Captum were not installed
    monkeypatch.setitem(sys.modules, "captum.attr", None)
    with pytest.raises(G.CaptumMissing, match=r"pip install 'pixelracer\[analysis\]'"):
        G.require_captum()
    assert main(["gradcam", "--checkpoint", tiny_checkpoint, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "needs Captum: pip install" in err
