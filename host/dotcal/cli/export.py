"""`dotcal export`: a saved calibration in OpenCV, ROS, mrcal or plain JSON form."""

from __future__ import annotations

from pathlib import Path

import click

from dotcal.calibration.result_file import load_result
from dotcal.cli.options import write_or_echo
from dotcal.report.export import FORMATS, export_text


@click.command("export", short_help="Export a result as OpenCV, ROS, mrcal or JSON.")
@click.argument("calib_file", metavar="CALIB.json", type=click.Path(dir_okay=False))
@click.option(
    "--format",
    "fmt",
    type=click.Choice(FORMATS),
    required=True,
    help="opencv: cv2.FileStorage YAML; ros: camera_info YAML (plumb_bob or rational_polynomial); "
    "mrcal: .cameramodel (LENSMODEL_OPENCV5/8); json: the camera alone. Focal lengths and centre in px.",
)
@click.option(
    "--out",
    "out_file",
    type=click.Path(dir_okay=False),
    help="Write to this file instead of standard output.",
)
@click.option(
    "--camera-name",
    default=None,
    help="Camera name for the ROS export (letters, digits, _); default: the result's serial, else dotcal.",
)
def export_command(calib_file: str, fmt: str, out_file: str | None, camera_name: str | None) -> None:
    """Export a calibration result file (written by `dotcal calibrate --out`).

    Example: dotcal export cal.json --format ros --out camera.yaml
    """
    if out_file and Path(out_file).resolve() == Path(calib_file).resolve():
        raise click.BadParameter("would overwrite the calibration file it reads", param_hint="--out")
    write_or_echo(export_text(load_result(calib_file), fmt, camera_name), out_file)
