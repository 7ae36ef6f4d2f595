"""`dotcal measure --port PORT`: the camera measures a board on its work plane.

The camera (measure mode) reports each dot's centre and radius in mm on the
work plane, in integer arithmetic. This prints the seed paper's Table 5-1
(object, radius px and mm, centre u v px, centre X Y mm) and the mean
physical error: the distance of each measured centre from the board's
nominal grid, after the grid is placed on the measurements by the best
rigid motion in the plane (the board may lie anywhere on it).
"""

from __future__ import annotations

import json
from typing import Any

import click
from rich import box
from rich.console import Console
from rich.table import Table

from dotcal.cli.options import answer_timeout_option, json_table_option, port_option
from dotcal.device.measure import measure


def _print(console: Console, r: dict[str, Any]) -> None:
    t = Table(
        box=box.SIMPLE_HEAD, title=f"measure mode, {r['port']}, frame {r['frame_id']}", title_justify="left"
    )
    for col in ("object", "radius px", "radius mm", "u px", "v px", "X mm", "Y mm", "error mm"):
        t.add_column(col, justify="right")
    for d in r["dots"]:
        t.add_row(
            str(d["object"]),
            f"{d['radius_px']:.4f}",
            f"{d['radius_mm']:.4f}",
            f"{d['u_px']:.4f}",
            f"{d['v_px']:.4f}",
            f"{d['x_mm']:.4f}",
            f"{d['y_mm']:.4f}",
            f"{d['error_mm']:.4f}" if "error_mm" in d else "-",
        )
    console.print(t)
    if "mean_error_mm" in r:
        console.print(f"mean error {r['mean_error_mm']:.4f} mm (max {r['max_error_mm']:.4f} mm)")
    console.print(f"radius standard deviation {r['radius_std_px']:.4f} px, {r['radius_std_mm']:.4f} mm")


@click.command("measure", short_help="Measure dots in mm on the camera's work plane.")
@port_option
@click.option("--target", default=None, help="Board spec, when the camera has none set yet.")
@click.option("--tries", default=3, show_default=True, type=click.IntRange(1, 100), help="Captures to try.")
@json_table_option
@answer_timeout_option
def measure_command(port: str, target: str | None, tries: int, as_json: bool, timeout: float) -> None:
    """Measure the board on the camera's work plane (the seed paper's Table 5-1)."""
    record = measure(port, target, tries, timeout)
    if as_json:
        click.echo(json.dumps(record, indent=2))
    else:
        _print(Console(), record)
