"""Options that several camera commands share, defined once so their names,
defaults and help stay the same everywhere."""

from __future__ import annotations

from pathlib import Path

import click

from dotcal.storage.station import default_db_path

port_option = click.option("--port", required=True, help="Serial device or pyserial URL of the camera.")
answer_timeout_option = click.option(
    "--timeout", default=3.0, show_default=True, help="Seconds to wait for each answer."
)
json_table_option = click.option("--json", "as_json", is_flag=True, help="Print JSON instead of a table.")

DB_HELP = f"Station database (SQLite file). Default: {default_db_path()}."

#: The station log file: calibrate and verify write to it, history and station read it.
db_option = click.option("--db", "db_path", type=click.Path(dir_okay=False), default=None, help=DB_HELP)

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
