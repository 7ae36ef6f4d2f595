"""`dotcal info --port PORT`: who the camera is, what it stores, how fast it runs."""

from __future__ import annotations

import json
from typing import Any

import click
from rich import box
from rich.console import Console
from rich.table import Table

from dotcal.cli_options import answer_timeout_option, json_table_option, port_option
from dotcal.link import LinkError, Session
from dotcal.protocol import Capability


def camera_info(port: str, timeout: float) -> dict[str, Any]:
    """INFO and STATS of the camera on port, as one JSON-ready dict."""
    with Session(port, timeout=timeout) as s:
        info = s.hello()
        stats = s.stats()
    caps = Capability(info["capabilities"])
    return {
        "port": port,
        "serial": info["serial"],
        "firmware_version": info["firmware_version"],
        "protocol_version": info["protocol_version"],
        "board": info["board"],
        "sensor": info["sensor"],
        "width": info["width"],
        "height": info["height"],
        "max_fps": info["max_rate_mfps"] / 1000.0,
        "capabilities": [c.name.lower() for c in Capability if c in caps],
        "calibration": {
            "present": bool(info["calib_present"]),
            "sequence": info["calib_sequence"] if info["calib_present"] else None,
            "crc": f"{info['calib_crc']:08x}" if info["calib_present"] else None,
        },
        "stats": {
            "frames": stats["frames"],
            "dropped": stats["dropped"],
            "fps": stats["rate_mfps"] / 1000.0,
            "detect_mean_ms": stats["detect_mean_us"] / 1000.0,
            "detect_max_ms": stats["detect_max_us"] / 1000.0,
            "uptime_s": stats["uptime_ms"] / 1000.0,
            "link": dict(stats["link"]),
        },
    }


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
    try:
        record = camera_info(port, timeout)
    except LinkError as exc:
        raise click.ClickException(str(exc)) from None
    if as_json:
        click.echo(json.dumps(record, indent=2))
    else:
        _print(Console(), record)
