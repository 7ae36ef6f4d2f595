"""`dotcal station [STATION_ID] [--accept ...]`: a station's default acceptance thresholds."""

from __future__ import annotations

import click

from dotcal.cli.options import db_option, operator_option
from dotcal.storage.station import station_db


@click.command("station", short_help="Show or set a station's acceptance thresholds.")
@click.argument("station_id", required=False)
@db_option
@click.option(
    "--accept",
    "accept_text",
    default=None,
    help="Store these as the station's default thresholds, e.g. 'rms<0.1,fx_std<0.5' "
    "(rms and *_std in px, physical_error_* in mm, views and dots as counts).",
)
@operator_option
def station_command(
    station_id: str | None, db_path: str | None, accept_text: str | None, operator: str
) -> None:
    """Show or set the default acceptance thresholds of a station (all stations without STATION_ID).

    A calibration at the station is judged by these unless it is given --accept.

    Example: dotcal station line1-st3 --accept 'rms<0.1,fx_std<0.5,views>=12'
    """
    from dotcal.calibration.accept import known_metrics_text

    if accept_text is not None and not station_id:
        raise click.UsageError("--accept needs the STATION_ID it is for")
    with station_db(db_path) as db:
        if accept_text is not None:
            text = db.set_station_thresholds(station_id or "", accept_text, operator=operator)
            click.echo(f"{station_id}: {text or '(no thresholds)'}")
            return
        stations = db.stations()
    if station_id:
        if station_id not in stations:
            raise click.ClickException(
                f"station {station_id!r} has no thresholds; set them with "
                f"dotcal station {station_id} --accept '...' (metrics: {known_metrics_text()})"
            )
        click.echo(f"{station_id}: {stations[station_id] or '(no thresholds)'}")
        return
    if not stations:
        click.echo("no station thresholds stored")
    for name, text in sorted(stations.items()):
        click.echo(f"{name}: {text or '(no thresholds)'}")
