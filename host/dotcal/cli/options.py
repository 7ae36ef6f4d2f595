"""Options that several camera commands share, defined once so their names,
defaults and help stay the same everywhere."""

from __future__ import annotations

import getpass
from pathlib import Path

import click

from dotcal.device.ports import DEFAULT_USB_ID, discover_ports
from dotcal.storage.station import default_db_path

port_option = click.option("--port", required=True, help="Serial device or pyserial URL of the camera.")
answer_timeout_option = click.option(
    "--timeout", default=3.0, show_default=True, help="Seconds to wait for each answer."
)
json_table_option = click.option("--json", "as_json", is_flag=True, help="Print JSON instead of a table.")

DB_HELP = (
    "The station log: a file path or sqlite:///FILE (this station's own; default "
    f"{default_db_path()}), or postgresql://USER@HOST[:PORT]/DBNAME[?sslmode=...] (the plant's, "
    "shared by every station; password from ~/.pgpass or PGPASSWORD rather than the URL). "
    "Unreachable, runs go into a local spool that `dotcal sync` pushes."
)

#: Where the log is (a file or a database URL): calibrate, verify and restore write to it,
#: history and station read it, sync pushes into it.
db_option = click.option("--db", "db_path", envvar="DOTCAL_DB", show_envvar=True, default=None, help=DB_HELP)


def login_name() -> str:
    """Whoever is logged in: the operator when none is named."""
    try:
        return getpass.getuser()
    except (KeyError, OSError):  # no user name in the environment and no passwd entry
        return "unknown"


#: Who runs the command, as the log keeps it next to each calibration, verification and restore.
operator_option = click.option(
    "--operator",
    envvar="DOTCAL_OPERATOR",
    show_envvar=True,
    default=login_name,
    show_default="the login name",
    help="Who runs this, as the station log records it with the run.",
)

#: The station a camera command runs at: its stored thresholds apply and the run is logged under it.
station_option = click.option(
    "--station",
    default="default",
    show_default=True,
    help="Station id: its stored thresholds apply (unless --accept) and the run is logged under it.",
)


def write_or_echo(text: str, out_file: str | None) -> None:
    """text into --out's file, or on stdout without one; a file that cannot be
    written is a clean error naming it."""
    if not out_file:
        click.echo(text, nl=False)
        return
    try:
        Path(out_file).write_text(text)
    except OSError as exc:
        raise click.ClickException(f"{out_file}: cannot write: {exc.strerror or exc}") from exc


target_option = click.option(
    "--target", required=True, help="Target spec, e.g. dots:8x6:24:d9.6 (lengths in mm)."
)

#: --all's cameras: the serial ports of this USB id.
usb_id_option = click.option(
    "--usb-id",
    envvar="DOTCAL_USB_ID",
    default=DEFAULT_USB_ID,
    show_default=True,
    help="USB VID:PID (hex) that --all looks for; also read from $DOTCAL_USB_ID.",
)

#: How many still frames a live view averages (calibrate --port, ui).
average_option = click.option(
    "--average",
    "average_frames",
    type=click.IntRange(1, 100),
    default=8,
    show_default=True,
    help="With --port: still frames averaged into each view (the board held still); "
    "N frames have 1/sqrt(N) of one frame's detector noise. 1 takes single frames.",
)


def cameras_given(ports: tuple[str, ...], all_ports: bool, usb_id: str) -> tuple[str, ...]:
    """The cameras a command is given: its --port values, or with --all every attached one."""
    if all_ports:
        if ports:
            raise click.UsageError("give --port or --all, not both")
        try:
            ports = tuple(discover_ports(usb_id))
        except ValueError as exc:
            raise click.BadParameter(str(exc), param_hint="--usb-id") from exc
        if not ports:
            raise click.ClickException(
                f"--all: no serial port with USB id {usb_id} is attached; plug the cameras in, check "
                "`python -m serial.tools.list_ports -v`, or give --usb-id / --port"
            )
    if len(set(ports)) != len(ports):
        raise click.UsageError("the same --port is given twice")
    return ports
