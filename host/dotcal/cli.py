"""The `dotcal` command line. Each subcommand lives in its own module."""

from __future__ import annotations

import click

from dotcal import __version__, _native
from dotcal.cmd_calibrate import calibrate_command
from dotcal.cmd_detect import detect_command
from dotcal.cmd_export import export_command
from dotcal.cmd_history import history_command, station_command
from dotcal.cmd_info import info_command
from dotcal.cmd_measure import measure_command
from dotcal.cmd_provision import provision_command
from dotcal.cmd_read import read_command
from dotcal.cmd_report import report_command
from dotcal.cmd_target import target_command
from dotcal.cmd_verify import verify_command


@click.group(context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(
    __version__,
    prog_name="dotcal",
    message=(
        f"%(prog)s %(version)s (wire protocol {_native.PROTOCOL_VERSION},"
        f" calibration record {_native.CALIB_VERSION})"
    ),
)
def main() -> None:
    """Calibrate smart cameras with dot (circle-grid) boards.

    Targets are written as `dots:COLSxROWS:PITCH[:dDIAMETER][:marker]` or
    `adots:COLSxROWS:PITCH[:dDIAMETER]`, lengths in millimetres.
    """


main.add_command(target_command)
main.add_command(detect_command)
main.add_command(calibrate_command)
main.add_command(export_command)
main.add_command(report_command)
main.add_command(history_command)
main.add_command(info_command)
main.add_command(read_command)
main.add_command(station_command)
main.add_command(measure_command)
main.add_command(verify_command)
main.add_command(provision_command)
