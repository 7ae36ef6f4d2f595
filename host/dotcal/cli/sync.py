"""`dotcal sync`: pushes the runs a station spooled while the plant database was
unreachable."""

from __future__ import annotations

from pathlib import Path

import click

from dotcal.cli.options import db_option
from dotcal.storage import sync


@click.command("sync", short_help="Push the runs spooled while the plant database was unreachable.")
@db_option
@click.option(
    "--from",
    "source",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    default=None,
    help="Push this SQLite station log instead of the spool: a station's own log from before it "
    "joined the plant database (migrated first, if it is older).",
)
def sync_command(db_path: str | None, source: Path | None) -> None:
    """Push this station's spool into the plant database (--db postgresql://...).

    While the plant database cannot be reached, every command that logs goes
    on into a local spool and says so once. Any later run that reaches the
    server pushes the spool; this does it now. Each run is stored once, in the
    order it was made, however often a push is repeated. Exits with status 1,
    pushing nothing, while the server still cannot be reached.
    """
    result = sync(db_path, spool=source)
    if not result.spool.exists():
        click.echo(f"nothing to push: this station has no spool for {result.server} ({result.spool})")
        return
    again = f"; {result.already} were there already" if result.already else ""
    click.echo(f"pushed {result.pushed} record(s) from {result.spool} to {result.server}{again}")
