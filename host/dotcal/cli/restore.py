"""`dotcal restore --serial X --port P [--sequence N]`: a camera's last accepted
calibration, from the log of every station, written back into it."""

from __future__ import annotations

import json
from typing import Any

import click

from dotcal.cli.options import db_option, operator_option, port_option
from dotcal.device.link import Session
from dotcal.storage.restore import Restored, restore
from dotcal.storage.station import station_db


@click.command(
    "restore", short_help="Write a camera's last accepted calibration back (a replaced or wiped board)."
)
@click.option(
    "--serial",
    required=True,
    help="The camera's serial number; the camera on --port must report it.",
)
@port_option
@click.option(
    "--sequence",
    type=click.IntRange(1, 2**32 - 1),
    default=None,
    help="Restore the accepted record of this sequence number, not the latest accepted one.",
)
@click.option(
    "--station", default="default", show_default=True, help="Station id the restore is logged under."
)
@operator_option
@db_option
@click.option("--json", "as_json", is_flag=True, help="Print the outcome as JSON instead of a line.")
def restore_command(
    serial: str,
    port: str,
    sequence: int | None,
    station: str,
    operator: str,
    db_path: str | None,
    as_json: bool,
) -> None:
    """Write back the calibration camera SERIAL last carried that PASSED its thresholds.

    The record is the one the station log (with a plant database: any
    station's) last saw flashed into that camera and accepted, or the one of
    --sequence. A wiped camera gets the exact bytes that were flashed; one that
    holds a later record gets the same calibration numbered one above it (a
    camera takes only a higher sequence). The write is read back and compared,
    then logged as a restore (`dotcal history --serial SERIAL --kind restore`).
    A camera that already holds that very record is left as it is.

    \b
    Examples:
      dotcal restore --serial CAM0042 --port /dev/ttyACM0 --station line1-st3
      dotcal restore --serial CAM0042 --port /dev/ttyACM0 --sequence 7 --db postgresql://qa@plant-db/dotcal
    """
    with station_db(db_path) as db, Session(port) as session:
        done = restore(session, db, station=station, operator=operator, sequence=sequence, serial=serial)
        where = str(db.path)
    if as_json:
        click.echo(json.dumps(_as_dict(done, port, station, where), indent=1))
        return
    click.echo(_line(done, port, where))


def _origin(done: Restored) -> str:
    src = done.source
    who = f" by {src['operator']}" if src.get("operator") else ""
    return f"the calibration flashed {src['time_utc']} at {src['station']}{who} as sequence {src['sequence']}"


def _line(done: Restored, port: str, where: str) -> str:
    if not done.written:
        return (
            f"{done.serial} on {port} already holds sequence {done.sequence} (CRC {done.crc}), "
            f"{_origin(done)}: nothing written"
        )
    renumbered = f", renumbered above the camera's sequence {done.sequence - 1}" if done.resequenced else ""
    return (
        f"restored {done.serial} on {port}: sequence {done.sequence} (CRC {done.crc}), read back identical; "
        f"{_origin(done)}{renumbered}; logged in {where}"
    )


def _as_dict(done: Restored, port: str, station: str, where: str) -> dict[str, Any]:
    src = done.source
    keys = ("run_uuid", "time_utc", "station", "operator", "action", "sequence", "crc", "calibration_uuid")
    return {
        "serial": done.serial,
        "port": port,
        "written": done.written,
        "sequence": done.sequence,
        "crc": done.crc,
        "record_bytes": len(done.record),
        "resequenced": done.resequenced,
        "restored_from": {k: src.get(k) for k in keys},
        "station_log": (
            {"station": station, "record": done.flash_id, "run_uuid": done.run_uuid, "log": where}
            if done.written
            else None
        ),
    }
