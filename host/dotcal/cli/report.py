"""`dotcal report`: remake the HTML report of a saved calibration result."""

from __future__ import annotations

import click

from dotcal.calibration.accept import evaluate, parse_accept
from dotcal.calibration.result_file import load_result


@click.command("report", short_help="Write the HTML report of a saved result.")
@click.argument("calib_file", metavar="CALIB.json", type=click.Path(dir_okay=False))
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False),
    required=True,
    help="Folder for report.html and its PNG plots (created if missing; files in it are replaced).",
)
@click.option(
    "--accept",
    "accept_text",
    default=None,
    help="Thresholds to judge the result by, e.g. 'rms<0.1,fx_std<0.5' (px, mm or counts per metric); "
    "the report then shows PASS or FAIL.",
)
@click.option(
    "--pixel-um",
    type=click.FloatRange(min=0.0, min_open=True),
    default=None,
    help="Pixel pitch of the sensor in micrometres, to state the focal length in mm.",
)
def report_command(calib_file: str, out_dir: str, accept_text: str | None, pixel_um: float | None) -> None:
    """Write the calibration report (HTML and plots) of a result file from `dotcal calibrate --out`.

    Example: dotcal report cal.json --out report/
    """
    from pathlib import Path

    from dotcal.report.html import write_report

    result = load_result(calib_file)
    verdict = evaluate(parse_accept(accept_text), result) if accept_text else None
    try:
        path = write_report(result, Path(out_dir), verdict=verdict, pixel_um=pixel_um)
    except OSError as exc:
        raise click.ClickException(f"{out_dir}: cannot write the report: {exc.strerror or exc}") from exc
    click.echo(str(path))
    if verdict is not None:
        click.echo(verdict.label + "".join(f"\n  {f}" for f in verdict.failures))
