"""`dotcal history`: the station log's records (calibrations, verifications and
restores), of one camera, one station, a time span, as a table, CSV or JSON."""

from __future__ import annotations

import io
from typing import Any

import click
from rich.console import Console
from rich.table import Table

from dotcal.cli.options import DB_HELP, db_option, write_or_echo
from dotcal.storage import ALL_KINDS, Store, is_postgres, resolve_location, sqlite_path
from dotcal.storage.export import export_records
from dotcal.storage.station import default_db_path, station_db

__all__ = ["DB_HELP", "history_command", "records_table"]

_NOUNS = {"calibrate": "calibration", "verify": "verification", "restore": "restore"}
#: Columns kept on one line; the thresholds and failures wrap instead.
_NO_WRAP = ("time (UTC)", "kind", "serial", "result", "calibration")


def _cell(x: Any, digits: int = 3) -> str:
    if x is None:
        return "-"
    return f"{x:.{digits}f}" if isinstance(x, float) else str(x)


def _calibration_cell(r: dict[str, Any]) -> str:
    """The calibration record a run concerns, by its sequence and CRC: the one a
    verification checked, the one a restore wrote, the one a calibration was flashed as."""
    if r["calib_sequence"] is None:
        return "-"
    return f"{r['calib_sequence']} ({r['calib_crc']})"


def _counts(records: list[dict[str, Any]]) -> str:
    """'3 calibration(s), 1 verification(s)': the kinds there are."""
    counts = {k: sum(1 for r in records if r["kind"] == k) for k in ALL_KINDS}
    return ", ".join(f"{n} {_NOUNS[k]}(s)" for k, n in counts.items() if n)


def records_table(records: list[dict[str, Any]], title: str) -> Table:
    """fx..cy are a calibration's result, the stored calibration a verification checked,
    or the calibration a restore brought back; RMS is the solve's residual, or the
    verification's reprojection error."""
    t = Table(title=title)
    for name, justify in (
        ("time (UTC)", "left"),
        ("kind", "left"),
        ("serial", "left"),
        ("station", "left"),
        ("operator", "left"),
        ("result", "left"),
        ("fx px", "right"),
        ("fy px", "right"),
        ("cx px", "right"),
        ("cy px", "right"),
        ("RMS px", "right"),
        ("mean mm", "right"),
        ("views", "right"),
        ("calibration", "left"),
        ("firmware", "left"),
        ("thresholds / failures", "left"),
    ):
        t.add_column(name, justify=justify, no_wrap=name in _NO_WRAP)  # type: ignore[arg-type]
    for r in records:
        std = r["std"]
        colour = "green" if r["result"] == "PASS" else "red"
        verify = r["kind"] == "verify"
        t.add_row(
            r["time_utc"],
            r["kind"],
            r["serial"],
            r["station"],
            _cell(r["operator"]),
            f"[{colour}]{r['result']}[/{colour}]",
            *(
                f"{_cell(r[k], 2)} ± {_cell(std.get(k), 2)}" if std.get(k) else _cell(r[k], 2)
                for k in ("fx", "fy", "cx", "cy")
            ),
            _cell(r["verify_rms_px"] if verify else r["rms_px"], 4),
            _cell(r["verify_mean_mm"] if verify else r["physical_error_mean_mm"], 4),
            _cell(r["views"]),
            _calibration_cell(r),
            _cell(r["firmware"]),
            "; ".join(r["failures"]) or r["thresholds"] or "-",
        )
    return t


def _existing_file(db_path: str | None) -> None:
    """Listing must not create a station's log file (the first calibration does); a
    plant database is the server's to create."""
    where = str(resolve_location(db_path))
    if is_postgres(where):
        return
    if db_path is None:
        if not default_db_path().exists():
            raise click.ClickException(
                f"no station database at {default_db_path()} yet (or choose one with --db)"
            )
        return
    if not sqlite_path(where).exists():
        raise click.ClickException(f"{where}: no such station database (check --db and DOTCAL_DB)")


def _where(db: Store) -> str:
    if getattr(db, "online", True):
        return str(db.path)
    return f"{db.path} (offline: only what this station spooled)"


@click.command(
    "history", short_help="List calibrations, verifications and restores: per camera, station, date."
)
@click.argument("serial", required=False)
@click.option(
    "--serial", "serial_option", default=None, help="Only the records of this camera serial (as SERIAL)."
)
@db_option
@click.option("--station", default=None, help="Only the records of this station id.")
@click.option(
    "--since",
    default=None,
    help="Only records from this date (2025-01-06: from the day's start) or UTC time (2025-01-06T07:00:00Z).",
)
@click.option(
    "--until",
    default=None,
    help="Only records up to this date (2025-01-06: to the day's end) or UTC time, included.",
)
@click.option(
    "--verdict",
    type=click.Choice(["pass", "fail"], case_sensitive=False),
    default=None,
    help="Only records that passed or only those that failed their thresholds (a restore counts as pass).",
)
@click.option(
    "--kind",
    type=click.Choice(ALL_KINDS),
    default=None,
    help="Only calibrations (dotcal calibrate), verifications (dotcal verify) or restores (dotcal restore); "
    "default all.",
)
@click.option(
    "--format",
    "fmt",
    type=click.Choice(["table", "csv", "json"]),
    default="table",
    show_default=True,
    help="table: for reading (fx, fy, cx, cy, RMS in px); csv / json: every field of every record.",
)
@click.option(
    "--out", "out_file", type=click.Path(dir_okay=False), help="Write to this file, not the terminal."
)
def history_command(
    serial: str | None,
    serial_option: str | None,
    db_path: str | None,
    station: str | None,
    since: str | None,
    until: str | None,
    verdict: str | None,
    kind: str | None,
    fmt: str,
    out_file: str | None,
) -> None:
    """List the station log's records, oldest first: all, or those of camera SERIAL.

    A record is a calibration (kind "calibrate"; "calibration" names the record
    it was flashed as, if it was), a check of a stored calibration (kind
    "verify": the sequence and CRC it checked, its RMS in px and mean error in
    mm on the board plane), or a restore (kind "restore": the calibration it
    wrote back). With a plant database (postgresql://) this is every station's
    history of the camera.

    \b
    Examples:
      dotcal history --serial CAM0042
      dotcal history --serial CAM0042 --format csv --out cam0042.csv
      dotcal history --kind verify --station line1-st3 --since 2025-01-06 --until 2025-01-12
      dotcal history --db postgresql://qa@plant-db/dotcal --verdict fail --format json
    """
    if serial and serial_option and serial != serial_option:
        raise click.UsageError(f"two serials given: {serial} and --serial {serial_option}")
    _existing_file(db_path)
    filters: dict[str, Any] = {
        "serial": serial or serial_option,
        "station": station,
        "kind": kind,
        "since": since,
        "until": until,
        "verdict": verdict,
    }
    with station_db(db_path) as db:
        records = db.records(**filters)
        where = _where(db)
    if fmt != "table":
        write_or_echo(export_records(records, fmt), out_file)
        return
    console = Console(file=io.StringIO(), width=200, record=True) if out_file else Console()
    if not console.is_terminal:
        console.width = 200  # piped or written: no reason to wrap at 80 columns
    which = f" of {filters['serial']}" if filters["serial"] else ""
    if not records:
        nouns = f"{_NOUNS[kind]}s" if kind else "calibrations, verifications or restores"
        console.print(f"no {nouns}{which} in {where}")
    else:
        console.print(records_table(records, f"{_counts(records)}{which} in {where}"))
    if out_file:
        write_or_echo(console.export_text(), out_file)
