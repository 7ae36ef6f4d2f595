"""`dotcal read --port PORT`: the calibration stored in the camera."""

from __future__ import annotations

import json
from typing import Any

import click
from rich import box
from rich.console import Console
from rich.table import Table

from dotcal import protocol
from dotcal.cli_options import answer_timeout_option, json_table_option, port_option
from dotcal.link import LinkError, NakError, Session
from dotcal.protocol import NakCode


def read_calibration(port: str, timeout: float) -> dict[str, Any] | None:
    """The stored record decoded (plus slot, crc and length), None when none is stored."""
    with Session(port, timeout=timeout) as s:
        try:
            answer = s.read_calib()
        except NakError as exc:
            if exc.code == NakCode.NO_CALIB:
                return None
            raise
    record: bytes = answer["record"]
    calib = protocol.decode_calib(record)
    calib["crc"] = f"{calib['crc']:08x}"
    calib["slot"] = "AB"[answer["slot"]]
    calib["record_bytes"] = len(record)
    if calib.get("table"):
        t = calib["table"]
        calib["table"] = {k: t[k] for k in ("step_px", "nodes_x", "nodes_y")}
    return calib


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
    try:
        calib = read_calibration(port, timeout)
    except LinkError as exc:
        raise click.ClickException(str(exc)) from None
    if calib is None:
        if as_json:
            click.echo(json.dumps({"port": port, "calibration": None}))
            return
        raise click.ClickException(f"{port}: no calibration stored in the camera")
    if as_json:
        click.echo(json.dumps({"port": port, "calibration": calib}, indent=2))
    else:
        _print(Console(), port, calib)
