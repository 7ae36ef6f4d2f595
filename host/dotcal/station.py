"""The station log: every calibration and every verification of a line
station, in one SQLite file.

Three tables:
- `calibrations`: one row per calibration (camera serial, UTC time, station id,
  the parameters with their standard deviations, RMS, PASS/FAIL with the
  failing terms, firmware version, and the thresholds that decided it);
- `verifications`: one row per `dotcal verify` run (camera serial, UTC time,
  station id, the sequence and CRC of the stored calibration it checked with
  that calibration's parameters, PASS/FAIL with the failing terms, the verify
  figures in px and mm, and the thresholds that decided it);
- `stations`: the default acceptance thresholds of each station, so that an
  operator does not retype them and every camera of a station is judged alike.

`PRAGMA user_version` holds the schema version. A file written by an older
dotcal is migrated in place when it is opened (schema 1 had no
`verifications`); its rows are kept as they are.

The default file is $XDG_DATA_HOME/dotcal/station.db, i.e.
~/.local/share/dotcal/station.db; every command takes `--db` to choose another.
"""

from __future__ import annotations

import json
import os
import sqlite3
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from dotcal.accept import Verdict, evaluate, format_accept, parse_accept

SCHEMA_VERSION = 2

_VERIFICATIONS = """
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

#: Schema 1: calibrations and station thresholds.
_SCHEMA_1 = """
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

#: The whole schema, for a new file.
_SCHEMA = _SCHEMA_1 + _VERIFICATIONS

#: What takes a file from schema version N-1 to N (run in one transaction).
_MIGRATIONS: dict[int, str] = {
    2: _VERIFICATIONS,  # 1 -> 2: `dotcal verify` runs are logged
}

#: What a record is: a calibration (`dotcal calibrate`) or a verification (`dotcal verify`).
KINDS = ("calibrate", "verify")

#: Columns of a record as `records` returns them, in this order (CSV header too).
RECORD_FIELDS = (
    "id",
    "serial",
    "time_utc",
    "station",
    "result",
    "model",
    "width",
    "height",
    "fx",
    "fy",
    "cx",
    "cy",
    "skew",
    "dist",
    "std",
    "rms_px",
    "rms_raw_px",
    "physical_error_mean_mm",
    "views",
    "failures",
    "firmware",
    "thresholds",
    "source",
    # since schema 2; for a calibrate record these are empty
    "kind",
    "target",
    "calib_sequence",
    "calib_crc",
    "verify_rms_px",
    "verify_max_px",
    "verify_mean_mm",
    "verify_max_mm",
)


def default_db_path() -> Path:
    base = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(base) / "dotcal" / "station.db"


def utc_now() -> str:
    """UTC time, ISO 8601, to the second: sortable as text."""
    return datetime.now(UTC).replace(microsecond=0).isoformat().replace("+00:00", "Z")


class StationError(RuntimeError):
    """The station database cannot be opened or holds something unexpected."""


@dataclass
class StationDB:
    path: Path
    connection: sqlite3.Connection

    def close(self) -> None:
        self.connection.close()

    # -- calibrations -------------------------------------------------------------------------------

    def add_calibration(
        self,
        result: dict[str, Any],
        *,
        serial: str,
        station: str,
        verdict: Verdict,
        thresholds: str = "",
        firmware: str | None = None,
        time_utc: str | None = None,
        source: str | None = None,
    ) -> int:
        """Stores one calibration (a validated result dict); returns the record id."""
        if not serial:
            raise StationError("a calibration record needs the camera serial")
        if not station:
            raise StationError("a calibration record needs the station id")
        cam = result["camera"]
        std = result.get("std", {})
        phys = result.get("physical_error_mm") or {}
        views = result.get("views")
        row = (
            serial,
            time_utc or utc_now(),
            station,
            cam["model"],
            int(cam["width"]),
            int(cam["height"]),
            float(cam["fx"]),
            float(cam["fy"]),
            float(cam["cx"]),
            float(cam["cy"]),
            float(cam.get("skew", 0.0)),
            json.dumps(list(cam["dist"])),
            json.dumps({k: std.get(k) for k in ("fx", "fy", "cx", "cy", "skew", "dist")}),
            result.get("rms_px"),
            result.get("rms_raw_px"),
            phys.get("mean"),
            None if views is None else sum(1 for v in views if v.get("used", True)),
            1 if verdict.passed else 0,
            json.dumps(verdict.failures),
            firmware if firmware is not None else result.get("firmware"),
            format_accept(parse_accept(thresholds)),
            source,
        )
        return self._insert(
            "calibrations",
            "serial, time_utc, station, model, width, height, fx, fy, cx, cy, skew, dist, std, rms_px,"
            " rms_raw_px, physical_error_mean_mm, views, passed, failures, firmware, thresholds, source",
            row,
        )

    def add_verification(
        self,
        result: dict[str, Any],
        *,
        station: str,
        verdict: Verdict,
        thresholds: str = "",
        time_utc: str | None = None,
        source: str | None = None,
    ) -> int:
        """Stores one `dotcal verify` run (its result dict); returns the record id."""
        serial = result.get("camera_serial") or ""
        if not serial:
            raise StationError("a verification record needs the camera serial")
        if not station:
            raise StationError("a verification record needs the station id")
        calib = result["calibration"]
        row = (
            serial,
            time_utc or utc_now(),
            station,
            result["target"],
            int(calib["sequence"]),
            str(calib["crc"]),
            calib.get("model"),
            int(calib["width"]),
            int(calib["height"]),
            float(calib["fx"]),
            float(calib["fy"]),
            float(calib["cx"]),
            float(calib["cy"]),
            float(calib.get("skew", 0.0)),
            json.dumps(list(calib["dist"])),
            len(result["views"]),
            float(result["verify_rms_px"]),
            float(result["verify_max_px"]),
            float(result["verify_mean_mm"]),
            float(result["verify_max_mm"]),
            1 if verdict.passed else 0,
            json.dumps(verdict.failures),
            result.get("firmware"),
            format_accept(parse_accept(thresholds)),
            source,
        )
        return self._insert(
            "verifications",
            "serial, time_utc, station, target, calib_sequence, calib_crc, model, width, height, fx, fy,"
            " cx, cy, skew, dist, views, verify_rms_px, verify_max_px, verify_mean_mm, verify_max_mm,"
            " passed, failures, firmware, thresholds, source",
            row,
        )

    def _insert(self, table: str, columns: str, row: tuple[Any, ...]) -> int:
        """One row into a log table (names from this module only); returns its id."""
        with self.connection:
            cur = self.connection.execute(
                f"INSERT INTO {table} ({columns}) VALUES (" + ",".join("?" * len(row)) + ")", row
            )
        return int(cur.lastrowid or 0)

    def records(
        self, serial: str | None = None, station: str | None = None, kind: str | None = None
    ) -> list[dict[str, Any]]:
        """Records, oldest first, optionally of one camera serial, one station and/or one kind
        ("calibrate" or "verify"; both when None). Every record has every RECORD_FIELDS key;
        those its kind does not have are None."""
        if kind is not None and kind not in KINDS:
            raise StationError(f"unknown record kind {kind!r}; choose from {', '.join(KINDS)}")
        where, args = [], []
        if serial is not None:
            where.append("serial = ?")
            args.append(serial)
        if station is not None:
            where.append("station = ?")
            args.append(station)
        clause = (" WHERE " + " AND ".join(where)) if where else ""
        out: list[tuple[tuple[str, int, int], dict[str, Any]]] = []
        for rank, (name, table) in enumerate((("calibrate", "calibrations"), ("verify", "verifications"))):
            if kind is not None and kind != name:
                continue
            for row in self.connection.execute(f"SELECT * FROM {table}{clause}", args):
                rec = {k: None for k in RECORD_FIELDS} | dict(row)
                rec["kind"] = name
                rec["result"] = "PASS" if rec.pop("passed") else "FAIL"
                rec["dist"] = json.loads(rec["dist"])
                rec["std"] = json.loads(rec["std"]) if rec["std"] is not None else {}
                rec["failures"] = json.loads(rec["failures"])
                out.append(((rec["time_utc"], rank, rec["id"]), {k: rec[k] for k in RECORD_FIELDS}))
        out.sort(key=lambda item: item[0])
        return [rec for _, rec in out]

    # -- stations -------------------------------------------------------------------------------

    def set_station_thresholds(self, station: str, thresholds: str) -> str:
        """Stores a station's default thresholds (checked first); returns their canonical text."""
        if not station:
            raise StationError("a station id is required")
        text = format_accept(parse_accept(thresholds))
        with self.connection:
            self.connection.execute(
                "INSERT INTO stations (station, thresholds, updated_utc) VALUES (?, ?, ?)"
                " ON CONFLICT(station) DO UPDATE SET thresholds = excluded.thresholds,"
                " updated_utc = excluded.updated_utc",
                (station, text, utc_now()),
            )
        return text

    def station_thresholds(self, station: str) -> str | None:
        row = self.connection.execute(
            "SELECT thresholds FROM stations WHERE station = ?", (station,)
        ).fetchone()
        return None if row is None else str(row[0])

    def stations(self) -> dict[str, str]:
        return {r[0]: r[1] for r in self.connection.execute("SELECT station, thresholds FROM stations")}

    def resolve_thresholds(self, station: str, given: str | None) -> str:
        """Thresholds given on the command line win; else the station's stored defaults; else none."""
        if given is not None and given.strip():
            return format_accept(parse_accept(given))
        return self.station_thresholds(station) or ""


def _statements(script: str) -> list[str]:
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


def _migrate(connection: sqlite3.Connection, version: int) -> None:
    """Brings the file from `version` (as read when it was opened) to SCHEMA_VERSION: a new
    file gets the whole schema, an older one the steps it lacks. Each step runs in its own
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
                raise StationError(
                    f"migrated meanwhile by a newer dotcal (schema {now}, this one knows {SCHEMA_VERSION})"
                )
            if now < target:
                step = _SCHEMA if now == 0 else _MIGRATIONS[now + 1]
                stamp = SCHEMA_VERSION if now == 0 else now + 1
                for statement in _statements(step):
                    connection.execute(statement)
                connection.execute(f"PRAGMA user_version = {stamp}")
            connection.execute("COMMIT")
    except (sqlite3.Error, StationError):
        try:
            if connection.in_transaction:
                connection.execute("ROLLBACK")  # the unfinished step leaves no trace
        finally:
            connection.close()
        raise
    connection.isolation_level = saved


def open_db(path: str | Path | None = None) -> StationDB:
    """Opens (creating if needed) the station database at path, or at the default place;
    a file of an older schema is migrated in place."""
    db_path = Path(path) if path is not None else default_db_path()
    try:
        db_path.parent.mkdir(parents=True, exist_ok=True)
        # Several cameras may finish at once (one process per port): wait for the lock.
        connection = sqlite3.connect(db_path, timeout=10.0)
        connection.row_factory = sqlite3.Row
        version = connection.execute("PRAGMA user_version").fetchone()[0]
        if version > SCHEMA_VERSION:
            connection.close()
            raise StationError(
                f"{db_path}: written by a newer dotcal (schema {version}, this one knows {SCHEMA_VERSION});"
                " upgrade dotcal or choose another file with --db"
            )
        if version < SCHEMA_VERSION:
            try:
                _migrate(connection, version)
            except StationError as exc:
                raise StationError(
                    f"{db_path}: {exc}; upgrade dotcal or choose another file with --db"
                ) from None
    except (OSError, sqlite3.Error) as exc:
        raise StationError(f"{db_path}: cannot open the station database: {exc}") from exc
    return StationDB(db_path, connection)


@contextmanager
def station_db(path: str | Path | None = None) -> Iterator[StationDB]:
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
    firmware: str | None = None,
    source: str | None = None,
) -> tuple[int, Verdict, str]:
    """Judges a result by the given thresholds (else the station's defaults) and logs it.

    Returns (record id, verdict, the thresholds used). This is what `calibrate`
    calls after a solve; the verdict decides whether the calibration is flashed.
    """
    with station_db(db_path) as db:
        thresholds = db.resolve_thresholds(station, accept)
        verdict = evaluate(parse_accept(thresholds), result)
        record = db.add_calibration(
            result,
            serial=serial,
            station=station,
            verdict=verdict,
            thresholds=thresholds,
            firmware=firmware,
            source=source,
        )
    return record, verdict, thresholds


def log_verification(
    result: dict[str, Any],
    *,
    station: str,
    thresholds: str,
    verdict: Verdict,
    db_path: str | Path | None = None,
    source: str | None = None,
) -> int:
    """Logs one judged `dotcal verify` run; returns the record id."""
    with station_db(db_path) as db:
        return db.add_verification(
            result, station=station, verdict=verdict, thresholds=thresholds, source=source
        )
