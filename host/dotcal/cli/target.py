"""`dotcal target`: check a target spec and show the board it describes."""

from __future__ import annotations

import json

import click
from rich.console import Console
from rich.table import Table

from dotcal import _native


@click.command("target", short_help="Check a target spec and show its board.")
@click.argument("spec")
@click.option("--json", "as_json", is_flag=True, help="Print the board and its dot positions (mm) as JSON.")
def target_command(spec: str, as_json: bool) -> None:
    """Check a target SPEC and print the board it describes."""
    try:
        board = _native.parse_target(spec)
    except ValueError as exc:
        raise click.UsageError(str(exc)) from exc
    points = _native.target_object_points(spec)
    if as_json:
        board["dots"] = [{"row": r, "col": c, "x_mm": x, "y_mm": y} for r, c, x, y in points]
        click.echo(json.dumps(board))
        return
    table = Table(title=f"target {board['spec']}", show_header=False)
    layout = "asymmetric (OpenCV layout)" if board["kind"] == "adots" else "symmetric"
    table.add_row("layout", layout)
    table.add_row("dots", f"{board['cols']} per row x {board['rows']} rows = {len(points)}")
    table.add_row("pitch", f"{board['pitch_mm']:g} mm")
    diameter = board["diameter_mm"]
    table.add_row("dot diameter", "not given" if diameter is None else f"{diameter:g} mm")
    table.add_row("orientation marker", "yes, at row 0 col 0" if board["marker"] else "no")
    width = max(x for _, _, x, _ in points)
    height = max(y for _, _, _, y in points)
    table.add_row("centre span", f"{width:g} x {height:g} mm")
    Console().print(table)
