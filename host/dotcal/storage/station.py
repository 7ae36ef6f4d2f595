"""The station log as the commands and the browser station use it: every
calibration, flash and verification of a line station, kept by `dotcal.storage`
in a SQLite file (the default, $XDG_DATA_HOME/dotcal/station.db, i.e.
~/.local/share/dotcal/station.db) or in the plant's PostgreSQL database
(`--db postgresql://...`). Every command takes `--db` to choose another.

`StationLog` is one station's log for one run of a command, or for a whole
`dotcal ui`: it opens its store once (when first used, or by `open()` at a
start) and holds it until closed, so a station's server logs and answers
through one SQLite connection or one pool of PostgreSQL connections. A
judged result carries its verdict (`verdict_of`); its report goes in a folder
named after the camera (`report_folder_name`).

The tables, the engines, migrations (a file of an older schema is migrated in
place when it is opened), the spool and the history engines live in
`dotcal.storage`.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Self

from dotcal.calibration.accept import Verdict
from dotcal.storage import (
    KINDS,
    RECORD_FIELDS,
    SCHEMA_VERSION,
    StorageError,
    Store,
    default_db_path,
    judge_and_log,
    new_run_uuid,
    open_store,
    utc_now,
)

__all__ = [
    "KINDS",
    "RECORD_FIELDS",
    "SCHEMA_VERSION",
    "StationError",
    "StationLog",
    "default_db_path",
    "new_run_uuid",
    "open_db",
    "report_folder_name",
    "station_db",
    "utc_now",
    "verdict_of",
]

#: The station database cannot be opened or holds something unexpected.
StationError = StorageError


def open_db(path: str | Path | None = None, *, connections: int = 1) -> Store:
    """Opens (creating if needed) the station log at path (a file, sqlite:/// or
    postgresql:// URL), or at DOTCAL_DB, or at the default file; an older schema is
    migrated in place."""
    return open_store(path, connections=connections)


@contextmanager
def station_db(path: str | Path | None = None) -> Iterator[Store]:
    db = open_db(path)
    try:
        yield db
    finally:
        db.close()


class StationLog:
    """How one station logs its cameras: each calibration when it is judged (its verdict
    in the result's "acceptance" entry, its run key in "station_log"), each record flashed
    once it read back identical (filed under that run key), each verification; and what
    the station shows: its thresholds and its recent history. Any thread may call it."""

    def __init__(
        self,
        station: str,
        accept: str | None,
        db: str | Path | None,
        operator: str | None = None,
        *,
        connections: int = 1,
    ) -> None:
        self.station, self.accept, self.db, self.operator = station, accept, db, operator
        self.connections = connections
        self._store: Store | None = None
        self._closed = False
        self._opening = threading.Lock()

    @property
    def store(self) -> Store:
        """The open store (opened now if it was not). After close() it raises StationError:
        a thread still logging then would open a store (a server pool) that nobody closes."""
        with self._opening:
            if self._closed:
                raise StationError(f"the station log of {self.station} is closed: nothing more is logged")
            if self._store is None:
                self._store = open_db(self.db, connections=self.connections)
            return self._store

    def open(self) -> Self:
        """Opens the store now (migrating it once) and pushes what it kept for the plant
        server while it was away; StorageError names what is wrong."""
        self.store.push_pending()
        return self

    def close(self) -> None:
        with self._opening:
            self._closed = True
            if self._store is not None:
                self._store.close()
                self._store = None

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- logging ----------------------------------------------------------------------------------

    def judge(self, result: dict[str, Any], camera_serial: str, firmware: str | None) -> Verdict:
        key = new_run_uuid()
        record, verdict, thresholds = judge_and_log(
            self.store,
            result,
            serial=camera_serial,
            station=self.station,
            accept=self.accept,
            firmware=firmware,
            operator=self.operator,
            run_uuid=key,
        )
        result["acceptance"] = {
            "passed": verdict.passed,
            "thresholds": thresholds,
            "failures": list(verdict.failures),
        }
        result["station_log"] = {"station": self.station, "record": record, "run_uuid": key}
        return verdict

    def flashed(self, result: dict[str, Any], record: bytes) -> None:
        flash = result["flash"]
        try:
            flash_id = self.store.add_flash(
                record,
                station=self.station,
                action="calibrate",
                calibration_uuid=(result.get("station_log") or {}).get("run_uuid"),
                firmware=result.get("firmware"),
                operator=self.operator,
            )
        except StorageError as exc:
            raise StorageError(
                f"camera {result.get('camera_serial')} was flashed (sequence {flash['sequence']}, "
                f"CRC {flash['crc']}, read back identical) but the flash could not be logged: {exc}"
            ) from exc
        flash["station_log"] = {"station": self.station, "record": flash_id}

    def verified(self, result: dict[str, Any], thresholds: str, verdict: Verdict) -> int:
        """Logs one judged verify run; returns its record id."""
        return self.store.add_verification(
            result, station=self.station, verdict=verdict, thresholds=thresholds, operator=self.operator
        )

    # -- what the station shows ---------------------------------------------------------------------

    def thresholds(self) -> str | None:
        """The station's thresholds in force (None when it has none)."""
        return self.store.station_thresholds(self.station)

    def thresholds_to_judge_by(self) -> str:
        """The station's stored thresholds as a run is judged by them now ("" for none; a
        plant store keeps them for the days its server is away)."""
        return self.store.resolve_thresholds(self.station, None)

    def set_thresholds(self, text: str) -> str:
        """Sets the station's thresholds; returns their canonical text."""
        return self.store.set_station_thresholds(self.station, text, operator=self.operator)

    def history(self, limit: int) -> list[dict[str, Any]]:
        """The station's last `limit` runs and flashes, newest first (Store.recent)."""
        return self.store.recent(self.station, limit)


def verdict_of(result: dict[str, Any]) -> Verdict | None:
    """The Verdict a judged result carries, for its report."""
    acc = result.get("acceptance")
    return None if acc is None else Verdict(passed=acc["passed"], failures=list(acc["failures"]))


def report_folder_name(serial: str) -> str:
    """A camera serial as a folder name: anything but letters, digits and -_. becomes _."""
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in serial)
