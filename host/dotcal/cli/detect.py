"""`dotcal detect`: run the camera's dot detector on image files."""

from __future__ import annotations

import json
from typing import Any

import click
from rich import box
from rich.console import Console
from rich.table import Table

from dotcal import _native
from dotcal.calibration.detect import detect_file


def _print_table(console: Console, record: dict[str, Any]) -> None:
    if record["width"] is None:
        console.print(f"[bold]{record['file']}[/bold]: [red]{record['error']}[/red]")
        return
    head = f"{record['file']}  {record['width']}x{record['height']}"
    if record["detect_ms"] is not None:
        head += f"  detect {record['detect_ms']:.2f} ms"
    if not record["found"]:
        console.print(f"[bold]{head}[/bold]: [yellow]{record['error']}[/yellow]")
        return
    table = Table(
        title=f"{head}  {len(record['dots'])} dots{' (part of the board)' if record['partial'] else ''} "
        "(u, v, axes, residual in px; angle in deg)",
        title_justify="left",
        box=box.SIMPLE_HEAD,
    )
    columns = ("row", "col", "u", "v", "major", "minor", "angle", "contrast", "residual")
    for name in columns:
        table.add_column(name, justify="right")
    for d in record["dots"]:
        table.add_row(
            str(d["row"]),
            str(d["col"]),
            f"{d['u']:.3f}",
            f"{d['v']:.3f}",
            f"{d['major']:.2f}",
            f"{d['minor']:.2f}",
            f"{d['angle_deg']:.1f}",
            str(d["contrast"]),
            f"{d['residual']:.4f}",
        )
    console.print(table)


@click.command("detect", short_help="Find and order a board's dots in image files.")
@click.option(
    "--target",
    "target",
    required=True,
    help="The board: dots:COLSxROWS:PITCH[:dDIAMETER][:marker] or adots:COLSxROWS:PITCH[:dDIAMETER], "
    "PITCH and DIAMETER in mm, e.g. dots:10x8:25:d15.",
)
@click.option(
    "--json",
    "as_json",
    is_flag=True,
    help='Print one JSON document {"images": [...]} instead of tables: per image the file, size, '
    "found, partial (part of the board: a coded board's part, or a board with a few dots missing, "
    "placed unambiguously), detect_ms and the dots (u, v, major, minor in px, "
    "angle_deg in degrees), or the error.",
)
@click.option(
    "--polarity",
    type=click.Choice(["any", "dark", "light"]),
    default="any",
    show_default=True,
    help="Dark dots on a light board, light on dark, or decide per image.",
)
@click.argument("images", nargs=-1, required=True, type=click.Path(dir_okay=False))
def detect_command(target: str, as_json: bool, polarity: str, images: tuple[str, ...]) -> None:
    """Find and order the board's dots in PNG, JPEG or PGM images.

    Colour images are converted to grey (BT.601 luma), 16-bit ones to 8 bits.
    (u, v) is the fitted ellipse centre in pixels, the centre of the top-left
    pixel being (0, 0), with no bias correction. Exits with status 1 when an
    image cannot be read or its board is not found.
    """
    try:
        _native.parse_target(target)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--target") from exc
    records = [detect_file(path, target, polarity) for path in images]
    if as_json:
        click.echo(json.dumps({"images": records}))
    else:
        console = Console()
        for record in records:
            _print_table(console, record)
    if not all(r["found"] for r in records):
        raise SystemExit(1)
