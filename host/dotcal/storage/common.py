"""What every engine shares: errors, times, the record shape and the rows a
calibration, a flash, a verification or a station's thresholds leave behind."""

from __future__ import annotations

import json
import os
import uuid
from dataclasses import dataclass
from datetime import UTC, date, datetime, timedelta
from pathlib import Path
from typing import Any, TypedDict, Unpack

from dotcal.calibration.accept import Verdict, format_accept, parse_accept
from dotcal.errors import DotcalError
from dotcal.storage.schema import BY_KIND, FLASH_ACTIONS, SCHEMA_VERSION


class StorageError(DotcalError, RuntimeError):
    """The station log cannot be opened or holds something unexpected."""


class UnreachableError(StorageError):
    """The plant database cannot be reached (server down, unknown host, wrong
    password, TLS refused): the caller may carry on into the local spool."""


#: What `history --kind` offers: a calibration (`dotcal calibrate`) or a verification (`dotcal verify`).
KINDS = ("calibrate", "verify")
#: Every kind a record can have; a restore flashed a camera with a calibration from the log.
ALL_KINDS = (*KINDS, "restore")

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
    # since schema 2; a calibrate record has them once it was flashed (the record's sequence and CRC)
    "kind",
    "target",
    "calib_sequence",
    "calib_crc",
    "verify_rms_px",
    "verify_max_px",
    "verify_mean_mm",
    "verify_max_mm",
    # since schema 3: the key the station gave the run, and who ran it
    "run_uuid",
    "operator",
)

#: The tables a run is logged in, by the kind of row (names in SQL come from here only).
TABLES = {kind: table.name for kind, table in BY_KIND.items()}

#: Columns a row of each table carries from one store to another (everything but the local id).
COLUMNS: dict[str, tuple[str, ...]] = {
    kind: tuple(n for n in table.names(SCHEMA_VERSION) if n != "id") for kind, table in BY_KIND.items()
}


def default_db_path() -> Path:
    base = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(base) / "dotcal" / "station.db"


def utc_now() -> str:
    """UTC time, ISO 8601, to the second: sortable as text."""
    return _text(datetime.now(UTC))


def _text(moment: datetime) -> str:
    return moment.astimezone(UTC).replace(microsecond=0).isoformat().replace("+00:00", "Z")


def utc_time(text: str) -> str:
    """A time as the log keeps it ('2025-01-06T07:58:12Z'): an ISO 8601 time with
    a zone, read as that moment, to the second. A time without a zone is refused:
    stations of one plant may run on different local clocks."""
    try:
        moment = datetime.fromisoformat(text.strip().replace("Z", "+00:00"))
    except ValueError:
        raise StorageError(f"{text!r} is not an ISO 8601 time (e.g. 2025-01-06T07:58:12Z)") from None
    if moment.utcoffset() is None:
        raise StorageError(f"{text!r} has no time zone; give it in UTC, e.g. {text.strip()}Z")
    return _text(moment)


def time_bound(text: str, *, end: bool) -> str:
    """A filter bound: a date ('2025-01-06') is its whole day (its first second
    for a start, its last for an end), a time is that second; both inclusive."""
    try:
        day = date.fromisoformat(text.strip())
    except ValueError:
        return utc_time(text)
    moment = datetime(day.year, day.month, day.day, tzinfo=UTC)
    return _text(moment + timedelta(days=1, seconds=-1) if end else moment)


def new_run_uuid() -> str:
    """The key a station gives each run: unique across stations without asking a server,
    so a run logged twice (a retry, a spool pushed again) is stored once."""
    return str(uuid.uuid4())


@dataclass(frozen=True)
class Row:
    """One row to append: its kind (a key of TABLES) and its values by column."""

    kind: str
    values: dict[str, Any]

    @property
    def run_uuid(self) -> str:
        return str(self.values["run_uuid"])


def _need(value: str | None, what: str, kind: str) -> str:
    if not value:
        raise StorageError(f"a {kind} record needs the {what}")
    return value


class RunFields(TypedDict, total=False):
    """What a caller may say about any run it logs; what it leaves out is made up
    (a new run key, the time now) or left empty."""

    time_utc: str | None  # ISO 8601 with a zone
    source: str | None  # where the run's input came from (a file, a port)
    operator: str | None
    run_uuid: str | None  # the key the station gave the run


def _run(station: str, kind: str, run: RunFields) -> dict[str, Any]:
    """Where, when, by whom and under which key a run was made: what every row has."""
    when = run.get("time_utc")
    return {
        "run_uuid": run.get("run_uuid") or new_run_uuid(),
        "time_utc": utc_time(when) if when else utc_now(),
        "station": _need(station, "station id", kind),
        "operator": run.get("operator") or None,
    }


def _camera(cam: dict[str, Any]) -> dict[str, Any]:
    """The camera model a calibration produced or a verification checked."""
    return {
        "width": int(cam["width"]),
        "height": int(cam["height"]),
        **{k: float(cam[k]) for k in ("fx", "fy", "cx", "cy")},
        "skew": float(cam.get("skew", 0.0)),
        "dist": json.dumps(list(cam["dist"])),
    }


def _judged(result: dict[str, Any], verdict: Verdict, thresholds: str, source: str | None) -> dict[str, Any]:
    """The verdict, the thresholds that decided it, and the whole result as JSON."""
    return {
        "passed": 1 if verdict.passed else 0,
        "failures": json.dumps(verdict.failures),
        "thresholds": format_accept(parse_accept(thresholds)),
        "source": source,
        "result_json": json.dumps(result, separators=(",", ":")),
    }


def calibration_row(
    result: dict[str, Any],
    *,
    serial: str,
    station: str,
    verdict: Verdict,
    thresholds: str = "",
    firmware: str | None = None,
    **run: Unpack[RunFields],
) -> Row:
    """The row of one calibration (a validated result dict), the whole result kept as JSON."""
    _need(serial, "camera serial", "calibration")
    cam = result["camera"]
    std = result.get("std", {})
    phys = result.get("physical_error_mm") or {}
    views = result.get("views")
    return Row(
        "calibrate",
        {
            **_run(station, "calibration", run),
            "serial": serial,
            "model": cam["model"],
            **_camera(cam),
            "std": json.dumps({k: std.get(k) for k in ("fx", "fy", "cx", "cy", "skew", "dist")}),
            "rms_px": result.get("rms_px"),
            "rms_raw_px": result.get("rms_raw_px"),
            "physical_error_mean_mm": phys.get("mean"),
            "views": None if views is None else sum(1 for v in views if v.get("used", True)),
            "firmware": firmware if firmware is not None else result.get("firmware"),
            **_judged(result, verdict, thresholds, run.get("source")),
        },
    )


def verification_row(
    result: dict[str, Any],
    *,
    station: str,
    verdict: Verdict,
    thresholds: str = "",
    **run: Unpack[RunFields],
) -> Row:
    """The row of one `dotcal verify` run (its result dict, kept whole as JSON)."""
    serial = _need(result.get("camera_serial") or "", "camera serial", "verification")
    calib = result["calibration"]
    return Row(
        "verify",
        {
            **_run(station, "verification", run),
            "serial": serial,
            "target": result["target"],
            "calib_sequence": int(calib["sequence"]),
            "calib_crc": str(calib["crc"]),
            "model": calib.get("model"),
            **_camera(calib),
            "views": len(result["views"]),
            **{
                k: float(result[k])
                for k in ("verify_rms_px", "verify_max_px", "verify_mean_mm", "verify_max_mm")
            },
            "firmware": result.get("firmware"),
            **_judged(result, verdict, thresholds, run.get("source")),
        },
    )


def flash_row(
    record: bytes,
    *,
    station: str,
    action: str = "calibrate",
    calibration_uuid: str | None = None,
    restored_from: str | None = None,
    firmware: str | None = None,
    **run: Unpack[RunFields],
) -> Row:
    """The row of one calibration record written into a camera and read back: the
    exact bytes, with the serial, sequence and CRC they hold."""
    from dotcal.device import protocol

    made = _run(station, "flash", run)
    if action not in FLASH_ACTIONS:
        raise StorageError(f"unknown flash action {action!r}; choose from {', '.join(FLASH_ACTIONS)}")
    record = bytes(record)
    try:
        fields = protocol.decode_calib(record)
    except ValueError as exc:
        raise StorageError(f"not a valid calibration record: {exc}") from None
    return Row(
        "flash",
        {
            **made,
            "serial": _need(fields["serial"], "camera serial", "flash"),
            "action": action,
            "calibration_uuid": calibration_uuid,
            "restored_from": restored_from,
            "sequence": int(fields["sequence"]),
            "crc": f"{int.from_bytes(record[-4:], 'little'):08x}",
            "record": record,
            "firmware": firmware,
            "source": run.get("source"),
        },
    )


def thresholds_row(
    station: str, thresholds: str, *, operator: str | None = None, time_utc: str | None = None
) -> Row:
    return Row(
        "thresholds",
        {
            **_run(station, "station", {"time_utc": time_utc, "operator": operator}),
            "thresholds": format_accept(parse_accept(thresholds)),
        },
    )
