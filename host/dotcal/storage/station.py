"""The station log as the commands use it: every calibration, flash and
verification of a line station, kept by `dotcal.storage` in a SQLite file
(the default, $XDG_DATA_HOME/dotcal/station.db, i.e.
~/.local/share/dotcal/station.db) or in the plant's PostgreSQL database
(`--db postgresql://...`). Every command takes `--db` to choose another.

This module keeps the calls the commands have always made; the tables, the
engines, migrations (a file of an older schema is migrated in place when it
is opened), the spool and the history engines live in `dotcal.storage`.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from dotcal.calibration.accept import Verdict
from dotcal.storage import (
    KINDS,
    RECORD_FIELDS,
    SQLStore,
    StorageError,
    default_db_path,
    judge_and_log,
    new_run_uuid,
    open_store,
    utc_now,
)
from dotcal.storage.sqlite_engine import MIGRATIONS as _MIGRATIONS
from dotcal.storage.sqlite_engine import SCHEMA_VERSION
from dotcal.storage.sqlite_engine import migrate as _migrate
from dotcal.storage.sqlite_engine import statements as _statements

__all__ = [
    "KINDS",
    "RECORD_FIELDS",
    "SCHEMA_VERSION",
    "StationDB",
    "StationError",
    "_MIGRATIONS",
    "_migrate",
    "_statements",
    "default_db_path",
    "log_calibration",
    "log_flash",
    "log_verification",
    "new_run_uuid",
    "open_db",
    "station_db",
    "utc_now",
]

#: The station database cannot be opened or holds something unexpected.
StationError = StorageError

#: A station log of either engine (`dotcal.storage.base.SQLStore`).
StationDB = SQLStore


def open_db(path: str | Path | None = None) -> SQLStore:
    """Opens (creating if needed) the station log at path (a file, sqlite:/// or
    postgresql:// URL), or at DOTCAL_DB, or at the default file; an older schema is
    migrated in place."""
    return open_store(path)


@contextmanager
def station_db(path: str | Path | None = None) -> Iterator[SQLStore]:
    db = open_db(path)
    try:
        yield db
    finally:
        db.close()


def log_calibration(
    result: dict[str, Any],
    *,
    serial: str,
    station: str,
    accept: str | None = None,
    db_path: str | Path | None = None,
    **kw: Any,
) -> tuple[int, Verdict, str]:
    """Judges a result by the given thresholds (else the station's defaults) and logs it.

    Returns (record id, verdict, the thresholds used). This is what `calibrate`
    calls after a solve; the verdict decides whether the calibration is flashed.
    Keywords as SQLStore.add_calibration (firmware, source, operator, ...); give the
    run's `run_uuid` (new_run_uuid()) to log the flash against it later.
    """
    with station_db(db_path) as db:
        return judge_and_log(db, result, serial=serial, station=station, accept=accept, **kw)


def log_flash(
    record: bytes,
    *,
    station: str,
    calibration_uuid: str | None,
    db_path: str | Path | None = None,
    **kw: Any,
) -> int:
    """Logs the exact record a calibration run wrote into its camera once it read back
    identical (`flash.flash_and_verify`); returns the flash's id. Keywords as
    SQLStore.add_flash (firmware, operator, source, ...)."""
    with station_db(db_path) as db:
        return db.add_flash(
            record, station=station, action="calibrate", calibration_uuid=calibration_uuid, **kw
        )


def log_verification(
    result: dict[str, Any],
    *,
    station: str,
    thresholds: str,
    verdict: Verdict,
    db_path: str | Path | None = None,
    **kw: Any,
) -> int:
    """Logs one judged `dotcal verify` run; returns the record id. Keywords as
    SQLStore.add_verification (source, operator, ...)."""
    with station_db(db_path) as db:
        return db.add_verification(result, station=station, verdict=verdict, thresholds=thresholds, **kw)
