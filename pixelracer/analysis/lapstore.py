"""The lap store: every lap anyone drove, in one SQLite file, and the leaderboard built from it.

    from pixelracer.analysis.lapstore import LapRecord, LapStore
    with LapStore() as store:                             # default file: default_db_path()
        store.add_laps([LapRecord(driver_kind="builtin", driver_name="built-in AI", scenario="monza",
                                  track="monza", car="ferrari_330_p4", tyre="racing_soft",
                                  lap_time_s=109.202, valid=True)])
        for entry in store.leaderboard("monza"):
            print(entry.rank, entry.driver_name, entry.best_lap_s)

A lap row holds who drove it (driver kind `policy`, `builtin`, `reference` or `human`; a name; for a
policy its checkpoint's path and SHA-256), the task (scenario, track, car, tyre, condition), the
lap time, validity, sector times, off-course and wall-contact seconds, when it was stored (UTC ISO
8601), the code version (`pixelracer.__version__` and the git commit when known), the CPU model,
and optionally the lap's trajectory: named float32 columns (position, speed, steering, pedals)
packed with numpy and zlib into one BLOB (`pack_trajectory`, `unpack_trajectory`).

Robustness: the file is in WAL mode; every write is one `BEGIN IMMEDIATE` transaction, so an
interrupted write (exception, killed process) leaves nothing of that write behind; the busy timeout
makes a second writer wait for the first instead of failing. The schema is versioned with
`PRAGMA user_version` and `MIGRATIONS` are applied in order when a store is opened.

Only the standard library's sqlite3 and numpy are used. See docs/laps.md.
"""
from __future__ import annotations

import csv
import dataclasses
import functools
import hashlib
import json
import math
import os
import sqlite3
import struct
import subprocess
import time
import zlib
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import date, datetime, timedelta, timezone
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

import numpy as np

from ..machine import cpu_model

DRIVER_KINDS = ("policy", "builtin", "reference", "human")
"""Who can drive a lap: a trained policy, the built-in AI, the reference lap, a person."""

TRAJECTORY_COLUMNS = ("t", "s", "x", "y", "speed", "steering", "throttle", "brake")
"""The usual trajectory columns: lap time (s), arc length (m), position x, y (m), speed (m/s),
road-wheel steering angle (rad), throttle and brake in [0, 1]. Any other named columns may be stored."""

APPLICATION_ID = 0x50584C52  # 'PXLR' in the SQLite header: marks the file as a pixelracer lap store
_TRAJECTORY_MAGIC = b"PXT1"
_TIME_FORMAT = "%Y-%m-%dT%H:%M:%SZ"


# ---------------------------------------------------------------------------------------------
# where the store lives, and what every lap records about the code and machine that drove it

def default_db_path() -> Path:
    """$XDG_DATA_HOME/pixelracer/laps.sqlite, or ~/.local/share/pixelracer/laps.sqlite without it."""
    base = os.environ.get("XDG_DATA_HOME") or os.path.join(os.path.expanduser("~"), ".local", "share")
    return Path(base) / "pixelracer" / "laps.sqlite"


def code_version() -> str:
    """The installed pixelracer's version (`pixelracer.__version__`)."""
    from .. import __version__
    return __version__


@functools.lru_cache(maxsize=1)
def git_commit() -> str | None:
    """The git commit of the pixelracer source tree this process runs, or None outside a git checkout."""
    package_dir = Path(__file__).resolve().parent.parent
    try:
        out = subprocess.run(["git", "-C", str(package_dir), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=5.0, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    commit = out.stdout.strip()
    return commit if out.returncode == 0 and len(commit) >= 7 else None


def file_sha256(path: str | os.PathLike) -> str:
    """The SHA-256 hex digest of a file (a policy checkpoint), read in 1 MiB chunks."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


# ---------------------------------------------------------------------------------------------
# timestamps: stored as fixed-width UTC strings, so that SQL string comparison orders them

def utc_now_iso() -> str:
    """Now, in UTC, as the store writes dates: '2026-12-17T20:42:22Z'."""
    return datetime.now(timezone.utc).strftime(_TIME_FORMAT)


def normalize_timestamp(value: str | datetime | date, end_of_day: bool = False) -> str:
    """A date or date-time (ISO 8601 text, `datetime` or `date`) as the store's UTC string.

    A naive date-time is taken as UTC. A bare date means its first second, or with `end_of_day`
    its last (so that `until='2026-12-17'` includes that day).
    """
    if isinstance(value, str):
        text = value.strip()
        try:
            parsed: date | datetime = datetime.fromisoformat(text) if len(text) > 10 else date.fromisoformat(text)
        except ValueError:
            raise ValueError(f"not an ISO date or date-time: {value!r} (e.g. 2026-12-17 or 2026-12-17T14:30)") from None
        value = parsed
    if not isinstance(value, datetime):
        day = datetime(value.year, value.month, value.day, tzinfo=timezone.utc)
        value = day + timedelta(days=1, seconds=-1) if end_of_day else day
    if value.tzinfo is None:
        value = value.replace(tzinfo=timezone.utc)
    return value.astimezone(timezone.utc).strftime(_TIME_FORMAT)


# ---------------------------------------------------------------------------------------------
# trajectories: named float32 columns in one compressed BLOB

def pack_trajectory(columns: Mapping[str, Sequence[float] | np.ndarray]) -> bytes:
    """Named 1-D columns of equal length as one BLOB: float32, zlib-compressed, with a small header.

    `unpack_trajectory` reverses it (values rounded to float32).
    """
    names, arrays = _checked_columns(columns)
    header = json.dumps({"columns": names, "samples": len(arrays[0]) if arrays else 0}).encode()
    body = np.stack(arrays).astype("<f4").tobytes() if arrays else b""
    return _TRAJECTORY_MAGIC + zlib.compress(struct.pack("<I", len(header)) + header + body, 6)


def unpack_trajectory(blob: bytes) -> dict[str, np.ndarray]:
    """The columns of a BLOB written by `pack_trajectory`, as float32 arrays."""
    if not blob.startswith(_TRAJECTORY_MAGIC):
        raise ValueError("not a pixelracer trajectory blob")
    raw = zlib.decompress(blob[len(_TRAJECTORY_MAGIC):])
    (header_len,) = struct.unpack_from("<I", raw)
    header = json.loads(raw[4:4 + header_len])
    names, samples = header["columns"], int(header["samples"])
    data = np.frombuffer(raw, dtype="<f4", offset=4 + header_len).reshape(len(names), samples)
    return {name: data[i].astype(np.float32) for i, name in enumerate(names)}


def _checked_columns(columns: Mapping[str, Any]) -> tuple[list[str], list[np.ndarray]]:
    """Column names and float arrays, checked: non-empty names, 1-D, all the same length."""
    names = [str(k) for k in columns]
    if any(not n for n in names):
        raise ValueError("trajectory column names must be non-empty")
    arrays = [np.asarray(columns[k], dtype=np.float64) for k in columns]
    if any(a.ndim != 1 for a in arrays):
        raise ValueError("trajectory columns must be 1-D arrays")
    if len({len(a) for a in arrays}) > 1:
        lengths = {n: len(a) for n, a in zip(names, arrays)}
        raise ValueError(f"trajectory columns must have the same length, got {lengths}")
    return names, arrays


# ---------------------------------------------------------------------------------------------
# the records

@dataclass(frozen=True, kw_only=True)
class LapRecord:
    """One lap to store. Provenance fields left None are filled when it is stored: `recorded_at`
    (now, UTC), `code_version`, `git_commit` and `cpu_model` (this process's)."""

    driver_kind: str
    """'policy', 'builtin', 'reference' or 'human' (DRIVER_KINDS)"""
    driver_name: str
    """a checkpoint's name, 'built-in AI', a person's name"""
    track: str
    car: str
    tyre: str
    lap_time_s: float
    valid: bool
    scenario: str | None = None
    """the scenario name when the lap drove one (monza, tokyo, spa); None for another combination"""
    condition: str | None = None
    sector_times_s: Sequence[float] = ()
    off_course_s: float | None = None
    wall_s: float | None = None
    checkpoint_path: str | None = None
    checkpoint_sha256: str | None = None
    lap_number: int | None = None
    """the lap's number (1-based) in the run that drove it"""
    run_id: str | None = None
    """groups the laps of one run (an evaluation, a driving session)"""
    recorded_at: str | datetime | None = None
    code_version: str | None = None
    git_commit: str | None = None
    cpu_model: str | None = None
    meta: Mapping[str, Any] = field(default_factory=dict)
    """anything else worth keeping (seed, weights, protocol), JSON-serialisable"""
    trajectory: Mapping[str, Sequence[float] | np.ndarray] | None = None
    """named columns along the lap (TRAJECTORY_COLUMNS or others), all of one length"""

    def __post_init__(self) -> None:
        if self.driver_kind not in DRIVER_KINDS:
            raise ValueError(f"driver_kind must be one of {', '.join(DRIVER_KINDS)}, got {self.driver_kind!r}")
        if not str(self.driver_name or "").strip():
            raise ValueError("driver_name must not be empty")
        for name in ("track", "car", "tyre"):
            if not getattr(self, name):
                raise ValueError(f"{name} must not be empty")
        if not (math.isfinite(float(self.lap_time_s)) and float(self.lap_time_s) > 0.0):
            raise ValueError(f"lap_time_s must be finite and > 0, got {self.lap_time_s}")
        if not all(math.isfinite(float(t)) for t in self.sector_times_s):
            raise ValueError(f"sector times must be finite, got {list(self.sector_times_s)}")
        if self.trajectory is not None:
            _checked_columns(self.trajectory)


@dataclass(frozen=True)
class Lap:
    """A stored lap, as `LapStore.query` returns it (the trajectory: `LapStore.trajectory(id)`)."""

    id: int
    driver_kind: str
    driver_name: str
    checkpoint_path: str | None
    checkpoint_sha256: str | None
    scenario: str | None
    track: str
    car: str
    tyre: str
    condition: str | None
    lap_number: int | None
    lap_time_s: float
    valid: bool
    sector_times_s: list[float]
    off_course_s: float | None
    wall_s: float | None
    recorded_at: str
    run_id: str | None
    code_version: str | None
    git_commit: str | None
    cpu_model: str | None
    meta: dict[str, Any]
    has_trajectory: bool

    def to_dict(self) -> dict[str, Any]:
        """Plain data (for JSON)."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class LeaderboardEntry:
    """One driver's line on a leaderboard: the best valid lap and how many laps it drove.

    `rank` and `best_lap_s` are None for a driver without a valid lap (listed after the ranked
    ones); `date` is the best lap's (or, without one, the latest lap's)."""

    rank: int | None
    driver_kind: str
    driver_name: str
    checkpoint_sha256: str | None
    best_lap_s: float | None
    gap_s: float | None
    best_lap_id: int | None
    laps: int
    valid_laps: int
    date: str

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class Leaderboard:
    """The leaderboard of one course: a scenario with one track, car and tyre."""

    scenario: str | None
    track: str
    car: str
    tyre: str
    entries: list[LeaderboardEntry]

    @property
    def title(self) -> str:
        """'monza (monza, ferrari_330_p4, racing_soft)'."""
        return f"{self.scenario or 'no scenario'} ({self.track}, {self.car}, {self.tyre})"

    def to_dict(self) -> dict[str, Any]:
        return {"scenario": self.scenario, "track": self.track, "car": self.car, "tyre": self.tyre,
                "entries": [e.to_dict() for e in self.entries]}


# ---------------------------------------------------------------------------------------------
# the schema and its migrations

def _migrate_to_v1(conn: sqlite3.Connection) -> None:
    """The first layout: one table of laps."""
    conn.execute("""
        CREATE TABLE laps (
            id INTEGER PRIMARY KEY AUTOINCREMENT,
            driver_kind TEXT NOT NULL CHECK (driver_kind IN ('policy', 'builtin', 'reference', 'human')),
            driver_name TEXT NOT NULL,
            checkpoint_path TEXT,
            scenario TEXT,
            track TEXT NOT NULL,
            car TEXT NOT NULL,
            tyre TEXT NOT NULL,
            condition TEXT,
            lap_time_s REAL NOT NULL CHECK (lap_time_s > 0),
            valid INTEGER NOT NULL CHECK (valid IN (0, 1)),
            sector_times_s TEXT NOT NULL DEFAULT '[]',
            off_course_s REAL,
            wall_s REAL,
            recorded_at TEXT NOT NULL
        )""")


def _migrate_to_v2(conn: sqlite3.Connection) -> None:
    """Provenance (checkpoint hash, run, code version, git commit, CPU model, extras), trajectories, indexes."""
    for column in ("checkpoint_sha256 TEXT", "lap_number INTEGER", "run_id TEXT", "code_version TEXT",
                   "git_commit TEXT", "cpu_model TEXT", "meta TEXT NOT NULL DEFAULT '{}'"):
        conn.execute(f"ALTER TABLE laps ADD COLUMN {column}")
    conn.execute("""
        CREATE TABLE trajectories (
            lap_id INTEGER PRIMARY KEY REFERENCES laps(id) ON DELETE CASCADE,
            samples INTEGER NOT NULL,
            columns TEXT NOT NULL,
            data BLOB NOT NULL
        )""")
    conn.execute("CREATE INDEX laps_course ON laps (scenario, track, car, tyre)")
    conn.execute("CREATE INDEX laps_driver ON laps (driver_kind, driver_name)")
    conn.execute("CREATE INDEX laps_recorded_at ON laps (recorded_at)")


MIGRATIONS: list[tuple[int, str, Callable[[sqlite3.Connection], None]]] = [
    (1, "laps table", _migrate_to_v1),
    (2, "provenance columns, trajectories table, indexes", _migrate_to_v2),
]
"""(version, what it does, function): applied in order, each to a store at the version before it."""

SCHEMA_VERSION = MIGRATIONS[-1][0]

_LAP_COLUMNS = ("driver_kind", "driver_name", "checkpoint_path", "checkpoint_sha256", "scenario", "track", "car",
                "tyre", "condition", "lap_number", "lap_time_s", "valid", "sector_times_s", "off_course_s", "wall_s",
                "recorded_at", "run_id", "code_version", "git_commit", "cpu_model", "meta")


# ---------------------------------------------------------------------------------------------
# the store

class LapStore:
    """A lap store in one SQLite file (see the module docstring).

    path: the file (default `default_db_path()`); its folder is created. create=False: a missing
    file is a FileNotFoundError instead of a new store. busy_timeout_s: how long a write waits for
    another process's write to finish. Use as a context manager, or call `close()`.
    """

    def __init__(self, path: str | os.PathLike | None = None, *, create: bool = True,
                 busy_timeout_s: float = 60.0):
        self.path = Path(path) if path is not None else default_db_path()
        if not self.path.exists():
            if not create:
                raise FileNotFoundError(f"no lap store at {self.path}")
            self.path.parent.mkdir(parents=True, exist_ok=True)
        self.busy_timeout_s = float(busy_timeout_s)
        self._conn = sqlite3.connect(str(self.path), timeout=self.busy_timeout_s, isolation_level=None)
        try:
            self._conn.row_factory = sqlite3.Row
            self._conn.execute(f"PRAGMA busy_timeout = {int(self.busy_timeout_s * 1000)}")
            self.journal_mode = self._enable_wal()
            self._conn.execute("PRAGMA foreign_keys = ON")
            self._migrate()
        except sqlite3.DatabaseError as exc:
            self._conn.close()
            raise ValueError(f"{self.path} is not a usable lap store: {exc}") from None
        except BaseException:
            self._conn.close()
            raise

    # ---- lifecycle ----
    def close(self) -> None:
        """Close the connection (the store stays on disk)."""
        self._conn.close()

    def __enter__(self) -> "LapStore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def schema_version(self) -> int:
        """The file's schema version (PRAGMA user_version); SCHEMA_VERSION once opened."""
        return int(self._conn.execute("PRAGMA user_version").fetchone()[0])

    def integrity_check(self) -> str:
        """SQLite's `PRAGMA integrity_check`: 'ok' for a sound file, else the problems found."""
        return "\n".join(str(r[0]) for r in self._conn.execute("PRAGMA integrity_check"))

    # ---- opening ----
    def _enable_wal(self) -> str:
        """Switch the file to WAL mode, retrying while another process holds the lock it needs."""
        deadline = time.monotonic() + self.busy_timeout_s
        while True:
            try:
                return str(self._conn.execute("PRAGMA journal_mode = WAL").fetchone()[0]).lower()
            except sqlite3.OperationalError as exc:
                lock_error = "locked" in str(exc) or "busy" in str(exc)
                if not lock_error or time.monotonic() > deadline:
                    raise
                time.sleep(0.05)

    def _migrate(self) -> None:
        """Bring the file to SCHEMA_VERSION, applying the pending MIGRATIONS in one transaction."""
        if self.schema_version == SCHEMA_VERSION and self._application_id() == APPLICATION_ID:
            return
        with self._write_transaction():
            version = self.schema_version  # re-read under the write lock: another process may have migrated
            self._check_is_lap_store(version)
            if version > SCHEMA_VERSION:
                raise ValueError(f"{self.path} has lap-store schema version {version}, newer than this "
                                 f"pixelracer's {SCHEMA_VERSION}: upgrade pixelracer to read it")
            for target, _, migrate in MIGRATIONS:
                if target > version:
                    migrate(self._conn)
            self._conn.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
            self._conn.execute(f"PRAGMA application_id = {APPLICATION_ID}")

    def _application_id(self) -> int:
        return int(self._conn.execute("PRAGMA application_id").fetchone()[0])

    def _check_is_lap_store(self, version: int) -> None:
        """Refuse an SQLite file that belongs to something else."""
        app_id = self._application_id()
        foreign_tables = version == 0 and self._conn.execute(
            "SELECT count(*) FROM sqlite_master WHERE type = 'table'").fetchone()[0] > 0
        if app_id not in (0, APPLICATION_ID) or foreign_tables:
            raise ValueError(f"{self.path} is an SQLite file but not a pixelracer lap store")

    @contextmanager
    def _write_transaction(self) -> Iterator[None]:
        """BEGIN IMMEDIATE ... COMMIT; anything raised inside rolls the whole transaction back."""
        self._conn.execute("BEGIN IMMEDIATE")
        try:
            yield
        except BaseException:
            self._conn.execute("ROLLBACK")
            raise
        self._conn.execute("COMMIT")

    # ---- writing ----
    def add_lap(self, record: LapRecord) -> int:
        """Store one lap; returns its id."""
        return self.add_laps([record])[0]

    def add_laps(self, records: Iterable[LapRecord]) -> list[int]:
        """Store laps in one transaction (all or none); returns their ids in order.

        `records` may be any iterable, consumed inside the transaction: if it raises, or the process
        dies, before the end, none of its laps is stored.
        """
        defaults = {"recorded_at": utc_now_iso(), "code_version": code_version(), "git_commit": git_commit(),
                    "cpu_model": cpu_model()}
        ids: list[int] = []
        with self._write_transaction():
            for record in records:
                ids.append(self._insert(record, defaults))
        return ids

    def _insert(self, record: LapRecord, defaults: Mapping[str, Any]) -> int:
        if not isinstance(record, LapRecord):
            raise TypeError(f"add_laps takes LapRecord objects, got {type(record).__name__}")
        row = _record_row(record, defaults)
        sql = f"INSERT INTO laps ({', '.join(_LAP_COLUMNS)}) VALUES ({', '.join('?' * len(_LAP_COLUMNS))})"
        lap_id = int(self._conn.execute(sql, [row[c] for c in _LAP_COLUMNS]).lastrowid)
        if record.trajectory is not None:
            names, arrays = _checked_columns(record.trajectory)
            self._conn.execute("INSERT INTO trajectories (lap_id, samples, columns, data) VALUES (?, ?, ?, ?)",
                               (lap_id, len(arrays[0]) if arrays else 0, json.dumps(names),
                                pack_trajectory(record.trajectory)))
        return lap_id

    # ---- reading ----
    def query(self, *, scenario: str | None = None, driver_kind: str | None = None, driver_name: str | None = None,
              track: str | None = None, car: str | None = None, tyre: str | None = None,
              valid: bool | None = None, since: str | datetime | date | None = None,
              until: str | datetime | date | None = None, run_id: str | None = None,
              limit: int | None = None) -> list[Lap]:
        """Stored laps matching every filter given, oldest first.

        valid: True only valid laps, False only invalid ones. since / until: dates or date-times
        (ISO text or objects; naive means UTC), both inclusive; a bare `until` date includes its day.
        """
        where, params = _where_clause(scenario=scenario, driver_kind=driver_kind, driver_name=driver_name,
                                      track=track, car=car, tyre=tyre, valid=valid, since=since, until=until,
                                      run_id=run_id)
        sql = ("SELECT laps.*, trajectories.lap_id IS NOT NULL AS has_trajectory FROM laps "
               f"LEFT JOIN trajectories ON trajectories.lap_id = laps.id {where} ORDER BY recorded_at, laps.id")
        if limit is not None:
            sql += f" LIMIT {int(limit)}"
        return [_lap_from_row(r) for r in self._conn.execute(sql, params)]

    def count(self, **filters: Any) -> int:
        """How many stored laps match the filters (those of `query`, without `limit`)."""
        where, params = _where_clause(**filters)
        return int(self._conn.execute(f"SELECT count(*) FROM laps {where}", params).fetchone()[0])

    def lap(self, lap_id: int) -> Lap:
        """The stored lap with this id (KeyError when there is none)."""
        row = self._conn.execute("SELECT laps.*, trajectories.lap_id IS NOT NULL AS has_trajectory FROM laps "
                                 "LEFT JOIN trajectories ON trajectories.lap_id = laps.id WHERE laps.id = ?",
                                 (int(lap_id),)).fetchone()
        if row is None:
            raise KeyError(f"no lap with id {lap_id} in {self.path}")
        return _lap_from_row(row)

    def trajectory(self, lap_id: int) -> dict[str, np.ndarray] | None:
        """The lap's trajectory as named float32 arrays, or None when it was stored without one
        (KeyError when there is no such lap)."""
        row = self._conn.execute("SELECT data FROM trajectories WHERE lap_id = ?", (int(lap_id),)).fetchone()
        if row is None:
            self.lap(lap_id)  # raises KeyError for a lap that does not exist
            return None
        return unpack_trajectory(bytes(row["data"]))

    def leaderboards(self, **filters: Any) -> list[Leaderboard]:
        """One leaderboard per course (scenario, track, car, tyre) among the laps matching the filters
        (those of `query`), courses sorted by scenario, then track, car and tyre."""
        courses: dict[tuple, list[Lap]] = {}
        for lap in self.query(**filters):
            courses.setdefault((lap.scenario, lap.track, lap.car, lap.tyre), []).append(lap)
        order = sorted(courses, key=lambda k: tuple("" if v is None else v for v in k))
        return [Leaderboard(*key, entries=_rank_drivers(courses[key])) for key in order]

    def leaderboard(self, scenario: str | None, **filters: Any) -> list[LeaderboardEntry]:
        """The scenario's leaderboard: each driver's best valid lap, fastest first (drivers without a
        valid lap last, unranked). Filters: those of `query`. Laps of another track, car or tyre
        under the same scenario name are ranked on their own and their entries follow."""
        return [e for board in self.leaderboards(scenario=scenario, **filters) for e in board.entries]

    def export_csv(self, path: str | os.PathLike, **filters: Any) -> int:
        """Write the laps matching the filters (those of `query`) to a CSV file, one lap a row, sector
        times in columns sector_1_s, sector_2_s, ...; returns the number of laps written."""
        laps = self.query(**filters)
        sectors = max((len(lap.sector_times_s) for lap in laps), default=0)
        base = [f.name for f in dataclasses.fields(Lap) if f.name not in ("sector_times_s", "meta")]
        header = base + [f"sector_{i + 1}_s" for i in range(sectors)] + ["meta"]
        with open(path, "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(header)
            for lap in laps:
                d = lap.to_dict()
                cells = [_csv_cell(d[c]) for c in base]
                cells += [lap.sector_times_s[i] if i < len(lap.sector_times_s) else "" for i in range(sectors)]
                writer.writerow(cells + [json.dumps(lap.meta, sort_keys=True)])
        return len(laps)


# ---------------------------------------------------------------------------------------------
# helpers of the store

def _record_row(record: LapRecord, defaults: Mapping[str, Any]) -> dict[str, Any]:
    """The laps-table values of a record, with the defaults filled in."""
    recorded_at = record.recorded_at
    row = {c: getattr(record, c, None) for c in _LAP_COLUMNS}
    row["recorded_at"] = normalize_timestamp(recorded_at) if recorded_at is not None else defaults["recorded_at"]
    for key in ("code_version", "git_commit", "cpu_model"):
        if row[key] is None:
            row[key] = defaults[key]
    row["lap_time_s"] = float(record.lap_time_s)
    row["valid"] = int(bool(record.valid))
    row["sector_times_s"] = json.dumps([float(t) for t in record.sector_times_s])
    row["off_course_s"] = None if record.off_course_s is None else float(record.off_course_s)
    row["wall_s"] = None if record.wall_s is None else float(record.wall_s)
    row["lap_number"] = None if record.lap_number is None else int(record.lap_number)
    row["meta"] = json.dumps(dict(record.meta), sort_keys=True, default=str)
    return row


def _lap_from_row(row: sqlite3.Row) -> Lap:
    d = dict(row)
    return Lap(id=int(d["id"]), driver_kind=d["driver_kind"], driver_name=d["driver_name"],
               checkpoint_path=d["checkpoint_path"], checkpoint_sha256=d["checkpoint_sha256"],
               scenario=d["scenario"], track=d["track"], car=d["car"], tyre=d["tyre"], condition=d["condition"],
               lap_number=d["lap_number"], lap_time_s=float(d["lap_time_s"]), valid=bool(d["valid"]),
               sector_times_s=[float(t) for t in json.loads(d["sector_times_s"] or "[]")],
               off_course_s=d["off_course_s"], wall_s=d["wall_s"], recorded_at=d["recorded_at"],
               run_id=d["run_id"], code_version=d["code_version"], git_commit=d["git_commit"],
               cpu_model=d["cpu_model"], meta=json.loads(d["meta"] or "{}"), has_trajectory=bool(d["has_trajectory"]))


def _where_clause(*, scenario: str | None = None, driver_kind: str | None = None, driver_name: str | None = None,
                  track: str | None = None, car: str | None = None, tyre: str | None = None,
                  valid: bool | None = None, since: Any = None, until: Any = None,
                  run_id: str | None = None) -> tuple[str, list[Any]]:
    """'WHERE ...' and its parameters for the filters given ('' without any)."""
    if driver_kind is not None and driver_kind not in DRIVER_KINDS:
        raise ValueError(f"driver kind must be one of {', '.join(DRIVER_KINDS)}, got {driver_kind!r}")
    terms: list[str] = []
    params: list[Any] = []
    for column, value in (("scenario", scenario), ("driver_kind", driver_kind), ("driver_name", driver_name),
                          ("track", track), ("car", car), ("tyre", tyre), ("run_id", run_id)):
        if value is not None:
            terms.append(f"laps.{column} = ?")
            params.append(value)
    if valid is not None:
        terms.append("laps.valid = ?")
        params.append(int(bool(valid)))
    if since is not None:
        terms.append("laps.recorded_at >= ?")
        params.append(normalize_timestamp(since))
    if until is not None:
        terms.append("laps.recorded_at <= ?")
        params.append(normalize_timestamp(until, end_of_day=True))
    return ("WHERE " + " AND ".join(terms)) if terms else "", params


def _rank_drivers(laps: list[Lap]) -> list[LeaderboardEntry]:
    """Entries of one course: per driver (kind, name, checkpoint hash) the best valid lap; the
    fastest first, an equal time ranked by who set it first; drivers without a valid lap last."""
    by_driver: dict[tuple, list[Lap]] = {}
    for lap in laps:
        by_driver.setdefault((lap.driver_kind, lap.driver_name, lap.checkpoint_sha256), []).append(lap)
    summaries = []
    for (kind, name, sha), own in by_driver.items():
        valid = [lap for lap in own if lap.valid]
        best = min(valid, key=lambda lap: (lap.lap_time_s, lap.recorded_at, lap.id)) if valid else None
        summaries.append((kind, name, sha, best, len(own), len(valid), max(lap.recorded_at for lap in own)))
    ranked = sorted((s for s in summaries if s[3] is not None),
                    key=lambda s: (s[3].lap_time_s, s[3].recorded_at, s[3].id))
    unranked = sorted((s for s in summaries if s[3] is None), key=lambda s: (s[0], s[1]))
    leader = ranked[0][3].lap_time_s if ranked else None
    entries = [LeaderboardEntry(rank=i, driver_kind=kind, driver_name=name, checkpoint_sha256=sha,
                                best_lap_s=best.lap_time_s, gap_s=round(best.lap_time_s - leader, 6), best_lap_id=best.id,
                                laps=n, valid_laps=nv, date=best.recorded_at)
               for i, (kind, name, sha, best, n, nv, _) in enumerate(ranked, 1)]
    entries += [LeaderboardEntry(rank=None, driver_kind=kind, driver_name=name, checkpoint_sha256=sha,
                                 best_lap_s=None, gap_s=None, best_lap_id=None, laps=n, valid_laps=nv, date=latest)
                for kind, name, sha, _, n, nv, latest in unranked]
    return entries


def _csv_cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, bool):
        return int(value)
    return value
