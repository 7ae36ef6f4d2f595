"""Options that several camera commands share, defined once so their names,
defaults and help stay the same everywhere."""

from __future__ import annotations

import click

port_option = click.option("--port", required=True, help="Serial device or pyserial URL of the camera.")
answer_timeout_option = click.option(
    "--timeout", default=3.0, show_default=True, help="Seconds to wait for each answer."
)
json_table_option = click.option("--json", "as_json", is_flag=True, help="Print JSON instead of a table.")
