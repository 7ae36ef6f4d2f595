"""`dotcal read --port PORT`: the calibration stored in the camera."""

from __future__ import annotations

import json
from typing import Any

import click
from rich import box
from rich.console import Console
from rich.table import Table

from dotcal.cli.options import answer_timeout_option, json_table_option, port_option
from dotcal.device.queries import read_calibration


def _print(console: Console, port: str, c: dict[str, Any]) -> None:
    t = Table(box=box.SIMPLE, show_header=False, title=f"calibration in {port}", title_justify="left")
    t.add_column("field", style="bold")
    t.add_column("value")
    t.add_row("serial", c["serial"])
    t.add_row("sequence", str(c["sequence"]))
    t.add_row("stored", f"slot {c['slot']}, {c['record_bytes']} bytes, CRC {c['crc']}")
    t.add_row("image", f"{c['width']}x{c['height']}")
    t.add_row("model", c["model"])
    t.add_row("fx, fy", f"{c['fx']:.6f}, {c['fy']:.6f}")
    t.add_row("cx, cy", f"{c['cx']:.6f}, {c['cy']:.6f}")
    t.add_row("skew", f"{c['skew']:.6g}")
    t.add_row("dist", " ".join(f"{k:.8g}" for k in c["dist"]))
    t.add_row("work plane", "stored" if c.get("pose") else "none")
    tab = c.get("table")
    table_text = f"{tab['nodes_x']}x{tab['nodes_y']} nodes, {tab['step_px']} px" if tab else "none"
    t.add_row("undistortion table", table_text)
    console.print(t)


@click.command("read", short_help="Print the calibration stored in a camera.")
@port_option
@json_table_option
@answer_timeout_option
def read_command(port: str, as_json: bool, timeout: float) -> None:
    """Print the calibration stored in a camera."""
    calib = read_calibration(port, timeout)
    if calib is None:
        if as_json:
            click.echo(json.dumps({"port": port, "calibration": None}))
            return
        raise click.ClickException(f"{port}: no calibration stored in the camera")
    if as_json:
        click.echo(json.dumps({"port": port, "calibration": calib}, indent=2))
    else:
        _print(Console(), port, calib)
