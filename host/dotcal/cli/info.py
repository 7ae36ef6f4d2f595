"""`dotcal info --port PORT`: who the camera is, what it stores, how fast it runs."""

from __future__ import annotations

import json
from typing import Any

import click
from rich import box
from rich.console import Console
from rich.table import Table

from dotcal.cli.options import answer_timeout_option, json_table_option, port_option
from dotcal.device.queries import camera_info


def _print(console: Console, r: dict[str, Any]) -> None:
    t = Table(box=box.SIMPLE, show_header=False, title=f"camera on {r['port']}", title_justify="left")
    t.add_column("field", style="bold")
    t.add_column("value")
    t.add_row("serial", r["serial"])
    t.add_row("firmware", f"{r['firmware_version']} (protocol {r['protocol_version']})")
    t.add_row("board", r["board"])
    t.add_row("sensor", f"{r['sensor']}, {r['width']}x{r['height']}, up to {r['max_fps']:.1f} fps")
    t.add_row("capabilities", ", ".join(r["capabilities"]) or "-")
    c = r["calibration"]
    t.add_row("calibration", f"sequence {c['sequence']}, CRC {c['crc']}" if c["present"] else "none stored")
    s = r["stats"]
    t.add_row("frame rate", f"{s['fps']:.2f} fps (last stream)" if s["frames"] else "no frames yet")
    t.add_row("frames", f"{s['frames']} detected, {s['dropped']} dropped")
    t.add_row("detection", f"mean {s['detect_mean_ms']:.1f} ms, max {s['detect_max_ms']:.1f} ms")
    link = s["link"]
    errors = sum(v for k, v in link.items() if k != "frames")
    t.add_row("link", f"{link['frames']} commands received, {errors} bad frames")
    t.add_row("uptime", f"{s['uptime_s']:.1f} s")
    console.print(t)


@click.command("info", short_help="Show a camera's identity, calibration and frame rate.")
@port_option
@json_table_option
@answer_timeout_option
def info_command(port: str, as_json: bool, timeout: float) -> None:
    """Show a camera's identity, stored calibration and frame rate."""
    record = camera_info(port, timeout)
    if as_json:
        click.echo(json.dumps(record, indent=2))
    else:
        _print(Console(), record)
