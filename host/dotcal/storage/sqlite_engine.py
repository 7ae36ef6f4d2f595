"""The station log in one SQLite file: a station's own log (the default), or the
spool a station writes into while the plant database cannot be reached.

`PRAGMA user_version` holds the schema version. A file written by an older
dotcal is migrated in place when it is opened, each step in its own write
transaction (BEGIN IMMEDIATE, so two stations opening one file at once take
turns) with the stamp of the version it reaches:

1. `calibrations` and `stations` (the thresholds of each station);
2. `verifications` (`dotcal verify` runs);
3. the storage package: every row gets the key its station gave the run
   (`run_uuid`; older rows get one here), the operator and the whole result
   as JSON; `flashes` holds each record written into a camera (its exact
   bytes, sequence and CRC); thresholds become an append-only history
   (`station_settings`, `stations` copied into it); `journal` lists every
   row in the order it was appended and `pushed` where it went, so the
   file can be pushed into a plant database; triggers refuse UPDATE and
   DELETE on every table.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from dotcal.storage.base import SQLStore
from dotcal.storage.common import StorageError, utc_now

SCHEMA_VERSION = 3

#: Schema 1: calibrations and station thresholds.
SCHEMA_1 = """
CREATE TABLE IF NOT EXISTS calibrations (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    serial TEXT NOT NULL,
    time_utc TEXT NOT NULL,
    station TEXT NOT NULL,
    model TEXT NOT NULL,
    width INTEGER NOT NULL,
    height INTEGER NOT NULL,
    fx REAL NOT NULL, fy REAL NOT NULL, cx REAL NOT NULL, cy REAL NOT NULL, skew REAL NOT NULL,
    dist TEXT NOT NULL,
    std TEXT NOT NULL,
    rms_px REAL,
    rms_raw_px REAL,
    physical_error_mean_mm REAL,
    views INTEGER,
    passed INTEGER NOT NULL,
    failures TEXT NOT NULL,
    firmware TEXT,
    thresholds TEXT NOT NULL,
    source TEXT
);
CREATE INDEX IF NOT EXISTS calibrations_serial ON calibrations (serial, time_utc);
CREATE TABLE IF NOT EXISTS stations (
    station TEXT PRIMARY KEY,
    thresholds TEXT NOT NULL,
    updated_utc TEXT NOT NULL
);
"""

#: 1 -> 2: `dotcal verify` runs are logged.
STEP_2 = """
CREATE TABLE IF NOT EXISTS verifications (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    serial TEXT NOT NULL,
    time_utc TEXT NOT NULL,
    station TEXT NOT NULL,
    target TEXT NOT NULL,
    calib_sequence INTEGER NOT NULL,
    calib_crc TEXT NOT NULL,
    model TEXT,
    width INTEGER NOT NULL,
    height INTEGER NOT NULL,
    fx REAL NOT NULL, fy REAL NOT NULL, cx REAL NOT NULL, cy REAL NOT NULL, skew REAL NOT NULL,
    dist TEXT NOT NULL,
    views INTEGER NOT NULL,
    verify_rms_px REAL NOT NULL,
    verify_max_px REAL NOT NULL,
    verify_mean_mm REAL NOT NULL,
    verify_max_mm REAL NOT NULL,
    passed INTEGER NOT NULL,
    failures TEXT NOT NULL,
    firmware TEXT,
    thresholds TEXT NOT NULL,
    source TEXT
);
CREATE INDEX IF NOT EXISTS verifications_serial ON verifications (serial, time_utc);
"""

#: A random (version 4) UUID in SQLite's own SQL, evaluated per row.
_UUID = (
    "lower(hex(randomblob(4)) || '-' || hex(randomblob(2)) || '-4' || substr(hex(randomblob(2)), 2)"
    " || '-' || substr('89ab', 1 + (abs(random()) % 4), 1) || substr(hex(randomblob(2)), 2) || '-'"
    " || hex(randomblob(6)))"
)

_CAL_OLD = (
    "serial, time_utc, station, model, width, height, fx, fy, cx, cy, skew, dist, std, rms_px,"
    " rms_raw_px, physical_error_mean_mm, views, passed, failures, firmware, thresholds, source"
)
_VER_OLD = (
    "serial, time_utc, station, target, calib_sequence, calib_crc, model, width, height, fx, fy, cx,"
    " cy, skew, dist, views, verify_rms_px, verify_max_px, verify_mean_mm, verify_max_mm, passed,"
    " failures, firmware, thresholds, source"
)
_APPEND_ONLY_TABLES = ("calibrations", "verifications", "flashes", "station_settings", "journal", "pushed")


def _append_only(table: str) -> str:
    return "".join(
        f"CREATE TRIGGER {table}_no_{verb.lower()} BEFORE {verb} ON {table}"
        f" BEGIN SELECT RAISE(ABORT, 'dotcal: {table} is append-only ({verb} refused)'); END;\n"
        for verb in ("UPDATE", "DELETE")
    )


#: 2 -> 3: the storage package (see the module's text). The old tables are rebuilt
#: with their ids and values, plus the new columns; nothing is rewritten in place.
STEP_3 = f"""
CREATE TABLE calibrations_v3 (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    serial TEXT NOT NULL,
    time_utc TEXT NOT NULL,
    station TEXT NOT NULL,
    model TEXT NOT NULL,
    width INTEGER NOT NULL,
    height INTEGER NOT NULL,
    fx REAL NOT NULL, fy REAL NOT NULL, cx REAL NOT NULL, cy REAL NOT NULL, skew REAL NOT NULL,
    dist TEXT NOT NULL,
    std TEXT NOT NULL,
    rms_px REAL,
    rms_raw_px REAL,
    physical_error_mean_mm REAL,
    views INTEGER,
    passed INTEGER NOT NULL CHECK (passed IN (0, 1)),
    failures TEXT NOT NULL,
    firmware TEXT,
    thresholds TEXT NOT NULL,
    source TEXT,
    run_uuid TEXT NOT NULL UNIQUE,
    operator TEXT,
    result_json TEXT
);
INSERT INTO calibrations_v3 (id, {_CAL_OLD}, run_uuid)
    SELECT id, {_CAL_OLD}, {_UUID} FROM calibrations ORDER BY id;
DROP TABLE calibrations;
ALTER TABLE calibrations_v3 RENAME TO calibrations;
CREATE INDEX calibrations_serial ON calibrations (serial, time_utc);
CREATE INDEX calibrations_station ON calibrations (station, time_utc);
CREATE TABLE verifications_v3 (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    serial TEXT NOT NULL,
    time_utc TEXT NOT NULL,
    station TEXT NOT NULL,
    target TEXT NOT NULL,
    calib_sequence INTEGER NOT NULL,
    calib_crc TEXT NOT NULL,
    model TEXT,
    width INTEGER NOT NULL,
    height INTEGER NOT NULL,
    fx REAL NOT NULL, fy REAL NOT NULL, cx REAL NOT NULL, cy REAL NOT NULL, skew REAL NOT NULL,
    dist TEXT NOT NULL,
    views INTEGER NOT NULL,
    verify_rms_px REAL NOT NULL,
    verify_max_px REAL NOT NULL,
    verify_mean_mm REAL NOT NULL,
    verify_max_mm REAL NOT NULL,
    passed INTEGER NOT NULL CHECK (passed IN (0, 1)),
    failures TEXT NOT NULL,
    firmware TEXT,
    thresholds TEXT NOT NULL,
    source TEXT,
    run_uuid TEXT NOT NULL UNIQUE,
    operator TEXT,
    result_json TEXT
);
INSERT INTO verifications_v3 (id, {_VER_OLD}, run_uuid)
    SELECT id, {_VER_OLD}, {_UUID} FROM verifications ORDER BY id;
DROP TABLE verifications;
ALTER TABLE verifications_v3 RENAME TO verifications;
CREATE INDEX verifications_serial ON verifications (serial, time_utc);
CREATE INDEX verifications_station ON verifications (station, time_utc);
CREATE TABLE flashes (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    run_uuid TEXT NOT NULL UNIQUE,
    serial TEXT NOT NULL,
    time_utc TEXT NOT NULL,
    station TEXT NOT NULL,
    operator TEXT,
    action TEXT NOT NULL CHECK (action IN ('calibrate', 'restore')),
    calibration_uuid TEXT,
    restored_from TEXT,
    sequence INTEGER NOT NULL,
    crc TEXT NOT NULL,
    record BLOB NOT NULL,
    firmware TEXT,
    source TEXT
);
CREATE INDEX flashes_serial ON flashes (serial, time_utc);
CREATE INDEX flashes_calibration ON flashes (calibration_uuid);
CREATE TABLE station_settings (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    run_uuid TEXT NOT NULL UNIQUE,
    station TEXT NOT NULL,
    thresholds TEXT NOT NULL,
    time_utc TEXT NOT NULL,
    operator TEXT
);
CREATE INDEX station_settings_station ON station_settings (station, time_utc);
INSERT INTO station_settings (run_uuid, station, thresholds, time_utc)
    SELECT {_UUID}, station, thresholds, updated_utc FROM stations ORDER BY updated_utc, station;
DROP TABLE stations;
CREATE TABLE journal (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    kind TEXT NOT NULL,
    run_uuid TEXT NOT NULL UNIQUE
);
INSERT INTO journal (kind, run_uuid) SELECT kind, run_uuid FROM (
    SELECT 'thresholds' AS kind, run_uuid, time_utc, 0 AS rank, id FROM station_settings
    UNION ALL SELECT 'calibrate', run_uuid, time_utc, 1, id FROM calibrations
    UNION ALL SELECT 'verify', run_uuid, time_utc, 2, id FROM verifications
) ORDER BY time_utc, rank, id;
CREATE TABLE pushed (
    run_uuid TEXT NOT NULL,
    target TEXT NOT NULL,
    pushed_utc TEXT NOT NULL,
    PRIMARY KEY (run_uuid, target)
);
{"".join(_append_only(t) for t in _APPEND_ONLY_TABLES)}
"""

#: What takes a file from schema version N-1 to N (run in one transaction): SQL, or a
#: function of the connection.
MIGRATIONS: dict[int, str | Callable[[sqlite3.Connection], None]] = {2: STEP_2, 3: STEP_3}


def statements(script: str) -> list[str]:
    """The SQL statements of a script, one by one (sqlite3.complete_statement decides)."""
    out, buf = [], ""
    for line in script.splitlines(keepends=True):
        buf += line
        if sqlite3.complete_statement(buf):
            out.append(buf.strip())
            buf = ""
    if buf.strip():
        out.append(buf.strip())
    return out


def _run_step(connection: sqlite3.Connection, step: str | Callable[[sqlite3.Connection], None]) -> None:
    if callable(step):
        step(connection)
        return
    for statement in statements(step):
        connection.execute(statement)


def migrate(connection: sqlite3.Connection, version: int) -> None:
    """Brings the file from `version` (as read when it was opened) to SCHEMA_VERSION: a new
    file gets every step in one transaction, an older one the steps it lacks, each in its own
    write transaction together with the stamp of the version it reaches, so a file is never
    left half-migrated nor stamped past what it has. Inside that transaction the version is
    read again: a concurrent dotcal that migrated the file first (while this one waited for
    the lock) is seen, and its steps are not run twice."""
    targets = [SCHEMA_VERSION] if version == 0 else list(range(version + 1, SCHEMA_VERSION + 1))
    saved = connection.isolation_level
    connection.isolation_level = None  # the transactions below are explicit
    try:
        for target in targets:
            connection.execute("BEGIN IMMEDIATE")
            now = int(connection.execute("PRAGMA user_version").fetchone()[0])
            if now > SCHEMA_VERSION:
                raise StorageError(
                    f"migrated meanwhile by a newer dotcal (schema {now}, this one knows {SCHEMA_VERSION})"
                )
            if now < target:
                if now == 0:
                    _run_step(connection, SCHEMA_1)
                    for step in range(2, SCHEMA_VERSION + 1):
                        _run_step(connection, MIGRATIONS[step])
                    stamp = SCHEMA_VERSION
                else:
                    _run_step(connection, MIGRATIONS[now + 1])
                    stamp = now + 1
                connection.execute(f"PRAGMA user_version = {stamp}")
            connection.execute("COMMIT")
    except (sqlite3.Error, StorageError):
        try:
            if connection.in_transaction:
                connection.execute("ROLLBACK")  # the unfinished step leaves no trace
        finally:
            connection.close()
        raise
    connection.isolation_level = saved


class SQLiteStore(SQLStore):
    """A station log in one SQLite file. `connection` is the sqlite3 connection."""

    engine = "sqlite"
    journals = True

    def __init__(self, path: Path, connection: sqlite3.Connection) -> None:
        self.path = path
        self.connection = connection

    def _sql(self, text: str) -> str:
        return text

    @contextmanager
    def _transaction(self) -> Iterator[None]:
        with self.connection:
            yield

    def _rows(self, sql: str, args: Sequence[Any] = ()) -> list[dict[str, Any]]:
        try:
            return [dict(r) for r in self.connection.execute(sql, tuple(args)).fetchall()]
        except sqlite3.Error as exc:
            raise StorageError(f"{self.path}: {exc}") from exc

    def close(self) -> None:
        self.connection.close()

    # -- pushing into another store ---------------------------------------------------------------

    def pending(self, target: str, limit: int | None = None) -> list[tuple[str, str]]:
        """(kind, run_uuid) of the rows not yet pushed to `target`, in the order they were appended."""
        sql = (
            "SELECT j.kind, j.run_uuid FROM journal j WHERE NOT EXISTS (SELECT 1 FROM pushed p"
            " WHERE p.run_uuid = j.run_uuid AND p.target = ?) ORDER BY j.seq"
        )
        args: list[Any] = [target]
        if limit is not None:
            sql += " LIMIT ?"
            args.append(limit)
        return [(r["kind"], r["run_uuid"]) for r in self._rows(sql, args)]

    def mark_pushed(self, target: str, run_uuids: Sequence[str]) -> None:
        now = utc_now()
        with self._transaction():
            for key in run_uuids:
                self._rows(
                    "INSERT INTO pushed (run_uuid, target, pushed_utc) VALUES (?, ?, ?)"
                    " ON CONFLICT DO NOTHING RETURNING run_uuid",
                    (key, target, now),
                )


#: Seconds a writer waits for another station's transaction on the same file.
BUSY_TIMEOUT_S = 60.0


def open_sqlite(path: str | Path) -> SQLiteStore:
    """Opens (creating if needed) the station log at path; a file of an older schema is
    migrated in place."""
    db_path = Path(path)
    try:
        db_path.parent.mkdir(parents=True, exist_ok=True)
        # Several cameras may finish at once (one process per port): wait for the lock.
        connection = sqlite3.connect(db_path, timeout=BUSY_TIMEOUT_S)
        connection.row_factory = sqlite3.Row
        version = connection.execute("PRAGMA user_version").fetchone()[0]
        if version > SCHEMA_VERSION:
            connection.close()
            raise StorageError(
                f"{db_path}: written by a newer dotcal (schema {version}, this one knows {SCHEMA_VERSION});"
                " upgrade dotcal or choose another file with --db"
            )
        if version < SCHEMA_VERSION:
            try:
                migrate(connection, version)
            except StorageError as exc:
                raise StorageError(
                    f"{db_path}: {exc}; upgrade dotcal or choose another file with --db"
                ) from None
    except (OSError, sqlite3.Error) as exc:
        raise StorageError(f"{db_path}: cannot open the station database: {exc}") from exc
    return SQLiteStore(db_path, connection)
