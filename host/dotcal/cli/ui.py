"""`dotcal ui --port PORT [--port PORT ...] --target SPEC`: the calibration station in the browser."""

from __future__ import annotations

import asyncio
import secrets
import signal
import sys
import webbrowser
from pathlib import Path
from typing import TYPE_CHECKING

import click

from dotcal.calibration.accept import AcceptError, parse_accept
from dotcal.cli.options import (
    average_option,
    cameras_given,
    db_option,
    operator_option,
    station_option,
    target_option,
    usb_id_option,
)
from dotcal.device.preview import PreviewError, PreviewSettings
from dotcal.storage.station import StationLog

if TYPE_CHECKING:
    from dotcal.ui.server import Station

DEFAULT_HTTP_PORT = 8620


@click.command("ui", short_help="The calibration station in the browser: live previews, guidance, flash.")
@click.option(
    "--port", "ports", multiple=True, help="A camera's serial port or pyserial URL; repeat for several."
)
@click.option("--all", "all_ports", is_flag=True, help="Every attached dotcal camera (USB VID:PID --usb-id).")
@usb_id_option
@target_option
@click.option(
    "--views", type=click.IntRange(3, 200), default=20, show_default=True, help="Views to aim for per camera."
)
@average_option
@station_option
@click.option(
    "--accept",
    "accept_text",
    default=None,
    help="Thresholds that decide PASS/FAIL, e.g. 'rms<0.1,fx_std<0.5' (default: the station's stored ones).",
)
@db_option
@operator_option
@click.option(
    "--address",
    default="127.0.0.1",
    show_default=True,
    help="Address to listen on. Anything but the loopback needs --token.",
)
@click.option(
    "--http-port",
    type=click.IntRange(0, 65535),
    default=DEFAULT_HTTP_PORT,
    show_default=True,
    help="TCP port (0: any free one).",
)
@click.option(
    "--token",
    default=None,
    help="A secret every request must carry (the printed address includes it); 'new' makes one.",
)
@click.option("--no-browser", is_flag=True, help="Only print the address; do not open a browser.")
@click.option(
    "--preview-width", type=int, default=None, help="Widest preview, px (default: 640 on USB, 160 on a UART)."
)
@click.option(
    "--preview-rate", type=float, default=None, help="Previews per second (default: 5 on USB, 1 on a UART)."
)
@click.option(
    "--report-dir",
    type=click.Path(file_okay=False),
    default="dotcal-station",
    show_default=True,
    help="Where each calibration's report (figures and HTML) is written.",
)
def ui_command(
    ports: tuple[str, ...],
    all_ports: bool,
    usb_id: str,
    target: str,
    views: int,
    average_frames: int,
    station: str,
    accept_text: str | None,
    db_path: str | None,
    operator: str,
    address: str,
    http_port: int,
    token: str | None,
    no_browser: bool,
    preview_width: int | None,
    preview_rate: float | None,
    report_dir: str,
) -> None:
    """Serve the calibration station to a browser: one panel per camera with its live
    preview, the dots it detects, where to put the board next, the views captured; then
    Calibrate (the solve runs in the background), the results with the report's figures,
    Accept and Flash (asked again in the page; the flash is read back and shown as such),
    Verify, and the station's history and thresholds.

    The page works without internet. It is served on 127.0.0.1 only, unless --address
    says otherwise; then --token is required, and the printed address carries it.

    Example: dotcal ui --port /dev/ttyACM0 --port /dev/ttyACM1 --target dots:8x6:24:d9.6
    """
    from dotcal import _native
    from dotcal.ui.camera import StationJob
    from dotcal.ui.server import LOG_CONNECTIONS, Station

    ports = cameras_given(ports, all_ports, usb_id)
    if not ports:
        raise click.UsageError("give a camera: --port PORT (repeat for several) or --all")
    _native.parse_target(target)  # a bad spec is refused here, not in every panel
    if accept_text is not None:
        try:
            parse_accept(accept_text)
        except AcceptError as exc:
            raise click.BadParameter(str(exc), param_hint="--accept") from exc
    width, rate_mfps = _preview_settings(preview_width, preview_rate)
    if token == "new":
        token = secrets.token_urlsafe(18)
    job = StationJob(
        target=target,
        views=views,
        log=StationLog(station, accept_text, db_path, operator, connections=LOG_CONNECTIONS),
        report_dir=Path(report_dir),
        average_frames=average_frames,
        preview_width=width,
        preview_rate_mfps=rate_mfps,
    )
    try:
        station_app = Station(ports, job, host=address, token=token)
    except ValueError as exc:
        raise click.UsageError(str(exc)) from exc
    with job.log.open():  # one store for the station's life, its migrations checked once, here
        asyncio.run(_run(station_app, http_port, not no_browser))


def _preview_settings(width: int | None, rate: float | None) -> tuple[int | None, int | None]:
    """--preview-width and --preview-rate (mfps), checked against the protocol's limits; the
    one not given stays each port's default."""
    rate_mfps = None if rate is None else round(1000 * rate)
    try:
        PreviewSettings(640 if width is None else width, 5000 if rate_mfps is None else rate_mfps)
    except PreviewError as exc:
        raise click.BadParameter(str(exc)) from exc
    return width, rate_mfps


async def _run(station: Station, http_port: int, open_browser: bool) -> None:
    from dotcal.ui.server import serve

    try:
        runner = await serve(station, http_port)
    except OSError as exc:
        raise click.ClickException(
            f"cannot listen on {station.host}:{http_port}: {exc.strerror or exc} "
            "(another dotcal ui running? choose --http-port)"
        ) from exc
    host = f"[{station.host}]" if ":" in station.host else station.host
    url = f"http://{host}:{station.port}/" + (f"?token={station.token}" if station.token else "")
    click.echo(f"dotcal ui: {url}  ({len(station.panels)} camera(s); Ctrl-C stops)")
    sys.stdout.flush()
    if open_browser:
        webbrowser.open(url)
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    try:
        await stop.wait()
    finally:
        await runner.cleanup()
    click.echo("dotcal ui: stopped")
