"""`pixelracer report`: the HTML reports of a run, a study and a scenario, their embedded figures, and
the page in a real headless browser (Debian's Chromium; skipped with the reason when it is absent)."""
from __future__ import annotations

import base64
import io
import os
import re
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

from pixelracer.analysis.lapstore import LapRecord, LapStore, file_sha256
from pixelracer.analysis.recording import DriverInfo
from pixelracer.cli import main
from pixelracer.drive.inputs import InputContext, make_input
from pixelracer.drive.session import DriveLoop, DriveSession, DriveTask, Pacer
from pixelracer.env.observation import proprio_names
from pixelracer.reference.summary import task_reference

OVAL = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear")
IMG = re.compile(r'<img[^>]*src="([^"]*)"')
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A tiny oval run, its evaluation (eval/eval.json, laps.png, laps in the store), and the built-in
    AI's lap driven through `pixelracer drive`'s loop into the same store."""
    from pixelracer.train import TrainConfig, train
    base = tmp_path_factory.mktemp("report")
    run, db = base / "run", base / "laps.sqlite"
    train(TrainConfig(**OVAL, agent="privileged", epochs=2, grad_steps_per_epoch=50, warmup_steps=500, num_envs=4,
                      eval_laps=1, threads=1, progress=False, out=str(run)))
    ck = run / ("best.pt" if (run / "best.pt").is_file() else "last.pt")
    assert main(["eval", "--checkpoint", str(ck), "--laps", "1", "--out", str(run / "eval"), "--db", str(db)]) == 0
    # a 100-step policy does not always complete its lap; a stored lap of this checkpoint makes the
    # leaderboard's marking of the run's own rows part of every run of this test
    with LapStore(db) as store:
        store.add_lap(LapRecord(driver_kind="policy", driver_name="a stored lap of this checkpoint", track="oval",
                                car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear", lap_time_s=60.0,
                                valid=True, checkpoint_path=str(ck), checkpoint_sha256=file_sha256(ck)))
    ref = task_reference(None, "oval", "alfa_romeo_4c", "sport_medium")
    session = DriveSession(DriveTask.resolve(None, "oval", "alfa_romeo_4c", "sport_medium", "day_clear"),
                           DriverInfo.builtin(), db=db, reference=ref)
    source = make_input("autopilot", InputContext(reference=ref, scenario=None, proprio_names=proprio_names()))
    assert DriveLoop(session, source, pacer=Pacer(0), laps=1).run().laps[0].valid
    session.close()
    return run, db


@pytest.fixture(scope="module")
def run_report(run_dir, tmp_path_factory):
    run, db = run_dir
    out = tmp_path_factory.mktemp("html") / "run.html"
    assert main(["report", str(run), "--out", str(out), "--db", str(db)]) == 0
    return out


def decoded_images(page: str) -> list[Image.Image]:
    """Every <img> of the page decoded from its data: URI (any other source fails the test)."""
    images = []
    for src in IMG.findall(page):
        m = re.match(r"data:image/(png|gif);base64,(.*)$", src)
        assert m, f"an image that is not an embedded PNG or GIF: {src[:60]}"
        img = Image.open(io.BytesIO(base64.b64decode(m.group(2))))
        img.load()
        assert img.format.lower() == m.group(1)
        images.append(img)
    return images


def assert_offline(page: str) -> None:
    """No external resources: no http(s) sources or links, no scripts, no stylesheets from files."""
    assert not re.search(r'(src|href)="(https?:)?//', page)
    assert "<script" not in page and "<link" not in page


def test_a_run_report_holds_config_curves_evaluation_leaderboard_figures_and_a_small_gif(run_dir, run_report):
    page = run_report.read_text()
    assert_offline(page)
    for title in ("Summary", "Configuration", "Training curves", "Evaluation laps", "Leaderboard", "Best lap",
                  "Analysis figures"):
        assert f"<h2>{title}</h2>" in page
    assert "grad_steps_per_epoch" in page and "alfa_romeo_4c" in page          # config.json
    assert "eval/eval.json" in page and "eval/laps.png" in page                 # the evaluation and its plot
    from pixelracer.reference.summary import reference_times
    ref = reference_times(None, "oval", "alfa_romeo_4c", "sport_medium")["reference_lap_s"]
    assert "reference lap" in page and f"{ref:.3f}" in page and "built-in AI" in page
    import json
    evaluated = json.loads((run_dir[0] / "eval" / "eval.json").read_text())
    if evaluated["laps_completed"]:      # a 100-step policy does not always lap; when it does, it is on the board
        assert "(this run)" in page
    assert "a stored lap of this checkpoint" in page and page.count('<tr class="mine">') >= 1
    images = decoded_images(page)
    gifs = [im for im in images if im.format == "GIF"]
    assert len(gifs) == 1 and len(images) >= 4                                 # curves, laps.png, board, GIF
    gif = gifs[0]
    assert gif.size == (192, 96) and 5 <= gif.n_frames <= 50                    # 96 px view + map, <= 5 s at 10 fps
    assert os.path.getsize(run_report) < 1_500_000


def chromium_load(path, tmp_path, name: str) -> str:
    """Load a copy of the page with a checking script in headless Chromium; returns its title. The script
    sets the title when every image has decoded (naturalWidth > 0), or reports the broken ones, or
    any error (scripts, and resources failing to load: the network points at a closed port)."""
    check = ("<script>var errs=[];window.addEventListener('error',function(e){errs.push(e.message||"
             "(e.target&&e.target.tagName)||'error')},true);"
             "window.addEventListener('load',function(){var im=Array.prototype.slice.call(document.images);"
             "var bad=im.filter(function(i){return !(i.complete&&i.naturalWidth>0)});"
             "document.title=errs.length?'ERRORS '+errs.join(' | '):"
             "(bad.length?'IMAGES-BROKEN '+bad.length:'IMAGES-OK')+' '+im.length;});</script>")
    copy = tmp_path / f"{name}_checked.html"
    copy.write_text(path.read_text().replace("</body>", check + "</body>"))
    cmd = [CHROMIUM, "--headless", "--disable-gpu", "--no-sandbox", "--proxy-server=127.0.0.1:9",
           "--virtual-time-budget=10000", "--dump-dom", copy.as_uri()]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    title = re.search(r"<title>(.*?)</title>", done.stdout)
    return title.group(1) if title else ""


@pytest.mark.skipif(CHROMIUM is None, reason="no chromium on PATH (Debian: apt-get install -y chromium)")
def test_the_reports_open_in_headless_chromium_with_every_figure_decoded(run_report, run_dir, tmp_path, monkeypatch):
    n_images = len(IMG.findall(run_report.read_text()))
    title = chromium_load(run_report, tmp_path, "run")
    assert title == f"IMAGES-OK {n_images}", title
    shot = tmp_path / "run.png"
    subprocess.run([CHROMIUM, "--headless", "--disable-gpu", "--no-sandbox", "--hide-scrollbars",
                    "--window-size=1200,900", f"--screenshot={shot}", "--virtual-time-budget=5000",
                    run_report.as_uri()], capture_output=True, timeout=120, check=True)
    img = Image.open(shot)
    assert img.size == (1200, 900) and len(set(np.asarray(img.convert("L")).ravel().tolist())) > 20  # not blank


def test_a_study_report_of_an_eval_folder_and_a_gif_of_the_courses_best_stored_lap(run_dir, tmp_path):
    run, db = run_dir
    out = tmp_path / "study.html"
    assert main(["report", str(run / "eval"), "--out", str(out), "--db", str(db), "--gif-size", "64",
                 "--gif-seconds", "2"]) == 0
    page = out.read_text()
    assert_offline(page)
    assert "<h2>Evaluation laps</h2>" in page and "<h2>Leaderboard</h2>" in page
    assert "the best stored lap with a trajectory: built-in AI (builtin)" in page
    gifs = [im for im in decoded_images(page) if im.format == "GIF"]
    assert len(gifs) == 1 and gifs[0].size == (128, 64) and gifs[0].n_frames == 20


def centre_line_lap(track, speed: float = 40.0) -> dict[str, np.ndarray]:
    s = np.arange(0.0, track.length, 4.0)
    xy = track.sample(s)
    return {"t": s / speed, "s": s, "x": xy[:, 0], "y": xy[:, 1], "speed": np.full_like(s, speed)}


def test_a_scenario_report_shows_the_reference_the_ai_and_the_leaderboard(tmp_path, monkeypatch):
    import pixelracer.reference.summary as summary
    from pixelracer.sim import load_track
    monkeypatch.setattr(summary, "reference_times", lambda *a, **k: {"reference_lap_s": 104.101,
                                                                      "builtin_ai_best_lap_s": 109.154})
    db = tmp_path / "laps.sqlite"
    track = load_track("monza")
    with LapStore(db) as store:
        store.add_laps([LapRecord(driver_kind="human", driver_name="alice", scenario="monza", track="monza",
                                  car="ferrari_330_p4", tyre="racing_soft", condition="day_clear",
                                  lap_time_s=track.length / 40.0, valid=True, sector_times_s=[50.0, 45.0, 49.7],
                                  trajectory=centre_line_lap(track))])
    out = tmp_path / "monza.html"
    assert main(["report", "monza", "--out", str(out), "--db", str(db), "--gif-seconds", "1"]) == 0
    page = out.read_text()
    assert_offline(page)
    for title in ("Summary", "Reference lap", "Leaderboard", "Best lap"):
        assert f"<h2>{title}</h2>" in page
    assert "1:44.101" in page and "1:49.154" in page and "alice" in page
    images = decoded_images(page)
    assert [im.format for im in images].count("GIF") == 1 and len(images) == 3
    if CHROMIUM:
        title = chromium_load(out, tmp_path, "monza")
        assert title == "IMAGES-OK 3"


def test_errors_are_one_line(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    cases = [(["report", "nowhere", "--out", str(tmp_path / "r.html")], "no folder and no scenario"),
             (["report", str(tmp_path / "empty"), "--out", str(tmp_path / "r.html")], "neither a run folder"),
             (["report", "monza", "--out", str(tmp_path / "r.txt")], "must end in .html"),
             (["report", "monza", "--out", str(tmp_path / "no" / "r.html")], "does not exist"),
             (["report", "monza", "--out", str(tmp_path / "r.html"), "--gif-size", "999"], "--gif-size")]
    for argv, message in cases:
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert message in err and err.count("\n") == 0, err
    assert not (tmp_path / "r.html").exists()
