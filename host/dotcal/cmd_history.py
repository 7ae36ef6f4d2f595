"""`dotcal history`: the station log's calibration records, as a table, CSV or JSON."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

import click
from rich.console import Console
from rich.table import Table

from dotcal.station import RECORD_FIELDS, StationError, default_db_path, station_db

DB_HELP = f"Station database (SQLite file). Default: {default_db_path()}."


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


def records_table(records: list[dict[str, Any]], title: str) -> Table:
    t = Table(title=title)
    for name, justify in (
        ("time (UTC)", "left"),
        ("serial", "left"),
        ("station", "left"),
        ("result", "left"),
        ("fx px", "right"),
        ("fy px", "right"),
        ("cx px", "right"),
        ("cy px", "right"),
        ("RMS px", "right"),
        ("views", "right"),
        ("firmware", "left"),
        ("thresholds / failures", "left"),
    ):
        t.add_column(name, justify=justify)  # type: ignore[arg-type]
    for r in records:
        std = r["std"]
        colour = "green" if r["result"] == "PASS" else "red"
        t.add_row(
            r["time_utc"],
            r["serial"],
            r["station"],
            f"[{colour}]{r['result']}[/{colour}]",
            *(
                f"{_cell(r[k], 2)} ± {_cell(std.get(k), 2)}" if std.get(k) else _cell(r[k], 2)
                for k in ("fx", "fy", "cx", "cy")
            ),
            _cell(r["rms_px"], 4),
            _cell(r["views"]),
            _cell(r["firmware"]),
            "; ".join(r["failures"]) or r["thresholds"] or "-",
        )
    return t


@click.command("history")
@click.argument("serial", required=False)
@click.option("--db", "db_path", type=click.Path(dir_okay=False), default=None, help=DB_HELP)
@click.option("--station", default=None, help="Only the records of this station id.")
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
    serial: str | None, db_path: str | None, station: str | None, fmt: str, out_file: str | None
) -> None:
    """List the calibrations in the station log, oldest first: all, or those of camera SERIAL.

    Example: dotcal history CAM0042 --format csv --out cam0042.csv
    """
    if db_path is not None and not Path(db_path).exists():
        raise click.ClickException(f"{db_path}: no such station database (check --db)")
    try:
        with station_db(db_path) as db:
            records = db.records(serial, station)
            where = db.path
    except StationError as exc:
        raise click.ClickException(str(exc)) from exc
    if fmt == "json":
        text = json.dumps(records, indent=1) + "\n"
    elif fmt == "csv":
        text = records_csv(records)
    else:
        console = Console(file=io.StringIO(), width=200, record=True) if out_file else Console()
        which = f" of {serial}" if serial else ""
        if not records:
            console.print(f"no calibrations{which} in {where}")
        else:
            console.print(records_table(records, f"{len(records)} calibration(s){which} in {where}"))
        if not out_file:
            return
        text = console.export_text()
    if out_file:
        try:
            Path(out_file).write_text(text)
        except OSError as exc:
            raise click.ClickException(f"{out_file}: cannot write: {exc.strerror or exc}") from exc
    else:
        click.echo(text, nl=False)
