"""The station log over SQL, written once for both engines: an engine gives a
connection, a transaction and its placeholder; the queries are the same.

Every write is an INSERT. A row carries the key its station gave the run
(`run_uuid`), unique in every store, so appending a row that is already there
(a retry, a spool pushed twice) stores nothing and is not an error when asked
so: that is what makes a push idempotent.
"""

from __future__ import annotations

import json
from abc import abstractmethod
from collections.abc import Iterator, Sequence
from contextlib import AbstractContextManager
from typing import Any

from dotcal.storage.common import COLUMNS, RECORD_FIELDS, TABLES, Row
from dotcal.storage.store import RecordQuery, Store

#: Columns of a calibrate record as stored; calib_* come from the last flash that carried
#: it. The flash is joined on its indexed columns and the later ones ruled out row by row:
#: joined on a subquery's MAX(id), PostgreSQL hashes the whole flashes table for every history.
_LAST_FLASH = (
    " LEFT JOIN flashes f ON f.calibration_uuid = c.run_uuid AND f.serial = c.serial"
    " AND f.action = 'calibrate' AND NOT EXISTS (SELECT 1 FROM flashes g"
    " WHERE g.calibration_uuid = f.calibration_uuid AND g.serial = f.serial AND g.action = 'calibrate'"
    " AND g.id > f.id)"
)
_CALIBRATE = (
    "SELECT c.id, c.serial, c.time_utc, c.station, c.passed, c.model, c.width, c.height, c.fx, c.fy,"
    " c.cx, c.cy, c.skew, c.dist, c.std, c.rms_px, c.rms_raw_px, c.physical_error_mean_mm, c.views,"
    " c.failures, c.firmware, c.thresholds, c.source, c.run_uuid, c.operator,"
    " f.sequence AS calib_sequence, f.crc AS calib_crc FROM calibrations c" + _LAST_FLASH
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


#: A station's last runs and flashes: each kind's last ones by its (station, time) index, then
#: the newest of those. A calibration carries the sequence of the last flash that carried it.
_RECENT = (
    "SELECT * FROM ("
    " SELECT * FROM (SELECT c.time_utc, 'calibrate' AS kind, c.serial, c.passed, c.rms_px,"
    " f.sequence, f.crc, c.operator, c.failures, 0 AS rank, c.id FROM calibrations c"
    + _LAST_FLASH
    + " WHERE c.station = ? ORDER BY c.time_utc DESC, c.id DESC LIMIT ?) AS a"
    " UNION ALL SELECT * FROM (SELECT v.time_utc, 'verify', v.serial, v.passed, v.verify_rms_px,"
    " v.calib_sequence, v.calib_crc, v.operator, v.failures, 1, v.id FROM verifications v"
    " WHERE v.station = ? ORDER BY v.time_utc DESC, v.id DESC LIMIT ?) AS b"
    " UNION ALL SELECT * FROM (SELECT f.time_utc,"
    " CASE WHEN f.action = 'restore' THEN 'restore' ELSE 'flash' END, f.serial, 1,"
    " CAST(NULL AS DOUBLE PRECISION), f.sequence, f.crc, f.operator, CAST(NULL AS TEXT), 2, f.id"
    " FROM flashes f"
    " WHERE f.station = ? ORDER BY f.time_utc DESC, f.id DESC LIMIT ?) AS d"
    ") AS h ORDER BY time_utc DESC, rank DESC, id DESC LIMIT ?"
)
_VERDICT = {0: "FAIL", 1: "PASS"}


class SQLStore(Store):
    """One station log in one SQL database (a SQLite file or a PostgreSQL database).

    An engine runs statements in its own connection (`_rows`, inside `_transaction` when
    there is one): the queries here use ? placeholders that `_sql` turns into its own."""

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

    # -- records --------------------------------------------------------------------------------------

    def select(self, query: RecordQuery) -> list[dict[str, Any]]:
        serial, station, kind, verdict = query.serial, query.station, query.kind, query.verdict
        where, args = [], []
        for column, op, value in (
            ("serial", "=", serial),
            ("station", "=", station),
            ("time_utc", ">=", query.since),
            ("time_utc", "<=", query.until),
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

    def recent(self, station: str, limit: int) -> list[dict[str, Any]]:
        rows = self._rows(self._sql(_RECENT), [station, limit] * 3 + [limit])
        for row in rows:
            passed, _ = row.pop("passed"), row.pop("rank")
            flashed = row["kind"] in ("flash", "restore")
            row["result"] = f"read back identical, CRC {row['crc']}" if flashed else _VERDICT[passed]
            row["failures"] = json.loads(row["failures"]) if row["failures"] is not None else []
        return rows

    def flashes(self, serial: str, *, with_record: bool = False) -> list[dict[str, Any]]:
        sql = _FLASHES.format(record=", f.record" if with_record else "") + " WHERE f.serial = ?"
        out = []
        for row in self._rows(self._sql(sql + " ORDER BY f.time_utc, f.id"), [serial]):
            row["failures"] = json.loads(row["failures"]) if row["failures"] is not None else None
            if with_record:
                row["record"] = bytes(row["record"])
            out.append(row)
        return out

    def last_accepted(self, serial: str, sequence: int | None = None) -> dict[str, Any] | None:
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
        for table in TABLES.values():
            if self._rows(self._sql(f"SELECT 1 AS x FROM {table} WHERE run_uuid = ?"), [run_uuid]):
                return True
        return False

    def rows(self, kind: str, run_uuids: Sequence[str]) -> Iterator[Row]:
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

    def latest_thresholds_row(self, station: str) -> Row | None:
        cols = COLUMNS["thresholds"]
        sql = f"SELECT {', '.join(cols)} FROM station_settings WHERE station = ?"
        rows = self._rows(self._sql(sql + " ORDER BY time_utc DESC, id DESC LIMIT 1"), [station])
        return Row("thresholds", rows[0]) if rows else None

    def stations(self) -> dict[str, str]:
        return {r["station"]: r["thresholds"] for r in self._rows(_LATEST_THRESHOLDS + " ORDER BY s.station")}

    def station_history(self, station: str) -> list[dict[str, Any]]:
        sql = "SELECT time_utc, thresholds, operator, run_uuid FROM station_settings WHERE station = ?"
        return self._rows(self._sql(sql + " ORDER BY time_utc, id"), [station])
