"""The station log: every calibration of a line station, in one SQLite file.

Two tables:
- `calibrations`: one row per calibration (camera serial, UTC time, station id,
  the parameters with their standard deviations, RMS, PASS/FAIL with the
  failing terms, firmware version, and the thresholds that decided it);
- `stations`: the default acceptance thresholds of each station, so that an
  operator does not retype them and every camera of a station is judged alike.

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

SCHEMA_VERSION = 1

_SCHEMA = """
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
        with self.connection:
            cur = self.connection.execute(
                "INSERT INTO calibrations (serial, time_utc, station, model, width, height, fx, fy, cx, cy,"
                " skew, dist, std, rms_px, rms_raw_px, physical_error_mean_mm, views, passed, failures,"
                " firmware, thresholds, source) VALUES (" + ",".join("?" * len(row)) + ")",
                row,
            )
        return int(cur.lastrowid or 0)

    def records(self, serial: str | None = None, station: str | None = None) -> list[dict[str, Any]]:
        """Calibration records, oldest first, optionally of one camera serial and/or one station."""
        where, args = [], []
        if serial is not None:
            where.append("serial = ?")
            args.append(serial)
        if station is not None:
            where.append("station = ?")
            args.append(station)
        sql = "SELECT * FROM calibrations"
        if where:
            sql += " WHERE " + " AND ".join(where)
        sql += " ORDER BY time_utc, id"
        out = []
        for row in self.connection.execute(sql, args):
            rec = dict(row)
            rec["result"] = "PASS" if rec.pop("passed") else "FAIL"
            rec["dist"] = json.loads(rec["dist"])
            rec["std"] = json.loads(rec["std"])
            rec["failures"] = json.loads(rec["failures"])
            out.append({k: rec[k] for k in RECORD_FIELDS})
        return out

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


def open_db(path: str | Path | None = None) -> StationDB:
    """Opens (creating if needed) the station database at path, or at the default place."""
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
        with connection:
            connection.executescript(_SCHEMA)
            connection.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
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
