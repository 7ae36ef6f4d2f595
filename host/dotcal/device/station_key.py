"""The station key: an HMAC-SHA-256 key shared by a camera and the stations
allowed to write its calibration (common/PROTOCOL.md, "Station key").

A key file holds the key as hex text (32..128 hex digits, i.e. 16..64 bytes;
whitespace ignored). ``DOTCAL_STATION_KEY_FILE`` names the key file that
``flash_and_verify`` signs WRITE_CALIB with when no key is given."""

from __future__ import annotations

import hashlib
import hmac
import os
import secrets
from pathlib import Path

from dotcal.errors import DotcalError

KEY_MIN = 16
KEY_MAX = 64
ENV_KEY_FILE = "DOTCAL_STATION_KEY_FILE"
_WRITE_LABEL = b"DCAL-WRITE-CALIB-v1"
_PROVISION_LABEL = b"DCAL-PROVISION-KEY-v1"


class KeyFileError(DotcalError, ValueError):
    """A key file that is missing, unreadable or not a key."""


def read_key_file(path: str | os.PathLike[str]) -> bytes:
    p = Path(path)
    try:
        text = p.read_text(encoding="ascii")
    except (OSError, UnicodeDecodeError) as exc:
        raise KeyFileError(f"{p}: cannot read the station key file: {exc}") from None
    digits = "".join(text.split())
    try:
        key = bytes.fromhex(digits)
    except ValueError:
        raise KeyFileError(f"{p}: a station key file holds hex digits only") from None
    if not KEY_MIN <= len(key) <= KEY_MAX:
        raise KeyFileError(f"{p}: the key has {len(key)} bytes; it must have {KEY_MIN}..{KEY_MAX}")
    return key


def write_new_key_file(path: str | os.PathLike[str], n_bytes: int = 32) -> bytes:
    """Creates a key file with a fresh random key, readable by its owner only."""
    key = secrets.token_bytes(n_bytes)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(key.hex() + "\n")
    return key


def key_from_env() -> bytes | None:
    path = os.environ.get(ENV_KEY_FILE)
    return read_key_file(path) if path else None


def sign_record(key: bytes, record: bytes) -> bytes:
    """WRITE_CALIB's tag: HMAC-SHA-256(key, label || record)."""
    return hmac.new(key, _WRITE_LABEL + record, hashlib.sha256).digest()


def sign_new_key(current: bytes, new: bytes) -> bytes:
    """PROVISION_KEY's tag when a key is already set: by the current key."""
    return hmac.new(current, _PROVISION_LABEL + bytes([len(new)]) + new, hashlib.sha256).digest()
