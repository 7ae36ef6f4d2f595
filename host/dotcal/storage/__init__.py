"""The station log behind one interface, on SQLite (one station, the default) or
PostgreSQL (the plant's one log of every line, station and camera).

`open_store(location)` takes a file path, `sqlite:///FILE` or
`postgresql://...` (`url.py`); without one, DOTCAL_DB, else the default file
$XDG_DATA_HOME/dotcal/station.db. Both engines hold the same tables
(`sqlite_engine.py`, `pg_engine.py`), migrate themselves when opened and
answer the same calls (`store.Store`, in SQL once for both in `base.SQLStore`):

- a calibration: the station log row, its whole result as JSON, the thresholds
  and verdict, the station and operator (`add_calibration`);
- a flash: the exact record bytes written into a camera and read back, with
  their sequence and CRC, and the calibration they carry (`add_flash`);
- a verification (`add_verification`), a station's thresholds (`set_station_thresholds`);
- history: `records` (filters: serial, station, kind, time range, verdict),
  `recent(station, n)` (a station's last runs and flashes, one query),
  `flashes(serial)` (what a camera carried, when, from whom), `last_accepted`.

A store is opened once and used until closed, from any thread: one SQLite
connection taken in turn, or a pool of PostgreSQL connections. `station.py`
holds the station log as the commands and the browser station use it
(`StationLog`: judge, log a flash or a verification, the station's thresholds
and recent history).

Nothing is ever updated or deleted: every table refuses it (triggers), and
every row carries the key its station gave the run, so a run stored twice
is stored once. A PostgreSQL store that cannot be reached carries on into a
local spool (`spool.py`); `sync` pushes it. `export.py` writes history as
CSV or JSON; `restore.py` puts a camera's last accepted calibration back.
"""

from __future__ import annotations

import os
from pathlib import Path

from dotcal.storage.base import SQLStore
from dotcal.storage.common import (
    ALL_KINDS,
    KINDS,
    RECORD_FIELDS,
    StorageError,
    UnreachableError,
    default_db_path,
    new_run_uuid,
    utc_now,
)
from dotcal.storage.spool import Notify, PlantStore, SyncResult, spool_path
from dotcal.storage.spool import sync as _sync
from dotcal.storage.sqlite_engine import SCHEMA_VERSION, SQLiteStore, open_sqlite
from dotcal.storage.store import Store, judge_and_log
from dotcal.storage.url import DatabaseURL, is_postgres, parse_postgres, sqlite_path

__all__ = [
    "ALL_KINDS",
    "KINDS",
    "RECORD_FIELDS",
    "SCHEMA_VERSION",
    "DatabaseURL",
    "PlantStore",
    "SQLStore",
    "SQLiteStore",
    "StorageError",
    "Store",
    "UnreachableError",
    "SyncResult",
    "default_db_path",
    "describe",
    "judge_and_log",
    "new_run_uuid",
    "open_store",
    "redacted",
    "resolve_location",
    "sync",
    "utc_now",
]

#: The environment variable that names the station log when --db does not.
ENV_DB = "DOTCAL_DB"


def resolve_location(location: str | Path | None = None) -> str | Path:
    """--db's value, else DOTCAL_DB, else the default file."""
    if location is not None and str(location):
        return location
    return os.environ.get(ENV_DB) or default_db_path()


def redacted(location: str | Path | None = None) -> str:
    """Where the log is, for a message: the path, or the URL without its password."""
    where = resolve_location(location)
    return parse_postgres(str(where)).redacted if is_postgres(str(where)) else str(where)


def describe(store: Store) -> str:
    return f"{store.engine} {store.path}"


def open_store(
    location: str | Path | None = None,
    *,
    spool: Path | None = None,
    notify: Notify | None = None,
    connections: int = 1,
) -> Store:
    """Opens the station log at `location` (see resolve_location), migrating it if needed.

    A postgresql:// log is a pool of up to `connections` (for as many threads calling at
    once); one that cannot be reached opens all the same, into its spool (`notify`,
    default a line on stderr, says so once per run). A file that cannot be opened is a
    StorageError naming it."""
    where = resolve_location(location)
    text = str(where)
    if is_postgres(text):
        return PlantStore.open(parse_postgres(text), spool, notify, connections)
    return open_sqlite(sqlite_path(text) if isinstance(where, str) else where)


def sync(
    location: str | Path | None = None, *, spool: Path | None = None, notify: Notify | None = None
) -> SyncResult:
    """`dotcal sync`: pushes this station's spool into the plant database now.
    UnreachableError (one line, no password) while it still cannot be reached."""
    text = str(resolve_location(location))
    if not is_postgres(text):
        raise StorageError(f"{text}: sync pushes a spool into a postgresql:// database; this is a file")
    return _sync(parse_postgres(text), spool, notify)


def spool_of(location: str) -> Path:
    """The spool file a station uses for this postgresql:// location."""
    return spool_path(parse_postgres(location))
