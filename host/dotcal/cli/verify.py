"""`dotcal verify --port PORT --target SPEC`: is the stored calibration still right?"""

from __future__ import annotations

import json
from typing import Any

import click
from rich.console import Console
from rich.table import Table

from dotcal.calibration.accept import AcceptError
from dotcal.cli.options import db_option, operator_option, port_option, station_option
from dotcal.live.verify import DEFAULT_VERIFY_ACCEPT, verify_and_log
from dotcal.storage.station import StationLog


@click.command("verify", short_help="Check a camera's stored calibration against a fresh view of the board.")
@port_option
@click.option("--target", required=True, help="Target spec of the board in view, e.g. dots:8x6:24:d9.6 (mm).")
@click.option(
    "--views",
    type=click.IntRange(1, 20),
    default=1,
    show_default=True,
    help="Still views of the board to judge (move the board between them).",
)
@click.option(
    "--accept",
    "accept_text",
    default=None,
    help="PASS/FAIL thresholds, e.g. 'verify_rms<0.15,verify_mean_mm<0.05' (px, mm); default: the "
    f"station's verify_* thresholds, else {DEFAULT_VERIFY_ACCEPT}.",
)
@station_option
@operator_option
@db_option
@click.option("--timeout", default=60.0, show_default=True, help="Seconds to wait for a still board.")
@click.option("--json", "as_json", is_flag=True, help="Print the JSON result instead of a table.")
def verify_command(
    port: str,
    target: str,
    views: int,
    accept_text: str | None,
    station: str,
    operator: str,
    db_path: str | None,
    timeout: float,
    as_json: bool,
) -> None:
    """Check that the calibration stored in a camera still fits.

    The board's pose is estimated from one still view with the stored model;
    the error that remains, in px on the image and in mm on the board plane,
    is judged PASS or FAIL by the thresholds. Exits with status 1 on FAIL.
    Every run that reaches a verdict is logged in the station log (--db),
    with the station and the operator (`dotcal history --kind verify` lists them).
    """
    try:
        with StationLog(station, None, db_path, operator) as log:
            result = verify_and_log(port, target, views, timeout, accept_text, log)
    except AcceptError as exc:
        raise click.BadParameter(str(exc), param_hint="--accept") from exc
    if as_json:
        click.echo(json.dumps(result, indent=1))
    else:
        _print(Console(), result)
    if not result["acceptance"]["passed"]:
        raise SystemExit(1)


def _print(console: Console, r: dict[str, Any]) -> None:
    c = r["calibration"]
    title = f"verify {r['port']}: camera {r['camera_serial']}, calibration {c['sequence']} ({c['crc']})"
    t = Table(title=title)
    t.add_column("frame", justify="right")
    for col in ("dots", "RMS px", "max px", "mean mm", "max mm", "distance mm", "tilt deg"):
        t.add_column(col, justify="right")
    for v in r["views"]:
        t.add_row(
            str(v["frame_id"]),
            str(v["dots"]),
            f"{v['rms_px']:.4f}",
            f"{v['max_px']:.4f}",
            f"{v['mean_mm']:.4f}",
            f"{v['max_mm']:.4f}",
            f"{v['distance_mm']:.1f}",
            f"{v['tilt_deg']:.1f}",
        )
    console.print(t)
    acc = r["acceptance"]
    if acc["passed"]:
        console.print(f"[green]PASS[/green] ({acc['thresholds']})")
    else:
        console.print("[red]FAIL[/red]: " + "; ".join(acc["failures"]))
