"""Batched evaluation laps (pixelracer.analysis.evaluate) and `pixelracer eval` over several checkpoints."""
import json
import math
import os

import numpy as np
import pytest
import torch

from pixelracer.analysis.evaluate import (PerCarDrivers, batched_flying_laps, car_starts, laps_per_car)
from pixelracer.cli import main
from pixelracer.env import EnvConfig, RacingVectorEnv
from pixelracer.env.flying_lap import FlyingLapProtocol, FlyingStart, run_flying_laps
from pixelracer.reference import builtin_driver, builtin_env, compute_reference
from pixelracer.sim import load_track
from pixelracer.train.evaluate import flying_laps

torch.set_num_threads(1)

OVAL = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear")
OVAL_CFG = EnvConfig(**OVAL, image=False)


class CourseFollower:
    """A scripted policy on the course points (obs only, like a trained privileged policy): pure
    pursuit of a point ahead on the centre line (or `beyond` m outside the left limit) at `speed` m/s."""

    def __init__(self, speed: float = 18.0, beyond: float | None = None, k: int = 6, wheelbase: float = 2.4):
        self.speed, self.beyond, self.k, self.wb = speed, beyond, k, wheelbase
        self.weights = "scripted"

    def act(self, obs, deterministic=True):
        c = np.asarray(obs["course"]).reshape(-1, 3, 59, 3)
        target = c[:, 1, self.k, :2]
        if self.beyond is not None:
            left = c[:, 0, self.k, :2]
            side = left - target
            target = left + side / np.linalg.norm(side, axis=1, keepdims=True) * self.beyond
        x, y = target[:, 0], target[:, 1]
        steer = np.arctan(2 * self.wb * y / np.maximum(x * x + y * y, 1.0))
        pr = np.asarray(obs["proprio"])
        return np.stack([np.clip((steer - pr[:, 9]) / math.radians(3.0), -1, 1),
                         np.clip(0.3 * (self.speed - pr[:, 0]), -1, 1)], 1).astype(np.float32)

    def driver(self, deterministic=True):
        return lambda obs: self.act({k: np.asarray(v)[None] for k, v in obs.items()})[0]


@pytest.fixture(scope="module")
def oval_ref():
    return compute_reference("oval", "alfa_romeo_4c", "sport_medium")


# ---- the pieces ----

def test_laps_are_shared_out_evenly():
    assert laps_per_car(10, 3) == [4, 3, 3] and sum(laps_per_car(100, 10)) == 100
    assert laps_per_car(2, 5) == [1, 1]                                   # never more cars than laps
    assert laps_per_car(7, 1) == [7]
    with pytest.raises(ValueError, match=">= 1"):
        laps_per_car(0, 2)
    with pytest.raises(ValueError, match=">= 1"):
        laps_per_car(5, 0)


def test_car_starts_vary_deterministically_around_the_protocols():
    track = load_track("oval")
    start = FlyingStart(run_up_m=300.0, offset=0.0, speed=30.0)
    starts = car_starts(start, 6, track, seed=0)
    assert starts[0] == start                                              # car 0: the protocol's own start
    assert car_starts(start, 6, track, seed=0) == starts                   # deterministic
    assert car_starts(start, 6, track, seed=1)[1:] != starts[1:]           # another seed, other starts
    for st in starts[1:]:
        assert 300.0 <= st.run_up_m <= 350.0 and abs(st.offset) <= 0.5 and 28.5 <= st.speed <= 31.5
    assert len({(st.run_up_m, st.offset, st.speed) for st in starts}) == 6


def test_vector_env_resets_each_car_with_its_own_options():
    venv = RacingVectorEnv(3, OVAL_CFG)
    opts = [{"s": 10.0, "speed": 5.0}, {"s": 200.0, "offset": 1.0}, None]
    _, info = venv.reset(seed=0, options=opts)
    assert info["s"][0] == pytest.approx(10.0) and info["s"][1] == pytest.approx(200.0)
    assert info["lateral_offset"][1] == pytest.approx(1.0) and info["speed"][0] == pytest.approx(5.0)
    with pytest.raises(ValueError, match="a list of 3 dicts"):
        venv.reset(options=[{"s": 1.0}])


# ---- batched against sequential ----

def test_one_car_is_the_sequential_protocol_for_the_builtin_ai(oval_ref):
    protocol = oval_ref.protocol(laps=2)
    env = builtin_env(oval_ref, protocol)
    seq = run_flying_laps(env, builtin_driver(oval_ref, None, env.proprio_names), protocol)
    batch = batched_flying_laps(OVAL_CFG, [builtin_driver(oval_ref, None, env.proprio_names)], laps=2, cars=1,
                                protocol=protocol)
    res = batch.results[0]
    assert seq.completed and res.completed and len(res.lap_times) == 2
    assert res.lap_times == pytest.approx(seq.lap_times, abs=1e-6)
    assert res.valid == seq.valid == [True, True]
    assert res.off_course_s == pytest.approx(seq.off_course_s) and res.wall_s == pytest.approx(seq.wall_s)


def test_one_car_is_the_sequential_evaluation_for_a_policy():
    pol = CourseFollower(18.0)
    seq = flying_laps(OVAL_CFG, pol.driver(), laps=2, max_lap_s=120.0)
    summ = batched_flying_laps(OVAL_CFG, pol, laps=2, cars=1, max_lap_s=120.0).summary()
    assert seq["laps_completed"] == summ["laps_completed"] == 2
    assert summ["lap_times"] == pytest.approx(seq["lap_times"], abs=1e-6)
    assert summ["valid"] == seq["valid"] and summ["progress_m"] == pytest.approx(seq["progress_m"])
    assert summ["return"] == pytest.approx(seq["return"]) and summ["stop_reason"] == seq["stop_reason"] == "laps done"


def test_off_course_laps_are_invalid_batched_as_sequentially():
    wide = CourseFollower(14.0, beyond=1.5)                 # 1.5 m outside the left limit: 3+ tyres off
    seq = flying_laps(OVAL_CFG, wide.driver(), laps=1, max_lap_s=120.0)
    batch = batched_flying_laps(OVAL_CFG, wide, laps=2, cars=2, max_lap_s=120.0).summary()
    assert seq["valid"] == [False] and seq["off_course_s"][0] > 1.0
    assert batch["valid"] == [False, False] and batch["lap_car"] == [0, 1]
    assert batch["lap_times"][0] == pytest.approx(seq["lap_times"][0], abs=1e-6)
    assert batch["off_course_s"][0] == pytest.approx(seq["off_course_s"][0])
    assert all(x > 1.0 for x in batch["off_course_s"]) and batch["best_valid_lap_s"] is None


def test_several_cars_drive_their_own_laps(oval_ref):
    protocol = oval_ref.protocol(laps=2)
    names = RacingVectorEnv(1, OVAL_CFG).proprio_names
    drivers = [builtin_driver(oval_ref, None, names) for _ in range(3)]
    batch = batched_flying_laps(OVAL_CFG, drivers, laps=5, cars=3, protocol=protocol, trajectories=True)
    s = batch.summary()
    assert [len(r.lap_times) for r in batch.results] == [2, 2, 1] and s["laps_completed"] == 5
    assert s["lap_car"] == [0, 0, 1, 1, 2] and all(s["valid"]) and s["stop_reason"] == "laps done"
    car0 = run_flying_laps(builtin_env(oval_ref, protocol), builtin_driver(oval_ref, None, names), protocol)
    assert s["lap_times"][:2] == pytest.approx(car0.lap_times, abs=1e-6)   # car 0 starts as the protocol does
    assert len(set(round(t, 6) for t in s["lap_times"])) == 5               # other starts: not copies of car 0's laps
    assert max(s["lap_times"]) < 1.02 * min(s["lap_times"])                 # ... but the same driver's pace
    assert [c["seed"] for c in s["cars"]] == [0, 1, 2] and s["cars"][0]["start"]["run_up_m"] == 300.0
    assert [len(t) for t in batch.trajectories] == [2, 2, 1] and "speed" in batch.trajectories[1][0]


def test_a_car_that_stops_ends_only_its_own_run(oval_ref):
    protocol = FlyingLapProtocol(laps=1, start=oval_ref.flying_start(), max_lap_s=30.0)
    names = RacingVectorEnv(1, OVAL_CFG).proprio_names
    brake = lambda obs: np.array([0.0, -1.0])  # noqa: E731
    batch = batched_flying_laps(OVAL_CFG, PerCarDrivers([builtin_driver(oval_ref, None, names), brake]), laps=2,
                                cars=2, protocol=protocol)
    s = batch.summary()
    assert batch.results[0].completed and not batch.results[1].completed
    assert s["laps_completed"] == 1 and s["stop_reason"] == "lap time limit" and s["stop"]["car"] == 1
    assert s["stop"]["lap"] == 0 and s["stop"]["speed_kmh"] < 1.0           # it never left the out-lap


# ---- `pixelracer eval` over two checkpoints ----

@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory):
    from pixelracer.train import TrainConfig, train
    root = tmp_path_factory.mktemp("ck")
    paths = []
    for seed in (0, 1):
        out = str(root / f"s{seed}")
        train(TrainConfig(**OVAL, agent="privileged", epochs=1, grad_steps_per_epoch=50, warmup_steps=500,
                          num_envs=4, eval_laps=0, threads=1, progress=False, seed=seed, out=out))
        paths.append(os.path.join(out, "last.pt"))
    return paths


def test_eval_two_tiny_checkpoints_writes_its_files(checkpoints, tmp_path, capsys):
    out, db = tmp_path / "ev", tmp_path / "laps.sqlite"
    args = ["eval", "--checkpoint", *checkpoints, "--laps", "3", "--cars", "2", "--max-lap-s", "5",
            "--out", str(out), "--db", str(db), "--json"]
    assert main(args) == 0
    ev = json.loads(capsys.readouterr().out)
    assert ev["checkpoint"] == checkpoints and len(ev["checkpoints"]) == 2
    assert ev["laps_requested"] == 6 and ev["laps_per_checkpoint"] == 3 and ev["cars"] == 2
    assert ev["agent"] == "privileged" and ev["task"]["track"] == "oval"
    for e in ev["checkpoints"]:
        assert e["laps_requested"] == 3 and [c["laps_requested"] for c in e["per_car"]] == [2, 1]
        assert e["stop_reason"] == "lap time limit"              # no lap of the oval fits in 5 s
    assert ev["stop"]["checkpoint"] == checkpoints[0] and ev["stats"]["summary"]["n"] == 0
    ref = ev["reference"]
    assert ref["available"] and 15.0 < ref["reference_lap_s"] < ref["builtin_ai_best_lap_s"] < 40.0
    assert ev["stats"]["vs"]["reference"]["reference_s"] == ref["reference_lap_s"]
    assert ev["store"]["laps"] == 0 and not db.exists()          # nothing to store: the store is not created
    assert sorted(os.listdir(out)) == ["eval.json", "laps.png"]  # no temporary files left
    assert json.loads((out / "eval.json").read_text()) == ev
    assert (out / "laps.png").read_bytes()[:4] == b"\x89PNG"


def test_eval_pools_the_laps_of_two_checkpoints(checkpoints, tmp_path, capsys, monkeypatch):
    """The checkpoints' own policies drive no lap yet: give each a scripted one (another pace a
    checkpoint) to check the numbers of the pooled report, the statistics and the lap store."""
    import pixelracer.train.checkpoint as ckmod
    from scipy.stats import wilcoxon

    from pixelracer.analysis.lapstore import LapStore
    real = ckmod.policy_from_checkpoint

    def scripted(path, device="cpu", weights="average"):
        _, ck = real(path, device, weights)
        return CourseFollower(17.0 + checkpoints.index(path)), ck
    monkeypatch.setattr(ckmod, "policy_from_checkpoint", scripted)
    out, db = tmp_path / "ev", tmp_path / "laps.sqlite"
    assert main(["eval", "--checkpoint", checkpoints[0], "--checkpoint", checkpoints[1], "--laps", "4", "--cars", "2",
                 "--max-lap-s", "120", "--out", str(out), "--db", str(db), "--json"]) == 0
    ev = json.loads(capsys.readouterr().out)
    e0, e1 = ev["checkpoints"]
    assert e0["laps_completed"] == e1["laps_completed"] == 4 and all(ev["valid"])
    assert ev["lap_times_s"] == e0["lap_times_s"] + e1["lap_times_s"] and ev["lap_checkpoint"] == [0] * 4 + [1] * 4
    assert min(e1["lap_times_s"]) < min(e0["lap_times_s"])      # 18 m/s laps faster than 17 m/s ones
    times = np.array(ev["lap_times_s"])
    s = ev["stats"]["summary"]
    assert s["n"] == 8 and s["min_s"] == pytest.approx(times.min()) and s["median_s"] == pytest.approx(np.median(times))
    assert s["std_s"] == pytest.approx(np.std(times, ddof=1))
    for name, key in (("reference", "reference_lap_s"), ("builtin_ai", "builtin_ai_best_lap_s")):
        t, ref = ev["stats"]["vs"][name], ev["reference"][key]
        assert t["p_value"] == pytest.approx(float(wilcoxon(times - ref, alternative="less").pvalue))
        assert t["share_faster"] == 0.0 and not t["significant"]  # a 17-18 m/s follower beats neither
    assert ev["gap_to_reference_s"] == pytest.approx(times.min() - ev["reference"]["reference_lap_s"])
    assert ev["store"]["laps"] == 8
    with LapStore(db) as store:
        laps = store.query()
        assert len(laps) == 8 and {lap.checkpoint_path for lap in laps} == {os.path.abspath(p) for p in checkpoints}
        assert sorted(round(lap.lap_time_s, 6) for lap in laps) == sorted(round(t, 6) for t in times)
        assert {lap.meta["eval_id"] for lap in laps} == {ev["store"]["eval_id"]}
        assert store.trajectory(laps[0].id) is not None
    # the text report
    assert main(["eval", "--checkpoint", *checkpoints, "--laps", "2", "--max-lap-s", "120", "--no-store"]) == 0
    text = capsys.readouterr().out
    assert "valid laps pooled over 2 checkpoints: 4 of 4" in text and "one-sided Wilcoxon p =" in text
    assert "[car 1]" in text and "lap store" not in text


def test_eval_errors_are_one_line(checkpoints, tmp_path, capsys):
    assert main(["eval", "--checkpoint", checkpoints[0], str(tmp_path / "nothing.pt")]) == 2
    assert "no checkpoint at" in capsys.readouterr().err
    assert main(["eval", "--checkpoint", checkpoints[0], "--cars", "0"]) == 2
    assert "--cars must be >= 1" in capsys.readouterr().err
    (tmp_path / "file").write_text("")
    assert main(["eval", "--checkpoint", checkpoints[0], "--out", str(tmp_path / "file")]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err
    ck = torch.load(checkpoints[1], weights_only=False)
    ck["env_config"]["condition"] = "night"
    torch.save(ck, tmp_path / "night.pt")
    assert main(["eval", "--checkpoint", checkpoints[0], str(tmp_path / "night.pt"), "--no-store"]) == 2
    err = capsys.readouterr().err
    assert "pooled checkpoints must drive the same task" in err and "day_clear" in err and "night" in err
    assert len(err.strip().splitlines()) == 1


def test_a_checkpoint_drives_on_the_fixed_torch_thread_count(checkpoints, monkeypatch):
    """Another thread count rounds a policy's actions differently (and can flip a lap at the grip limit):
    the evaluation drives on EVAL_TORCH_THREADS whatever the caller set, and gives the caller's count back."""
    import pixelracer.train.checkpoint as ckmod
    from pixelracer.analysis.checkpoint_eval import EVAL_TORCH_THREADS, evaluate_checkpoint
    real, seen = ckmod.policy_from_checkpoint, set()

    class Spy(CourseFollower):
        def act(self, obs, deterministic=True):
            seen.add(torch.get_num_threads())
            return super().act(obs, deterministic)

    monkeypatch.setattr(ckmod, "policy_from_checkpoint", lambda path, device="cpu", weights="average":
                        (Spy(), real(path, device, weights)[1]))
    before = torch.get_num_threads()
    caller = 1 if EVAL_TORCH_THREADS != 1 else 3
    try:
        torch.set_num_threads(caller)
        ev = evaluate_checkpoint(checkpoints[0], laps=2, cars=2, max_lap_s=5.0)
        assert torch.get_num_threads() == caller
    finally:
        torch.set_num_threads(before)
    assert seen == {EVAL_TORCH_THREADS} and ev.entry["torch_threads"] == EVAL_TORCH_THREADS
