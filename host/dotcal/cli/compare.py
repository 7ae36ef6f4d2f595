"""`dotcal compare A.json B.json`: how far apart two calibrations put the same rays."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click
from rich.console import Console
from rich.table import Table

from dotcal.calibration.crossval import compare
from dotcal.calibration.result_file import load_result
from dotcal.cli.options import json_table_option


@click.command("compare", short_help="Compare two calibrations over the image.")
@click.argument("first", metavar="A.json", type=click.Path(dir_okay=False))
@click.argument("second", metavar="B.json", type=click.Path(dir_okay=False))
@click.option(
    "--plot",
    "plot_file",
    type=click.Path(dir_okay=False),
    default=None,
    help="Write a PNG map of the difference over the image (plain, and with the rotation removed).",
)
@click.option(
    "--step",
    type=click.IntRange(1, 256),
    default=16,
    show_default=True,
    help="Grid spacing of the comparison, px.",
)
@json_table_option
def compare_command(first: str, second: str, plot_file: str | None, step: int, as_json: bool) -> None:
    """Compare two calibration results (from `dotcal calibrate --out`) of the same camera mode.

    For every pixel of a grid over A's image, A's ray is projected by B's model: the
    distance is their difference there, plain and after removing the best small rotation
    of the camera frame (which every pose absorbs). Set beside it is the difference their
    reported uncertainties predict for two independent calibrations, sqrt(uA^2 + uB^2):
    two calibrations of one camera from disjoint views should differ by about that
    (ratio near 1); far more means one of them, or their uncertainty, is wrong.

    Example: dotcal compare monday.json friday.json --plot drift.png
    """
    a, b = load_result(first), load_result(second)
    out = compare(a, b, step)
    out["files"] = [first, second]
    if plot_file:
        from dotcal.report.maps import plot_difference

        names = (Path(first).name, Path(second).name)
        plot_difference(Path(plot_file), a["camera"], b["camera"], names, step)
        out["plot"] = plot_file
    if as_json:
        click.echo(json.dumps(out, indent=1))
    else:
        _print(Console(), out)


def _print(console: Console, r: dict[str, Any]) -> None:
    d, p = r["difference_px"], r["predicted_px"]
    t = Table(title=f"{Path(r['files'][1]).name} against {Path(r['files'][0]).name}")
    for col in ("px", "RMS", "max", "predicted RMS", "ratio"):
        t.add_column(col, justify="right")

    def num(x: Any) -> str:
        return "-" if x is None else f"{x:.4f}"

    t.add_row("plain", num(d["rms_px"]), num(d["max_px"]), num(p.get("rms")), num(r.get("ratio_plain")))
    t.add_row(
        "rotation removed",
        num(d["rms_rotation_compensated_px"]),
        num(d["max_rotation_compensated_px"]),
        num(p.get("rms_rotation_compensated")),
        num(r.get("ratio")),
    )
    console.print(t)
    console.print(f"removed rotation {d['rotation_deg']:.4f} deg; {d['samples']} pixels compared")
    if r.get("plot"):
        console.print(f"map: {r['plot']}")
