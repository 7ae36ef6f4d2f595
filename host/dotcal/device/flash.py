"""Writing a calibration record into a camera, proven by reading it back."""

from __future__ import annotations

from typing import Any

from dotcal.device import protocol, station_key
from dotcal.device.link import LinkError, Session


def flash_and_verify(session: Session, record: bytes, key: bytes | None = None) -> dict[str, Any]:
    """WRITE_CALIB, then READ_CALIB: the CRC the camera acknowledged and the
    record it returns must both be the ones sent. Returns the decoded record.
    The write is signed with `key`, or with the key file named by
    DOTCAL_STATION_KEY_FILE, when either is given (station_key.py)."""
    key = key if key is not None else station_key.key_from_env()
    tag = station_key.sign_record(key, record) if key else b""
    crc = session.write_calib(record, auth_tag=tag)
    expected = int.from_bytes(record[-4:], "little")
    if crc != expected:
        raise LinkError(f"{session.port}: the camera stored CRC {crc:08x}, expected {expected:08x}")
    back = bytes(session.read_calib()["record"])
    if back != record:
        raise LinkError(f"{session.port}: the calibration read back differs from the one written")
    return protocol.decode_calib(back)
