"""The station log over SQL, written once for both engines: an engine gives a
connection, a transaction and its placeholder; the queries are the same.

Every write is an INSERT. A row carries the key its station gave the run
(`run_uuid`), unique in every store, so appending a row that is already there
(a retry, a spool pushed twice) stores nothing and is not an error when asked
so: that is what makes a push idempotent.
"""

from __future__ import annotations

import json
from abc import ABC, abstractmethod
from collections.abc import Iterator, Sequence
from contextlib import AbstractContextManager
from pathlib import Path
from typing import Any, Self

from dotcal.calibration.accept import Verdict, format_accept, parse_accept
from dotcal.storage.common import (
    ALL_KINDS,
    COLUMNS,
    RECORD_FIELDS,
    TABLES,
    Row,
    StorageError,
    calibration_row,
    flash_row,
    thresholds_row,
    time_bound,
    verification_row,
)

#: Columns of a calibrate record as stored; calib_* come from the last flash that carried
#: it. The flash is joined on its indexed columns and the later ones ruled out row by row:
#: joined on a subquery's MAX(id), PostgreSQL hashes the whole flashes table for every history.
_CALIBRATE = (
    "SELECT c.id, c.serial, c.time_utc, c.station, c.passed, c.model, c.width, c.height, c.fx, c.fy,"
    " c.cx, c.cy, c.skew, c.dist, c.std, c.rms_px, c.rms_raw_px, c.physical_error_mean_mm, c.views,"
    " c.failures, c.firmware, c.thresholds, c.source, c.run_uuid, c.operator,"
    " f.sequence AS calib_sequence, f.crc AS calib_crc"
    " FROM calibrations c LEFT JOIN flashes f ON f.calibration_uuid = c.run_uuid AND f.serial = c.serial"
    " AND f.action = 'calibrate' AND NOT EXISTS (SELECT 1 FROM flashes g"
    " WHERE g.calibration_uuid = f.calibration_uuid AND g.serial = f.serial AND g.action = 'calibrate'"
    " AND g.id > f.id)"
)
_VERIFY = (
    "SELECT c.id, c.serial, c.time_utc, c.station, c.passed, c.model, c.width, c.height, c.fx, c.fy,"
    " c.cx, c.cy, c.skew, c.dist, c.views, c.failures, c.firmware, c.thresholds, c.source, c.run_uuid,"
    " c.operator, c.target, c.calib_sequence, c.calib_crc, c.verify_rms_px, c.verify_max_px,"
    " c.verify_mean_mm, c.verify_max_mm FROM verifications c"
)
#: A restore carries the calibration it brought back: its figures and verdict.
_RESTORE = (
    "SELECT f.id, f.serial, f.time_utc, f.station, k.model, k.width, k.height, k.fx, k.fy, k.cx, k.cy,"
    " k.skew, k.dist, k.std, k.rms_px, k.rms_raw_px, k.physical_error_mean_mm, k.views, k.failures,"
    " f.firmware, k.thresholds, f.source, f.run_uuid, f.operator, f.sequence AS calib_sequence,"
    " f.crc AS calib_crc FROM flashes f"
    " LEFT JOIN calibrations k ON k.run_uuid = f.calibration_uuid AND k.serial = f.serial"
    " WHERE f.action = 'restore'"
)
_FLASHES = (
    "SELECT f.id, f.run_uuid, f.serial, f.time_utc, f.station, f.operator, f.action,"
    " f.calibration_uuid, f.restored_from, f.sequence, f.crc, f.firmware, f.source, k.passed,"
    " k.failures, k.thresholds{record} FROM flashes f"
    " LEFT JOIN calibrations k ON k.run_uuid = f.calibration_uuid AND k.serial = f.serial"
)
_LATEST_THRESHOLDS = (
    "SELECT s.station, s.thresholds FROM station_settings s WHERE s.id = (SELECT t.id FROM"
    " station_settings t WHERE t.station = s.station ORDER BY t.time_utc DESC, t.id DESC LIMIT 1)"
)


class SQLStore(ABC):
    """One station log (a SQLite file or a PostgreSQL database). `path` says where,
    for messages: a file path, or a URL without its password."""

    engine: str
    path: Path | str
    #: Whether appended rows are journalled for a later push (SQLite: a station's own log or spool).
    journals = False

    # -- what an engine provides -------------------------------------------------------------------

    @abstractmethod
    def _sql(self, text: str) -> str:
        """A query written with ? placeholders, in the engine's own style."""

    @abstractmethod
    def _transaction(self) -> AbstractContextManager[Any]: ...

    @abstractmethod
    def _rows(self, sql: str, args: Sequence[Any] = ()) -> list[dict[str, Any]]:
        """Runs one statement (in the current transaction, if any) and returns its rows."""

    @abstractmethod
    def close(self) -> None: ...

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- appending ------------------------------------------------------------------------------------

    def append(self, rows: Sequence[Row], *, skip_existing: bool = False, journal: bool = True) -> list[int]:
        """Appends rows in one transaction, in order; returns their ids here (0 for a row
        already present when skip_existing, else such a row is an error)."""
        ids: list[int] = []
        with self._transaction():
            for row in rows:
                ids.append(self._append_one(row, skip_existing))
                if ids[-1] and journal and self.journals:
                    self._rows(
                        self._sql("INSERT INTO journal (kind, run_uuid) VALUES (?, ?)"),
                        (row.kind, row.run_uuid),
                    )
        return ids

    def _append_one(self, row: Row, skip_existing: bool) -> int:
        cols = COLUMNS[row.kind]
        sql = (
            f"INSERT INTO {TABLES[row.kind]} ({', '.join(cols)}) VALUES ({', '.join('?' * len(cols))})"
            + (" ON CONFLICT (run_uuid) DO NOTHING" if skip_existing else "")
            + " RETURNING id"
        )
        got = self._rows(self._sql(sql), [row.values[c] for c in cols])
        return int(got[0]["id"]) if got else 0

    def add_calibration(self, result: dict[str, Any], **kw: Any) -> int:
        """Stores one calibration (a validated result dict); returns the record id.
        Keywords: serial, station, verdict, thresholds, firmware, time_utc, source, operator, run_uuid."""
        return self.append([calibration_row(result, **kw)])[0]

    def add_verification(self, result: dict[str, Any], **kw: Any) -> int:
        """Stores one `dotcal verify` run (its result dict); returns the record id.
        Keywords: station, verdict, thresholds, time_utc, source, operator, run_uuid."""
        return self.append([verification_row(result, **kw)])[0]

    def add_flash(self, record: bytes, **kw: Any) -> int:
        """Stores a record written into a camera and read back identical; returns its id.
        Keywords: station, action ("calibrate" or "restore"), calibration_uuid (the
        calibration run it carries), restored_from, firmware, time_utc, source, operator, run_uuid."""
        return self.append([flash_row(record, **kw)])[0]

    # -- records --------------------------------------------------------------------------------------

    def records(
        self,
        serial: str | None = None,
        station: str | None = None,
        kind: str | None = None,
        *,
        since: str | None = None,
        until: str | None = None,
        verdict: str | None = None,
    ) -> list[dict[str, Any]]:
        """Records, oldest first, optionally of one camera serial, one station, one kind
        ("calibrate", "verify" or "restore"; all when None), since/until a date (its
        whole day) or an ISO 8601 time with a zone (both ends included), and of one
        verdict ("PASS" or "FAIL", either case). Every record has every RECORD_FIELDS
        key; those its kind does not have are None."""
        if kind is not None and kind not in ALL_KINDS:
            raise StorageError(f"unknown record kind {kind!r}; choose from {', '.join(ALL_KINDS)}")
        verdict = None if verdict is None else verdict.upper()
        if verdict is not None and verdict not in ("PASS", "FAIL"):
            raise StorageError(f"unknown verdict {verdict!r}; choose PASS or FAIL")
        since = None if since is None else time_bound(since, end=False)
        until = None if until is None else time_bound(until, end=True)
        where, args = [], []
        for column, op, value in (
            ("serial", "=", serial),
            ("station", "=", station),
            ("time_utc", ">=", since),
            ("time_utc", "<=", until),
        ):
            if value is not None:
                where.append(f"{column} {op} ?")
                args.append(value)
        out: list[tuple[tuple[str, int, int], dict[str, Any]]] = []
        for rank, (name, query, joiner) in enumerate(
            (
                ("calibrate", _CALIBRATE, " WHERE "),
                ("verify", _VERIFY, " WHERE "),
                ("restore", _RESTORE, " AND "),
            )
        ):
            if kind is not None and kind != name:
                continue
            alias = "f" if name == "restore" else "c"
            terms = [f"{alias}.{w}" for w in where]
            if verdict is not None:
                if name == "restore":  # a restore is logged once it read back identical
                    if verdict == "FAIL":
                        continue
                else:
                    terms.append(f"c.passed = {1 if verdict == 'PASS' else 0}")
            sql = query + (joiner + " AND ".join(terms) if terms else "")
            for row in self._rows(self._sql(sql), args):
                rec = dict.fromkeys(RECORD_FIELDS) | row
                rec["kind"] = name
                rec["result"] = "PASS" if name == "restore" or rec.pop("passed") else "FAIL"
                rec["dist"] = json.loads(rec["dist"]) if rec["dist"] is not None else None
                rec["std"] = json.loads(rec["std"]) if rec["std"] is not None else {}
                rec["failures"] = json.loads(rec["failures"]) if rec["failures"] is not None else []
                out.append(((rec["time_utc"], rank, rec["id"]), {k: rec[k] for k in RECORD_FIELDS}))
        out.sort(key=lambda item: item[0])
        return [rec for _, rec in out]

    def flashes(self, serial: str, *, with_record: bool = False) -> list[dict[str, Any]]:
        """What camera `serial` was given, oldest first: each record written into it and
        read back (by calibrate or restore), who did it, when, where, and the verdict of
        the calibration it carries (passed None when that calibration is not in this log).
        The last one is what the camera carries now, as far as the log knows."""
        sql = _FLASHES.format(record=", f.record" if with_record else "") + " WHERE f.serial = ?"
        out = []
        for row in self._rows(self._sql(sql + " ORDER BY f.time_utc, f.id"), [serial]):
            row["failures"] = json.loads(row["failures"]) if row["failures"] is not None else None
            if with_record:
                row["record"] = bytes(row["record"])
            out.append(row)
        return out

    def last_accepted(self, serial: str, sequence: int | None = None) -> dict[str, Any] | None:
        """The record most recently flashed into camera `serial` (with that sequence, if
        given) whose calibration PASSED, with its bytes; None if there is none."""
        sql = _FLASHES.format(record=", f.record") + " WHERE f.serial = ? AND k.passed = 1"
        args: list[Any] = [serial]
        if sequence is not None:
            sql += " AND f.sequence = ?"
            args.append(int(sequence))
        rows = self._rows(self._sql(sql + " ORDER BY f.time_utc DESC, f.id DESC LIMIT 1"), args)
        if not rows:
            return None
        row = rows[0]
        row["record"] = bytes(row["record"])
        row["failures"] = json.loads(row["failures"])
        return row

    def has_run(self, run_uuid: str) -> bool:
        """Whether a run with this key is in this log (of any kind)."""
        for table in TABLES.values():
            if self._rows(self._sql(f"SELECT 1 AS x FROM {table} WHERE run_uuid = ?"), [run_uuid]):
                return True
        return False

    def rows(self, kind: str, run_uuids: Sequence[str]) -> Iterator[Row]:
        """The rows of these runs of one kind, as stored (for copying into another store)."""
        cols = COLUMNS[kind]
        sql = self._sql(f"SELECT {', '.join(cols)} FROM {TABLES[kind]} WHERE run_uuid = ?")
        for key in run_uuids:
            for got in self._rows(sql, [key]):
                if got.get("record") is not None:
                    got["record"] = bytes(got["record"])
                yield Row(kind, got)

    def count(self, kind: str) -> int:
        return int(self._rows(f"SELECT COUNT(*) AS n FROM {TABLES[kind]}")[0]["n"])

    # -- stations -------------------------------------------------------------------------------------

    def set_station_thresholds(self, station: str, thresholds: str, *, operator: str | None = None) -> str:
        """Appends a station's default thresholds (checked first); returns their canonical
        text. The latest (by time, then by id) is the one in force; earlier ones stay."""
        if not station:
            raise StorageError("a station id is required")
        row = thresholds_row(station, thresholds, operator=operator)
        self.append([row])
        return str(row.values["thresholds"])

    def latest_thresholds_row(self, station: str) -> Row | None:
        """The setting of a station's thresholds in force, as stored."""
        cols = COLUMNS["thresholds"]
        sql = f"SELECT {', '.join(cols)} FROM station_settings WHERE station = ?"
        rows = self._rows(self._sql(sql + " ORDER BY time_utc DESC, id DESC LIMIT 1"), [station])
        return Row("thresholds", rows[0]) if rows else None

    def station_thresholds(self, station: str) -> str | None:
        row = self.latest_thresholds_row(station)
        return None if row is None else str(row.values["thresholds"])

    def stations(self) -> dict[str, str]:
        return {r["station"]: r["thresholds"] for r in self._rows(_LATEST_THRESHOLDS + " ORDER BY s.station")}

    def station_history(self, station: str) -> list[dict[str, Any]]:
        """Every threshold setting of a station, oldest first."""
        sql = "SELECT time_utc, thresholds, operator, run_uuid FROM station_settings WHERE station = ?"
        return self._rows(self._sql(sql + " ORDER BY time_utc, id"), [station])

    def resolve_thresholds(self, station: str, given: str | None) -> str:
        """Thresholds given on the command line win; else the station's stored defaults; else none."""
        if given is not None and given.strip():
            return format_accept(parse_accept(given))
        return self.station_thresholds(station) or ""


def judge_and_log(
    store: SQLStore,
    result: dict[str, Any],
    *,
    serial: str,
    station: str,
    accept: str | None = None,
    **kw: Any,
) -> tuple[int, Verdict, str]:
    """Judges a result by the given thresholds (else the station's) and logs it:
    (record id, verdict, thresholds used)."""
    from dotcal.calibration.accept import evaluate

    thresholds = store.resolve_thresholds(station, accept)
    verdict = evaluate(parse_accept(thresholds), result)
    record = store.add_calibration(
        result, serial=serial, station=station, verdict=verdict, thresholds=thresholds, **kw
    )
    return record, verdict, thresholds
