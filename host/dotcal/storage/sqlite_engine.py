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
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from dotcal.storage.base import SQLStore
from dotcal.storage.common import StorageError, utc_now
from dotcal.storage.schema import (
    CALIBRATIONS,
    FLASHES,
    SCHEMA_VERSION,
    STATION_SETTINGS,
    VERIFICATIONS,
    Table,
    create_indexes,
    create_table,
)


def _script(*statements: str) -> str:
    return "".join(f"{sql};\n" for sql in statements)


def _table(table: Table, version: int) -> str:
    """A table with its indexes, as schema `version` created it."""
    return _script(create_table(table, "sqlite", version), *create_indexes(table, version))


#: Schema 1: calibrations and station thresholds.
SCHEMA_1 = _table(CALIBRATIONS, 1) + _script(
    "CREATE TABLE IF NOT EXISTS stations (\n    station TEXT PRIMARY KEY,\n"
    "    thresholds TEXT NOT NULL,\n    updated_utc TEXT NOT NULL\n)"
)

#: 1 -> 2: `dotcal verify` runs are logged.
STEP_2 = _table(VERIFICATIONS, 2)

#: A random (version 4) UUID in SQLite's own SQL, evaluated per row.
_UUID = (
    "lower(hex(randomblob(4)) || '-' || hex(randomblob(2)) || '-4' || substr(hex(randomblob(2)), 2)"
    " || '-' || substr('89ab', 1 + (abs(random()) % 4), 1) || substr(hex(randomblob(2)), 2) || '-'"
    " || hex(randomblob(6)))"
)

_APPEND_ONLY_TABLES = ("calibrations", "verifications", "flashes", "station_settings", "journal", "pushed")


def _append_only(table: str) -> str:
    return "".join(
        f"CREATE TRIGGER {table}_no_{verb.lower()} BEFORE {verb} ON {table}"
        f" BEGIN SELECT RAISE(ABORT, 'dotcal: {table} is append-only ({verb} refused)'); END;\n"
        for verb in ("UPDATE", "DELETE")
    )


def _rebuilt(table: Table) -> str:
    """A table of schema 2 rebuilt as schema 3 has it: the old rows with their ids and
    values, each given a run key; nothing is rewritten in place."""
    old = ", ".join(table.names(2)[1:])  # without the id
    new = f"{table.name}_v3"
    return _script(
        create_table(table, "sqlite", 3, name=new),
        f"INSERT INTO {new} (id, {old}, run_uuid)\n"
        f"    SELECT id, {old}, {_UUID} FROM {table.name} ORDER BY id",
        f"DROP TABLE {table.name}",
        f"ALTER TABLE {new} RENAME TO {table.name}",
        *create_indexes(table, 3),
    )


#: 2 -> 3: the storage package (see the module's text).
STEP_3 = (
    (_rebuilt(CALIBRATIONS) + _rebuilt(VERIFICATIONS) + _table(FLASHES, 3) + _table(STATION_SETTINGS, 3))
    + f"""INSERT INTO station_settings (run_uuid, station, thresholds, time_utc)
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
{"".join(_append_only(t) for t in _APPEND_ONLY_TABLES)}"""
)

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
    """A station log in one SQLite file. `connection` is the sqlite3 connection: one for
    the store's life, used by one thread at a time (a transaction holds it throughout)."""

    engine = "sqlite"
    journals = True

    def __init__(self, path: Path, connection: sqlite3.Connection) -> None:
        self.path = path
        self.connection = connection
        self._lock = threading.RLock()

    def _sql(self, text: str) -> str:
        return text

    @contextmanager
    def _transaction(self) -> Iterator[None]:
        with self._lock, self.connection:
            yield

    def _rows(self, sql: str, args: Sequence[Any] = ()) -> list[dict[str, Any]]:
        try:
            with self._lock:
                return [dict(r) for r in self.connection.execute(sql, tuple(args)).fetchall()]
        except sqlite3.Error as exc:
            raise StorageError(f"{self.path}: {exc}") from exc

    def close(self) -> None:
        with self._lock:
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
        # Several cameras may finish at once (one process per port): wait for the lock. The
        # connection serves the store's threads in turn (SQLiteStore holds its lock).
        connection = sqlite3.connect(db_path, timeout=BUSY_TIMEOUT_S, check_same_thread=False)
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
