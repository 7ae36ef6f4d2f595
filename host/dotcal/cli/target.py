"""`dotcal target`: check a target spec, show the board it describes, write it for printing."""

from __future__ import annotations

import json

import click
from rich.console import Console
from rich.table import Table

from dotcal.report.board import board_dots, write_pdf, write_svg


@click.command("target", short_help="Check a target spec, show its board, write it for printing.")
@click.argument("spec")
@click.option(
    "--json",
    "as_json",
    is_flag=True,
    help="Print the board as JSON: kind, cols, rows, pitch_mm, diameter_mm, marker, coded, spec, and "
    "dots, one per dot in row-major order with row, col, x_mm, y_mm (centre on the board from dot "
    "(0, 0), X along a row), diameter_mm (as printed) and big (a coded board's big dots).",
)
@click.option(
    "--svg",
    "svg_path",
    type=click.Path(dir_okay=False, writable=True),
    help="Write the board to this SVG file at true scale (millimetre units, exact circles).",
)
@click.option(
    "--pdf",
    "pdf_path",
    type=click.Path(dir_okay=False, writable=True),
    help="Write the board to this one-page PDF file at true scale (page size = the board's).",
)
def target_command(spec: str, as_json: bool, svg_path: str | None, pdf_path: str | None) -> None:
    """Check a target SPEC and print the board it describes.

    SPEC is dots:COLSxROWS:PITCH[:dDIAMETER][:marker] (symmetric grid),
    dots:COLSxROWS:PITCH:dDIAMETER:coded (coded board: big dots of 1.5x DIAMETER
    let the camera locate any part of it; at most 30x20 or 20x30) or
    adots:COLSxROWS:PITCH[:dDIAMETER] (OpenCV's asymmetric grid), lengths in mm.

    --svg and --pdf write a printable board: the dots, one pitch of blank paper
    beyond their rims, the spec and a 100 mm scale bar. Print it at 100 % (no
    "fit to page") and measure the scale bar: it must be 100 mm long. A spec
    without dDIAMETER is drawn with dots half the pitch across; a marker board's
    dot (0, 0) at 1.6x the diameter (at most 0.9x the pitch).
    """
    try:
        board, dots = board_dots(spec)
    except ValueError as exc:
        raise click.UsageError(str(exc)) from exc
    for path, write in ((svg_path, write_svg), (pdf_path, write_pdf)):
        if path is not None:
            lay = write(spec, path)
            if not as_json:
                click.echo(
                    f"wrote {path}: {lay.width_mm:.1f} x {lay.height_mm:.1f} mm, print at 100 %", err=True
                )
    if as_json:
        board["dots"] = [
            {
                "row": d.row,
                "col": d.col,
                "x_mm": d.x_mm,
                "y_mm": d.y_mm,
                "diameter_mm": d.diameter_mm,
                "big": d.big,
            }
            for d in dots
        ]
        click.echo(json.dumps(board))
        return
    table = Table(title=f"target {board['spec']}", show_header=False)
    layout = "asymmetric (OpenCV layout)" if board["kind"] == "adots" else "symmetric"
    if board["coded"]:
        layout += ", coded (big dots locate any 4x4 window)"
    table.add_row("layout", layout)
    table.add_row("dots", f"{board['cols']} per row x {board['rows']} rows = {len(dots)}")
    table.add_row("pitch", f"{board['pitch_mm']:g} mm")
    diameter = board["diameter_mm"]
    table.add_row("dot diameter", "not given" if diameter is None else f"{diameter:g} mm")
    if board["coded"]:
        big = [d for d in dots if d.big]
        table.add_row("big dots", f"{len(big)}, {big[0].diameter_mm:g} mm" if big else "none")
    table.add_row("orientation marker", "yes, at row 0 col 0" if board["marker"] else "no")
    width = max(d.x_mm for d in dots)
    height = max(d.y_mm for d in dots)
    table.add_row("centre span", f"{width:g} x {height:g} mm")
    Console().print(table)
