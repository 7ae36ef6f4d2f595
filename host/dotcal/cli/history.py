"""`dotcal history`: the station log's records (calibrations and verifications), as a table, CSV or JSON."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

import click
from rich.console import Console
from rich.table import Table

from dotcal.cli.options import DB_HELP, db_option, write_or_echo
from dotcal.storage.station import KINDS, RECORD_FIELDS, default_db_path, station_db

__all__ = ["DB_HELP", "history_command", "records_csv", "records_table"]


def records_csv(records: list[dict[str, Any]]) -> str:
    """One row per record; list and dict fields as JSON text in their cell."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=RECORD_FIELDS, lineterminator="\n")
    writer.writeheader()
    for rec in records:
        writer.writerow(
            {
                k: json.dumps(v) if isinstance(v, list | dict) else ("" if v is None else v)
                for k, v in rec.items()
            }
        )
    return buf.getvalue()


def _cell(x: Any, digits: int = 3) -> str:
    if x is None:
        return "-"
    return f"{x:.{digits}f}" if isinstance(x, float) else str(x)


def _calibration_cell(r: dict[str, Any]) -> str:
    """A verification names the stored calibration it checked: its sequence and CRC."""
    if r["kind"] != "verify":
        return "-"
    return f"{r['calib_sequence']} ({r['calib_crc']})"


def _counts(records: list[dict[str, Any]]) -> str:
    """'3 calibration(s), 1 verification(s)': the kinds there are."""
    nouns = {"calibrate": "calibration", "verify": "verification"}
    counts = {k: sum(1 for r in records if r["kind"] == k) for k in KINDS}
    return ", ".join(f"{n} {nouns[k]}(s)" for k, n in counts.items() if n)


def records_table(records: list[dict[str, Any]], title: str) -> Table:
    """fx..cy are a calibration's result, or the stored calibration a verification checked;
    RMS is the solve's residual, or the verification's reprojection error."""
    t = Table(title=title)
    for name, justify in (
        ("time (UTC)", "left"),
        ("kind", "left"),
        ("serial", "left"),
        ("station", "left"),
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
        t.add_column(name, justify=justify, no_wrap=name in ("time (UTC)", "kind", "serial", "result"))  # type: ignore[arg-type]
    for r in records:
        std = r["std"]
        colour = "green" if r["result"] == "PASS" else "red"
        verify = r["kind"] == "verify"
        t.add_row(
            r["time_utc"],
            r["kind"],
            r["serial"],
            r["station"],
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


@click.command("history", short_help="List the station log's calibrations and verifications.")
@click.argument("serial", required=False)
@db_option
@click.option("--station", default=None, help="Only the records of this station id.")
@click.option(
    "--kind",
    type=click.Choice(KINDS),
    default=None,
    help="Only calibrations (dotcal calibrate) or only verifications (dotcal verify); default both.",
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
    db_path: str | None,
    station: str | None,
    kind: str | None,
    fmt: str,
    out_file: str | None,
) -> None:
    """List the station log's records, oldest first: all, or those of camera SERIAL.

    A record is a calibration (kind "calibrate") or a check of a stored
    calibration (kind "verify": the sequence and CRC it checked, its RMS in px
    and mean error in mm on the board plane).

    \b
    Examples:
      dotcal history CAM0042 --format csv --out cam0042.csv
      dotcal history --kind verify --station line1-st3
    """
    if db_path is not None and not Path(db_path).exists():
        raise click.ClickException(f"{db_path}: no such station database (check --db)")
    if db_path is None and not default_db_path().exists():
        # Listing must not create the log; the first calibration does.
        raise click.ClickException(
            f"no station database at {default_db_path()} yet (or choose one with --db)"
        )
    with station_db(db_path) as db:
        records = db.records(serial, station, kind)
        where = db.path
    if fmt == "json":
        text = json.dumps(records, indent=1) + "\n"
    elif fmt == "csv":
        text = records_csv(records)
    else:
        console = Console(file=io.StringIO(), width=200, record=True) if out_file else Console()
        if not console.is_terminal:
            console.width = 200  # piped or written: no reason to wrap at 80 columns
        which = f" of {serial}" if serial else ""
        if not records:
            nouns = {"calibrate": "calibrations", "verify": "verifications"}
            console.print(f"no {nouns.get(kind or '', 'calibrations or verifications')}{which} in {where}")
        else:
            console.print(records_table(records, f"{_counts(records)}{which} in {where}"))
        if not out_file:
            return
        text = console.export_text()
    write_or_echo(text, out_file)
