"""`dotcal export`: a saved calibration in OpenCV, ROS, mrcal or plain JSON form."""

from __future__ import annotations

from pathlib import Path

import click

from dotcal.cli_options import write_or_echo
from dotcal.export import FORMATS, ExportError, export_text
from dotcal.result_file import ResultFileError, load_result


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
    try:
        result = load_result(calib_file)
        text = export_text(result, fmt, camera_name)
    except (ResultFileError, ExportError) as exc:
        raise click.ClickException(str(exc)) from exc
    write_or_echo(text, out_file)
