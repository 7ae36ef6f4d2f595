"""What every station log answers, whatever keeps it: a SQLite file, a PostgreSQL
database (`base.SQLStore` runs the same SQL on both), or the plant database as one
station uses it, with its spool (`spool.PlantStore`, made of those two).

An implementation gives the appending and the queries; the calls that are the same
whatever the engine (a calibration, a flash, a verification, a station's thresholds,
judging a result) are written here once, on top of them. A store may be used from
several threads at once: each engine guards its own connections.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Self

from dotcal.calibration.accept import Verdict, format_accept, parse_accept
from dotcal.storage.common import (
    ALL_KINDS,
    Row,
    StorageError,
    calibration_row,
    flash_row,
    thresholds_row,
    time_bound,
    verification_row,
)


@dataclass(frozen=True)
class RecordQuery:
    """Which records `records` asks a store for: each filter checked, the times as the log
    keeps them (UTC, to the second), the verdict upper case; None is no filter."""

    serial: str | None
    station: str | None
    kind: str | None
    since: str | None
    until: str | None
    verdict: str | None


class Store(ABC):
    """One station log. `path` says where, for messages: a file path, or a URL without
    its password."""

    engine: str
    path: Path | str

    # -- what an implementation provides ------------------------------------------------------------

    @abstractmethod
    def append(self, rows: Sequence[Row], *, skip_existing: bool = False, journal: bool = True) -> list[int]:
        """Appends rows in one transaction, in order; returns their ids here (0 for a row
        already present when skip_existing, else such a row is an error)."""

    @abstractmethod
    def select(self, query: RecordQuery) -> list[dict[str, Any]]:
        """The records `query` asks for, oldest first (see `records`)."""

    @abstractmethod
    def recent(self, station: str, limit: int) -> list[dict[str, Any]]:
        """A station's last `limit` runs and flashes, newest first, in one query: each with
        time_utc, kind ("calibrate", "verify", "flash" or "restore"), serial, result,
        rms_px, sequence (the record it flashed, or a verify checked), crc, operator and
        failures."""

    @abstractmethod
    def flashes(self, serial: str, *, with_record: bool = False) -> list[dict[str, Any]]:
        """What camera `serial` was given, oldest first: each record written into it and
        read back (by calibrate or restore), who did it, when, where, and the verdict of
        the calibration it carries (passed None when that calibration is not in this log).
        The last one is what the camera carries now, as far as the log knows."""

    @abstractmethod
    def last_accepted(self, serial: str, sequence: int | None = None) -> dict[str, Any] | None:
        """The record most recently flashed into camera `serial` (with that sequence, if
        given) whose calibration PASSED, with its bytes; None if there is none."""

    @abstractmethod
    def has_run(self, run_uuid: str) -> bool:
        """Whether a run with this key is in this log (of any kind)."""

    @abstractmethod
    def rows(self, kind: str, run_uuids: Sequence[str]) -> Iterator[Row]:
        """The rows of these runs of one kind, as stored (for copying into another store)."""

    @abstractmethod
    def count(self, kind: str) -> int: ...

    @abstractmethod
    def latest_thresholds_row(self, station: str) -> Row | None:
        """The setting of a station's thresholds in force, as stored."""

    @abstractmethod
    def stations(self) -> dict[str, str]:
        """Every station's thresholds in force, by station."""

    @abstractmethod
    def station_history(self, station: str) -> list[dict[str, Any]]:
        """Every threshold setting of a station, oldest first."""

    @abstractmethod
    def close(self) -> None: ...

    def push_pending(self) -> None:  # noqa: B027 (most stores keep nothing for another)
        """Sends on what this store keeps for another (a plant store's spool, while its
        server answers); a store that keeps nothing for another has nothing to do."""

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- written once, on top of those ------------------------------------------------------------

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
        return self.select(
            RecordQuery(
                serial,
                station,
                kind,
                None if since is None else time_bound(since, end=False),
                None if until is None else time_bound(until, end=True),
                verdict,
            )
        )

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

    def set_station_thresholds(self, station: str, thresholds: str, *, operator: str | None = None) -> str:
        """Appends a station's default thresholds (checked first); returns their canonical
        text. The latest (by time, then by id) is the one in force; earlier ones stay."""
        if not station:
            raise StorageError("a station id is required")
        row = thresholds_row(station, thresholds, operator=operator)
        self.append([row])
        return str(row.values["thresholds"])

    def station_thresholds(self, station: str) -> str | None:
        row = self.latest_thresholds_row(station)
        return None if row is None else str(row.values["thresholds"])

    def thresholds_to_judge_by(self, station: str) -> str | None:
        """The station's thresholds, for judging a run (a plant store keeps them for the days
        its server is away)."""
        return self.station_thresholds(station)

    def resolve_thresholds(self, station: str, given: str | None) -> str:
        """Thresholds given on the command line win; else the station's stored defaults; else none."""
        if given is not None and given.strip():
            return format_accept(parse_accept(given))
        return self.thresholds_to_judge_by(station) or ""


def judge_and_log(
    store: Store,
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
