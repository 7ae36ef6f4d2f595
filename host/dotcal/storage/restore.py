"""`dotcal restore`: puts a camera's last accepted calibration back (a replaced
board, a wiped store, a bad flash), from the log of every station.

The record chosen is the one most recently written into the camera with that
serial whose calibration PASSED (or the one with a given sequence). The
camera takes only a sequence above the one it stores: a wiped camera gets
the exact bytes that were flashed; a camera that holds a later record gets
the same calibration re-numbered one above what it holds (the decoded record
re-encoded with that sequence, nothing else changed). The write is read
back (`flash.flash_and_verify`) and logged as a flash of action "restore",
naming the calibration it carries and the flash it was restored from. A
camera that already holds that very record is left alone (nothing is
written, nothing logged), and a camera other than the one named is refused
before anything is written: the camera would refuse a record of another
serial anyway.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from dotcal.device.link import Session
from dotcal.storage.common import StorageError
from dotcal.storage.store import Store


class RestoreError(StorageError):
    """A restore cannot go ahead: the log holds no accepted calibration for the camera,
    or the camera on the port is not the one named."""


@dataclass(frozen=True)
class Restored:
    serial: str
    record: bytes  # what the camera now stores, read back identical
    sequence: int
    crc: str
    source: dict[str, Any]  # the flash it came from (run_uuid, sequence, crc, time_utc, station, ...)
    resequenced: bool  # the camera held a later record: the calibration got a new sequence
    flash_id: int  # 0 when nothing was written
    run_uuid: str  # the restore's key in the log ("" when nothing was written)
    written: bool = True  # False: the camera already held this very record


def choose(store: Store, serial: str, sequence: int | None = None) -> dict[str, Any]:
    """The flash to restore, with its record bytes; StorageError naming what is missing."""
    chosen = store.last_accepted(serial, sequence)
    if chosen is not None:
        return chosen
    which = f" with sequence {sequence}" if sequence is not None else ""
    known = store.flashes(serial)
    if sequence is not None and any(f["sequence"] == sequence for f in known):
        raise RestoreError(f"{serial}: the record with sequence {sequence} in {store.path} was not accepted")
    offline = (
        ""
        if getattr(store, "online", True)
        else " (the plant database is offline: only the spool was searched)"
    )
    raise RestoreError(f"{serial}: no accepted calibration{which} flashed into it in {store.path}{offline}")


def restore(
    session: Session,
    store: Store,
    *,
    station: str,
    operator: str | None = None,
    sequence: int | None = None,
    serial: str | None = None,
    key: bytes | None = None,
) -> Restored:
    """Restores the camera on `session` (connected) from `store`; returns what it now
    holds. With `serial`, the camera must be that one (RestoreError otherwise)."""
    from dotcal.device import protocol
    from dotcal.device.flash import flash_and_verify
    from dotcal.storage.common import new_run_uuid

    info = session.hello()
    camera = str(info["serial"])
    if serial is not None and serial != camera:
        raise RestoreError(
            f"{session.port}: the camera there is {camera}, not {serial}; nothing written "
            "(a camera takes only a record of its own serial)"
        )
    serial = camera
    chosen = choose(store, serial, sequence)
    record = chosen["record"]
    held = int(info["calib_sequence"]) if info.get("calib_present") else 0
    same = info.get("calib_present") and int(info.get("calib_crc", 0)) == int(chosen["crc"], 16)
    if same and held == int(chosen["sequence"]):
        return Restored(serial, record, held, chosen["crc"], chosen, False, 0, "", written=False)
    resequenced = int(chosen["sequence"]) <= held
    if resequenced:
        fields = protocol.decode_calib(record)
        fields["sequence"] = held + 1
        record = protocol.encode_calib(fields)
    flash_and_verify(session, record, key)
    run_uuid = new_run_uuid()
    flash_id = store.add_flash(
        record,
        station=station,
        action="restore",
        calibration_uuid=chosen["calibration_uuid"],
        restored_from=chosen["run_uuid"],
        firmware=info.get("firmware_version"),
        operator=operator,
        run_uuid=run_uuid,
    )
    crc = f"{int.from_bytes(record[-4:], 'little'):08x}"
    seq = int.from_bytes(record[12:16], "little")
    return Restored(serial, record, seq, crc, chosen, resequenced, flash_id, run_uuid)
