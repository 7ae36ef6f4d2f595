"""The `dotcal` command line: one small module per command, which parses its
options and prints; the work is done by the domain packages (calibration, device,
live, report, storage), which the demo and other front ends call too.

Errors are handled here, once: a DotcalError (or an OSError naming a file, or a
ValueError from the native module's input checks) becomes one line on stderr
and exit status 1; anything else is a defect and keeps its traceback.
"""

from __future__ import annotations

from typing import Any

import click

from dotcal import __version__, _native
from dotcal.cli.calibrate import calibrate_command
from dotcal.cli.compare import compare_command
from dotcal.cli.detect import detect_command
from dotcal.cli.export import export_command
from dotcal.cli.history import history_command
from dotcal.cli.info import info_command
from dotcal.cli.measure import measure_command
from dotcal.cli.provision import provision_command
from dotcal.cli.read import read_command
from dotcal.cli.report import report_command
from dotcal.cli.restore import restore_command
from dotcal.cli.station import station_command
from dotcal.cli.sync import sync_command
from dotcal.cli.target import target_command
from dotcal.cli.ui import ui_command
from dotcal.cli.verify import verify_command
from dotcal.errors import DotcalError


class _Dotcal(click.Group):
    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except (DotcalError, ValueError) as exc:
            raise click.ClickException(str(exc)) from exc
        except OSError as exc:
            where = f"{exc.filename}: " if exc.filename else ""
            raise click.ClickException(f"{where}{exc.strerror or exc}") from exc


@click.group(cls=_Dotcal, context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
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

    Every calibration, flash, verification and restore is kept in the station
    log (--db or DOTCAL_DB): this station's SQLite file by default, or the
    plant's PostgreSQL database (postgresql://...), which every station shares
    and which `history --serial` reads across stations. While the plant
    database cannot be reached, runs go into a local spool; `sync` pushes it.
    """


main.add_command(target_command)
main.add_command(detect_command)
main.add_command(calibrate_command)
main.add_command(export_command)
main.add_command(report_command)
main.add_command(compare_command)
main.add_command(history_command)
main.add_command(info_command)
main.add_command(read_command)
main.add_command(station_command)
main.add_command(measure_command)
main.add_command(verify_command)
main.add_command(provision_command)
main.add_command(restore_command)
main.add_command(sync_command)
main.add_command(ui_command)
