"""The lap store (pixelracer.analysis.lapstore), its recording helpers and `pixelracer laps`.

Schema and migrations, two processes writing at once, interrupted writes (an exception and a
SIGKILL in the middle of a transaction), trajectories, the leaderboard and the command line.
"""
from __future__ import annotations

import csv
import json
import multiprocessing as mp
import os
import signal
import sqlite3
import time

import numpy as np
import pytest

from pixelracer.analysis.lapstore import (APPLICATION_ID, SCHEMA_VERSION, LapRecord, LapStore, default_db_path,
                                          normalize_timestamp, pack_trajectory, unpack_trajectory)
from pixelracer.analysis.recording import (DriverInfo, LapTrajectoryRecorder, record_flying_laps,
                                           records_from_flying_laps)
from pixelracer.cli import main

MONZA = {"scenario": "monza", "track": "monza", "car": "ferrari_330_p4", "tyre": "racing_soft",
         "condition": "day_clear"}


def lap(driver_name: str = "built-in AI", driver_kind: str = "builtin", lap_time_s: float = 110.0,
        valid: bool = True, **fields) -> LapRecord:
    """A Monza lap record with the given driver and time (fields override the rest)."""
    base = dict(MONZA, sector_times_s=(30.0, 40.0, lap_time_s - 70.0), off_course_s=0.0, wall_s=0.0)
    base.update(fields)
    return LapRecord(driver_kind=driver_kind, driver_name=driver_name, lap_time_s=lap_time_s, valid=valid, **base)


def small_trajectory(n: int = 50, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {"t": np.arange(n) * 0.1, "x": rng.normal(size=n) * 100, "y": rng.normal(size=n) * 100,
            "speed": rng.uniform(0, 80, n), "steering": rng.normal(size=n) * 0.1,
            "throttle": rng.uniform(0, 1, n), "brake": rng.uniform(0, 1, n)}


# ---- schema, versions, migrations ---------------------------------------------------------------

def test_a_new_store_is_created_at_the_current_schema_in_wal_mode(tmp_path):
    path = tmp_path / "sub" / "laps.sqlite"
    with LapStore(path) as store:
        assert store.schema_version == SCHEMA_VERSION == 2
        assert store.journal_mode == "wal"
        assert store.integrity_check() == "ok"
    raw = sqlite3.connect(path)
    assert raw.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
    assert raw.execute("PRAGMA application_id").fetchone()[0] == APPLICATION_ID
    assert raw.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    tables = {r[0] for r in raw.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    assert {"laps", "trajectories"} <= tables
    raw.close()
    with LapStore(path) as again:  # reopening changes nothing
        assert again.schema_version == SCHEMA_VERSION and again.count() == 0


def _create_v1_store_by_hand(path) -> None:
    """The layout of schema version 1, written with plain SQL: laps only, no provenance, no trajectories."""
    conn = sqlite3.connect(path)
    conn.executescript("""
        CREATE TABLE laps (
            id INTEGER PRIMARY KEY AUTOINCREMENT,
            driver_kind TEXT NOT NULL CHECK (driver_kind IN ('policy', 'builtin', 'reference', 'human')),
            driver_name TEXT NOT NULL, checkpoint_path TEXT, scenario TEXT,
            track TEXT NOT NULL, car TEXT NOT NULL, tyre TEXT NOT NULL, condition TEXT,
            lap_time_s REAL NOT NULL CHECK (lap_time_s > 0), valid INTEGER NOT NULL CHECK (valid IN (0, 1)),
            sector_times_s TEXT NOT NULL DEFAULT '[]', off_course_s REAL, wall_s REAL, recorded_at TEXT NOT NULL);
        INSERT INTO laps (driver_kind, driver_name, checkpoint_path, scenario, track, car, tyre, condition,
                          lap_time_s, valid, sector_times_s, off_course_s, wall_s, recorded_at)
        VALUES ('policy', 'runs/old/best.pt', '/runs/old/best.pt', 'monza', 'monza', 'ferrari_330_p4',
                'racing_soft', 'day_clear', 111.5, 1, '[30.0, 41.0, 40.5]', 0.0, 0.0, '2026-12-01T10:00:00Z'),
               ('human', 'alice', NULL, 'monza', 'monza', 'ferrari_330_p4', 'racing_soft', 'day_clear',
                125.0, 0, '[]', 2.5, NULL, '2026-12-02T10:00:00Z');
        PRAGMA user_version = 1;
    """)
    conn.commit()
    conn.close()


def test_a_version_1_store_is_migrated_on_open_and_keeps_its_laps(tmp_path):
    path = tmp_path / "old.sqlite"
    _create_v1_store_by_hand(path)
    with LapStore(path) as store:
        assert store.schema_version == SCHEMA_VERSION
        old = store.query()
        assert [(x.driver_name, x.lap_time_s, x.valid) for x in old] == [("runs/old/best.pt", 111.5, True),
                                                                          ("alice", 125.0, False)]
        assert old[0].sector_times_s == [30.0, 41.0, 40.5] and old[0].recorded_at == "2026-12-01T10:00:00Z"
        assert old[1].off_course_s == 2.5 and old[1].wall_s is None
        # the columns added by version 2 are empty for the old laps, and the new ones work
        assert old[0].checkpoint_sha256 is None and old[0].git_commit is None and old[0].meta == {}
        assert not old[0].has_trajectory and store.trajectory(old[0].id) is None
        new_id = store.add_lap(lap("built-in AI", lap_time_s=109.2, trajectory=small_trajectory()))
        assert store.trajectory(new_id)["x"].shape == (50,)
        assert [e.driver_name for e in store.leaderboard("monza")] == ["built-in AI", "runs/old/best.pt", "alice"]
        assert store.integrity_check() == "ok"
    raw = sqlite3.connect(path)
    indexes = {r[0] for r in raw.execute("SELECT name FROM sqlite_master WHERE type = 'index'")}
    assert {"laps_course", "laps_driver", "laps_recorded_at"} <= indexes
    raw.close()


def test_newer_foreign_and_non_sqlite_files_are_refused(tmp_path):
    newer = tmp_path / "newer.sqlite"
    with LapStore(newer):
        pass
    conn = sqlite3.connect(newer)
    conn.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    conn.commit()
    conn.close()
    with pytest.raises(ValueError, match="newer than this pixelracer"):
        LapStore(newer)
    foreign = tmp_path / "foreign.sqlite"
    conn = sqlite3.connect(foreign)
    conn.execute("CREATE TABLE laps (x)")
    conn.commit()
    conn.close()
    with pytest.raises(ValueError, match="not a pixelracer lap store"):
        LapStore(foreign)
    text = tmp_path / "notes.txt"
    text.write_text("hello, not a database\n" * 100)
    with pytest.raises(ValueError, match="not a usable lap store"):
        LapStore(text)
    assert text.read_text().startswith("hello")  # left as it was
    with pytest.raises(FileNotFoundError):
        LapStore(tmp_path / "missing.sqlite", create=False)
    assert not (tmp_path / "missing.sqlite").exists()


def test_default_path_is_in_the_users_data_folder(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    assert default_db_path() == tmp_path / "data" / "pixelracer" / "laps.sqlite"
    monkeypatch.delenv("XDG_DATA_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert default_db_path() == tmp_path / "home" / ".local" / "share" / "pixelracer" / "laps.sqlite"


# ---- what a lap row holds -------------------------------------------------------------------

def test_a_stored_lap_keeps_every_field_and_its_provenance(tmp_path):
    with LapStore(tmp_path / "laps.sqlite") as store:
        lap_id = store.add_lap(lap("runs/x/best.pt", "policy", 111.25, checkpoint_path="/abs/runs/x/best.pt",
                                   checkpoint_sha256="ab" * 32, lap_number=3, run_id="run1",
                                   meta={"seed": 0, "weights": "average"}))
        got = store.lap(lap_id)
    assert (got.driver_kind, got.driver_name, got.checkpoint_path, got.checkpoint_sha256) == \
        ("policy", "runs/x/best.pt", "/abs/runs/x/best.pt", "ab" * 32)
    assert (got.scenario, got.track, got.car, got.tyre, got.condition) == tuple(MONZA.values())
    assert (got.lap_time_s, got.valid, got.lap_number, got.run_id) == (111.25, True, 3, "run1")
    assert got.sector_times_s == [30.0, 40.0, 41.25] and got.off_course_s == 0.0 and got.wall_s == 0.0
    assert got.meta == {"seed": 0, "weights": "average"}
    import pixelracer
    assert got.code_version == pixelracer.__version__
    assert got.cpu_model and len(got.recorded_at) == 20 and got.recorded_at.endswith("Z")
    assert got.git_commit is None or len(got.git_commit) == 40


def test_invalid_records_are_rejected():
    with pytest.raises(ValueError, match="driver_kind"):
        lap(driver_kind="robot")
    with pytest.raises(ValueError, match="lap_time_s"):
        lap(lap_time_s=float("nan"))
    with pytest.raises(ValueError, match="same length"):
        lap(trajectory={"x": [1.0, 2.0], "y": [1.0]})
    with pytest.raises(ValueError, match="ISO"):
        normalize_timestamp("yesterday")
    assert normalize_timestamp("2026-12-17") == "2026-12-17T00:00:00Z"
    assert normalize_timestamp("2026-12-17", end_of_day=True) == "2026-12-17T23:59:59Z"
    assert normalize_timestamp("2026-12-17T14:30+01:00") == "2026-12-17T13:30:00Z"


def test_trajectory_round_trip(tmp_path):
    traj = small_trajectory(2000, seed=3)
    blob = pack_trajectory(traj)
    back = unpack_trajectory(blob)
    assert list(back) == list(traj)
    for k, v in traj.items():
        assert back[k].dtype == np.float32
        np.testing.assert_array_equal(back[k], v.astype(np.float32))
    smooth = {"t": np.arange(3000) * 0.1, "s": np.linspace(0, 5793, 3000)}
    assert len(pack_trajectory(smooth)) < 3000 * 2 * 4  # compressed below the raw float32 size
    with LapStore(tmp_path / "laps.sqlite") as store:
        with_id, without_id = store.add_laps([lap(trajectory=traj), lap()])
        stored = store.trajectory(with_id)
        assert store.trajectory(without_id) is None
        assert [x.has_trajectory for x in store.query()] == [True, False]
        with pytest.raises(KeyError):
            store.trajectory(999)
    np.testing.assert_array_equal(stored["speed"], traj["speed"].astype(np.float32))
    with pytest.raises(ValueError):
        unpack_trajectory(b"not a trajectory")


# ---- concurrency and interrupted writes -------------------------------------------------------

def _fork_context():
    if "fork" not in mp.get_all_start_methods():
        pytest.skip("needs the fork start method")
    return mp.get_context("fork")


def _write_many(path: str, writer: str, transactions: int, per_transaction: int, start) -> None:
    """A writer process: wait for the start, then add laps in many small transactions."""
    start.wait(30)
    with LapStore(path) as store:
        for t in range(transactions):
            records = [lap(writer, "policy", 100.0 + t + i / 100, run_id=f"{writer}-{t}", lap_number=i + 1,
                           trajectory=small_trajectory(20, seed=t * 100 + i)) for i in range(per_transaction)]
            store.add_laps(records)
            time.sleep(0.01)  # as an evaluation does between its writes: lets the other writer in


def test_two_processes_writing_at_once_lose_nothing(tmp_path):
    ctx = _fork_context()
    path = str(tmp_path / "shared.sqlite")  # not created yet: both writers open it at once
    start = ctx.Event()
    writers = [ctx.Process(target=_write_many, args=(path, name, 25, 8, start)) for name in ("alpha", "beta")]
    for w in writers:
        w.start()
    start.set()
    for w in writers:
        w.join(120)
    assert [w.exitcode for w in writers] == [0, 0]
    with LapStore(path) as store:
        assert store.count() == 2 * 25 * 8
        assert store.integrity_check() == "ok"
        for name in ("alpha", "beta"):
            own = store.query(driver_name=name)
            assert len(own) == 25 * 8
            assert sorted({x.run_id for x in own}) == sorted(f"{name}-{t}" for t in range(25))
            assert all(x.has_trajectory for x in own)
        order = [x.driver_name for x in store.query()]
        assert sum(a != b for a, b in zip(order, order[1:])) >= 1  # the writers took turns: they overlapped
        ids = [x.id for x in store.query()]
        assert len(set(ids)) == len(ids)
    raw = sqlite3.connect(path)
    assert raw.execute("SELECT count(*) FROM trajectories").fetchone()[0] == 2 * 25 * 8
    assert raw.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    raw.close()


def _killed_mid_transaction(path: str, inside) -> None:
    """Add laps from a generator that, after 40 laps, says so and hangs until the process is killed."""
    def records():
        for i in range(40):
            yield lap("doomed", "human", 120.0 + i, trajectory=small_trajectory(30, seed=i))
        inside.set()
        time.sleep(600)
        yield lap("doomed", "human", 200.0)

    with LapStore(path) as store:
        store.add_laps(records())


def test_a_writer_killed_mid_transaction_leaves_nothing_partial(tmp_path):
    ctx = _fork_context()
    path = str(tmp_path / "laps.sqlite")
    with LapStore(path) as store:
        earlier = store.add_laps([lap("built-in AI", lap_time_s=109.0 + i, trajectory=small_trajectory(10, i))
                                  for i in range(3)])
    inside = ctx.Event()
    proc = ctx.Process(target=_killed_mid_transaction, args=(path, inside))
    proc.start()
    assert inside.wait(60), "the writer never got into its transaction"
    os.kill(proc.pid, signal.SIGKILL)
    proc.join(30)
    assert proc.exitcode == -signal.SIGKILL
    with LapStore(path, busy_timeout_s=5.0) as store:
        assert store.integrity_check() == "ok"
        assert [x.id for x in store.query()] == earlier
        assert store.count(driver_name="doomed") == 0
        assert store.trajectory(earlier[2])["x"].shape == (10,)
        store.add_lap(lap("after", "human", 130.0))  # the dead writer's lock is gone
        assert store.count() == 4


def test_an_exception_mid_transaction_stores_none_of_its_laps(tmp_path):
    def failing():
        for i in range(5):
            yield lap("partial", "human", 120.0 + i)
        raise RuntimeError("evaluation crashed")

    with LapStore(tmp_path / "laps.sqlite") as store:
        store.add_laps([lap("built-in AI")])
        with pytest.raises(RuntimeError, match="evaluation crashed"):
            store.add_laps(failing())
        with pytest.raises(TypeError):
            store.add_laps([lap("partial", "human"), {"lap_time_s": 100.0}])
        assert [x.driver_name for x in store.query()] == ["built-in AI"]
        assert store.add_laps([lap("next", "human")]) == [2]  # not even the rolled-back ids were kept
        assert store.integrity_check() == "ok"


# ---- the leaderboard and filters ------------------------------------------------------------

@pytest.fixture()
def filled_store(tmp_path):
    path = tmp_path / "laps.sqlite"
    day1, day2, day3 = "2026-12-01T12:00:00Z", "2026-12-02T12:00:00Z", "2026-12-03T12:00:00Z"
    with LapStore(path) as store:
        store.add_laps([
            lap("built-in AI", "builtin", 109.2, recorded_at=day1),
            lap("built-in AI", "builtin", 108.9, recorded_at=day2),
            lap("built-in AI", "builtin", 105.0, valid=False, recorded_at=day2),  # faster but invalid
            lap("reference lap", "reference", 104.1, recorded_at=day1),
            lap("runs/a/best.pt", "policy", 111.1, checkpoint_sha256="a" * 64, recorded_at=day3),
            lap("runs/a/best.pt", "policy", 110.5, checkpoint_sha256="b" * 64, recorded_at=day3),  # retrained
            lap("alice", "human", 108.9, recorded_at=day3),  # ties the AI's best, later: ranked behind
            lap("bob", "human", 130.0, valid=False, recorded_at=day3),
            lap("bob", "human", 104.0, valid=False, recorded_at=day1),
            lap("built-in AI", "builtin", 90.0, scenario="oval", track="oval", recorded_at=day2),
            lap("built-in AI", "builtin", 112.0, car="porsche_959", recorded_at=day2),  # another car at Monza
        ])
    return path


def test_leaderboard_ranks_each_drivers_best_valid_lap(filled_store):
    with LapStore(filled_store) as store:
        board = [e for e in store.leaderboard("monza") if e.rank is not None or e.driver_name == "bob"]
        ferrari = store.leaderboards(scenario="monza", car="ferrari_330_p4")[0].entries
    names = [(e.rank, e.driver_name, e.checkpoint_sha256 and e.checkpoint_sha256[0]) for e in ferrari]
    assert names == [(1, "reference lap", None), (2, "built-in AI", None), (3, "alice", None),
                     (4, "runs/a/best.pt", "b"), (5, "runs/a/best.pt", "a"), (None, "bob", None)]
    ai = ferrari[1]
    assert (ai.best_lap_s, ai.laps, ai.valid_laps, ai.date) == (108.9, 3, 2, "2026-12-02T12:00:00Z")
    assert ai.gap_s == pytest.approx(108.9 - 104.1)
    assert ferrari[0].gap_s == 0.0
    bob = ferrari[-1]
    assert (bob.best_lap_s, bob.gap_s, bob.laps, bob.valid_laps, bob.date) == (None, None, 2, 0, "2026-12-03T12:00:00Z")
    # the Porsche's lap at Monza is its own board, after the Ferrari's
    assert board[-1].driver_name == "built-in AI" and board[-1].best_lap_s == 112.0 and board[-1].rank == 1


def test_leaderboards_are_per_course_and_filtered(filled_store):
    with LapStore(filled_store) as store:
        boards = store.leaderboards()
        assert [(b.scenario, b.car) for b in boards] == [("monza", "ferrari_330_p4"), ("monza", "porsche_959"),
                                                         ("oval", "ferrari_330_p4")]
        assert boards[0].title == "monza (monza, ferrari_330_p4, racing_soft)"
        humans = store.leaderboard("monza", driver_kind="human")
        assert [(e.rank, e.driver_name) for e in humans] == [(1, "alice"), (None, "bob")]
        valid_only = store.leaderboard("monza", car="ferrari_330_p4", valid=True)
        assert "bob" not in [e.driver_name for e in valid_only]
        assert [e.laps for e in valid_only if e.driver_name == "built-in AI"] == [2]
        assert [e.driver_name for e in store.leaderboard("monza", since="2026-12-03")] == \
            ["alice", "runs/a/best.pt", "runs/a/best.pt", "bob"]
        assert store.count(until="2026-12-01") == 3  # a bare date includes its day
        assert store.count(since="2026-12-02T00:00", until="2026-12-02T23:00") == 4
        assert store.count(scenario="monza", valid=False) == 3
        assert store.leaderboard("tokyo") == []
        with pytest.raises(ValueError, match="driver kind"):
            store.count(driver_kind="robot")


def test_csv_export_has_one_row_per_lap_with_sector_columns(filled_store, tmp_path):
    out = tmp_path / "laps.csv"
    with LapStore(filled_store) as store:
        assert store.export_csv(out, scenario="monza", driver_kind="builtin") == 4
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4
    assert {"id", "driver_name", "lap_time_s", "valid", "sector_1_s", "sector_3_s", "recorded_at", "cpu_model",
            "code_version", "meta"} <= set(rows[0])
    assert sorted(float(r["lap_time_s"]) for r in rows) == [105.0, 108.9, 109.2, 112.0]
    assert {r["valid"] for r in rows} == {"0", "1"}
    assert float(rows[0]["sector_1_s"]) == 30.0


# ---- from an evaluation to stored laps --------------------------------------------------------

def test_records_from_an_evaluation_dict_and_a_flying_lap_result(tmp_path):
    from pixelracer.env.flying_lap import FlyingLapResult
    checkpoint = tmp_path / "best.pt"
    checkpoint.write_bytes(b"weights" * 1000)
    driver = DriverInfo.policy(checkpoint, name="monza vision")
    import hashlib
    assert driver.checkpoint_sha256 == hashlib.sha256(checkpoint.read_bytes()).hexdigest()
    evaluated = {"lap_times": [111.0, 112.5], "valid": [True, False], "sector_times": [[30, 40, 41], [30, 41, 41.5]],
                 "off_course_s": [0.0, 1.5], "wall_s": [0.0, 0.0], "best_valid_lap_s": 111.0}
    recs = records_from_flying_laps(evaluated, driver, {"scenario": "monza"}, meta={"seed": 0},
                                    trajectories=[small_trajectory(5)])
    assert [(r.lap_number, r.lap_time_s, r.valid, r.off_course_s) for r in recs] == [(1, 111.0, True, 0.0),
                                                                                      (2, 112.5, False, 1.5)]
    assert (recs[0].track, recs[0].car, recs[0].tyre, recs[0].condition) == \
        ("monza", "ferrari_330_p4", "racing_soft", "day_clear")  # taken from the scenario
    assert recs[0].run_id == recs[1].run_id and recs[0].trajectory is not None and recs[1].trajectory is None
    result = FlyingLapResult(lap_times=[20.7], valid=[True], sector_times=[[7.0, 7.0, 6.7]], off_course_s=[0.0],
                             wall_s=[0.0], completed=True, elapsed_s=30.0)
    oval = {"scenario": None, "track": "oval", "car": "ferrari_330_p4", "tyre": "racing_soft", "condition": "night"}
    db = tmp_path / "laps.sqlite"
    ids = record_flying_laps(db, result, DriverInfo.builtin(), oval)
    eval_json = {"lap_times_s": [111.0], "valid": [True], "off_course_s": [0.0], "wall_contact_s": [0.2]}
    ids += record_flying_laps(db, eval_json, driver, {"scenario": "monza"})
    with LapStore(db) as store:
        stored = store.query()
    assert [x.id for x in stored] == ids
    assert (stored[0].scenario, stored[0].track, stored[0].sector_times_s) == (None, "oval", [7.0, 7.0, 6.7])
    assert (stored[1].driver_kind, stored[1].wall_s, stored[1].sector_times_s) == ("policy", 0.2, [])
    with pytest.raises(ValueError, match="validity"):
        records_from_flying_laps({"lap_times": [1.0, 2.0], "valid": [True]}, driver, {"scenario": "monza"})
    with pytest.raises(ValueError, match="no track"):
        records_from_flying_laps(evaluated, driver, {"car": "x", "tyre": "y"})


def test_the_recorder_keeps_each_timed_lap_of_a_real_run(tmp_path):
    from pixelracer.env.flying_lap import run_flying_laps
    from pixelracer.reference import builtin_env, compute_reference
    from pixelracer.reference.reference import builtin_driver
    ref = compute_reference("oval", "ferrari_330_p4", "racing_soft")
    protocol = ref.protocol(laps=2)
    env = builtin_env(ref, protocol)
    recorder = LapTrajectoryRecorder(env)
    res = run_flying_laps(env, builtin_driver(ref, None, env.proprio_names), protocol, on_step=recorder.on_step)
    assert len(res.lap_times) == len(recorder.laps) == 2
    for lap_time, traj in zip(res.lap_times, recorder.laps):
        assert set(traj) == {"t", "s", "x", "y", "speed", "steering", "throttle", "brake"}
        assert traj["t"][0] < 0.2 and abs(traj["t"][-1] - lap_time) < 0.2  # from the line to the line
        assert np.all(np.diff(traj["t"]) > 0) and np.all(traj["speed"] > 10.0)
        assert 0.0 <= traj["throttle"].min() and traj["throttle"].max() <= 1.0
    task = {"track": "oval", "car": "ferrari_330_p4", "tyre": "racing_soft", "condition": "day_clear"}
    ids = record_flying_laps(tmp_path / "laps.sqlite", res, DriverInfo.builtin(), task, trajectories=recorder.laps)
    with LapStore(tmp_path / "laps.sqlite") as store:
        back = store.trajectory(ids[1])
    np.testing.assert_allclose(back["x"], recorder.laps[1]["x"])


# ---- the command line -----------------------------------------------------------------------

def test_cli_laps_json_table_and_csv(filled_store, tmp_path, capsys):
    assert main(["laps", "--db", str(filled_store), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["exists"] and data["laps"] == 11 and len(data["leaderboards"]) == 3
    first = data["leaderboards"][0]
    assert (first["scenario"], first["car"]) == ("monza", "ferrari_330_p4")
    assert [e["driver_name"] for e in first["entries"]][:2] == ["reference lap", "built-in AI"]

    assert main(["laps", "--db", str(filled_store), "--scenario", "monza", "--driver-kind", "human",
                 "--valid-only", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["filters"] == {"scenario": "monza", "driver_kind": "human", "valid": True}
    assert [[e["driver_name"] for e in b["entries"]] for b in data["leaderboards"]] == [["alice"]]

    assert main(["laps", "--db", str(filled_store), "--since", "2026-12-02", "--until", "2026-12-02"]) == 0
    text = capsys.readouterr().out
    assert "monza (monza, ferrari_330_p4, racing_soft)" in text and "rank" in text and "1:48.900" in text
    assert "reference lap" not in text  # stored on the first

    out = tmp_path / "export.csv"
    assert main(["laps", "--db", str(filled_store), "--driver-kind", "policy", "--csv", str(out)]) == 0
    assert "wrote 2 laps" in capsys.readouterr().out
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["driver_name"] for r in rows] == ["runs/a/best.pt"] * 2


def test_cli_laps_says_when_there_is_nothing(tmp_path, capsys):
    missing = tmp_path / "none.sqlite"
    assert main(["laps", "--db", str(missing)]) == 0
    assert "no lap store at" in capsys.readouterr().out
    assert not missing.exists()
    assert main(["laps", "--db", str(missing), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["exists"] is False
    assert main(["laps", "--db", str(missing), "--csv", str(tmp_path / "x.csv")]) == 2
    assert "no lap store" in capsys.readouterr().err
    empty = tmp_path / "empty.sqlite"
    LapStore(empty).close()
    assert main(["laps", "--db", str(empty)]) == 0
    assert "no laps in" in capsys.readouterr().out
    assert main(["laps", "--db", str(empty), "--since", "last tuesday"]) == 2
    assert "not an ISO date" in capsys.readouterr().err


def test_cli_laps_uses_the_default_store(monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path))
    record_flying_laps(None, {"lap_times": [109.2], "valid": [True]}, DriverInfo.builtin(), {"scenario": "monza"})
    assert (tmp_path / "pixelracer" / "laps.sqlite").exists()
    assert main(["laps"]) == 0
    assert "built-in AI" in capsys.readouterr().out


def test_reference_command_records_the_reference_and_the_ai(tmp_path, capsys):
    """`pixelracer reference` puts the reference lap and the built-in AI's laps on the leaderboard."""
    import json

    from pixelracer.cli import main
    db = tmp_path / "laps.sqlite"
    assert main(["reference", "--scenario", "monza", "--track", "oval", "--car", "alfa_romeo_4c", "--tyre",
                 "sport_medium", "--laps", "1", "--db", str(db), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    with LapStore(db) as store:
        kinds = sorted(lap.driver_kind for lap in store.query())
        assert kinds == ["builtin", "reference"] and len(data["store"]["lap_ids"]) == 2
    assert main(["reference", "--track", "oval", "--car", "alfa_romeo_4c", "--tyre", "sport_medium", "--laps", "1",
                 "--db", str(db), "--no-store", "--no-ai"]) == 0
    with LapStore(db) as store:
        assert store.count() == 2
