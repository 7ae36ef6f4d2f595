"""The dotcal wire protocol and calibration record, for Python.

A thin typed layer over ``dotcal._native``, which runs the camera's own C
codec (``common/frame.c``, ``common/wire.c``, ``common/calib.c``), so the host
and the camera cannot disagree about a byte. The format is specified in
``common/PROTOCOL.md``.

Messages are plain dicts. Every key listed below is required when encoding
(unknown keys are an error, so typos do not pass silently) and always
present after decoding. Q16.16 quantities (pixels, degrees, millimetres in
DOTS) are floats that travel rounded to 1/65536.

=============  ================================================================
type           keys
=============  ================================================================
HELLO          host_version: str (<= 32 bytes UTF-8)
INFO           serial, firmware_version, board, sensor: str (<= 32 bytes);
               protocol_version: int; width, height: int (px);
               calib_present: bool; calib_sequence, calib_crc: int (0 when none);
               max_rate_mfps: int (milli-fps); capabilities: int (Capability)
SET_TARGET     spec: str (a target spec, checked by the camera's parser)
START_STREAM   mode: "free_run" | "trigger" | "single"; measure: bool;
               partial: bool; max_rate_mfps: int (0 = as fast as possible)
STOP_STREAM,   (no keys)
CAPTURE,
READ_CALIB,
GET_STATS
DOTS           frame_id: int; timestamp_us: int; status: int (DetectStatus);
               reason: int (DetectReason); measured: bool; detect_time_us: int;
               width, height: int; candidate_count: int; dots: list of dicts
               with row, col: int; u, v, major, minor, angle_deg, residual:
               float (px, degrees); contrast, edge_points: int; and when
               measured also x_mm, y_mm, radius_mm: float (work plane)
WRITE_CALIB    record: bytes (a calibration record); auth_tag: bytes (<= 64)
CALIB          record: bytes; slot: int (0 = A, 1 = B)
ACK            acked_type: int; acked_seq: int; value: int (u32)
NAK            acked_type: int; acked_seq: int; code: int (NakCode); text: str
LOG            level: int (LogLevel); uptime_ms: int; text: str (<= 255 bytes)
STATS          frames, dropped, detect_mean_us, detect_max_us, rate_mfps,
               uptime_ms: int; link: dict of the camera's receive counters
               (frames, cobs_errors, crc_errors, oversize, too_short,
               bad_version, bad_length)
PROVISION_KEY  key: bytes (16..64); auth_tag: bytes (<= 64; HMAC by the
               current key when one is set, else empty)
PREVIEW        max_width: int (16..1024 px); max_chunk: int (64..4096 bytes);
               max_rate_mfps: int (1..10000); all three 0 = previews off
PREVIEW_CHUNK  frame_id: int (the DOTS frame it shows); width, height: int
               (the preview's size); scale: int (sensor px per preview px);
               offset: int (first pixel, row-major); data: bytes (grey levels)
=============  ================================================================

Calibration record dict (``encode_calib`` / ``decode_calib``): sequence: int;
serial: str; width, height: int; model: "opencv5" | "rational8"; fx, fy, cx,
cy, skew: float px; dist: list of 5 or 8 floats (OpenCV order k1 k2 p1 p2 k3
[k4 k5 k6]); pose: None or {rotation: 9 floats row-major (plane -> camera),
translation_mm: 3 floats}; table: None or {step_px: int, nodes_x: int,
nodes_y: int, offsets: list of (du, dv) px per node, row-major}. decode_calib
adds crc: int (the record's CRC-32C); encode_calib ignores it.
"""

from __future__ import annotations

import enum
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from dotcal import _native

PROTOCOL_VERSION: int = _native.PROTOCOL_VERSION
FRAME_MAX_PAYLOAD: int = _native.FRAME_MAX_PAYLOAD
CALIB_MAX_SIZE: int = _native.CALIB_MAX_SIZE


class MessageType(enum.IntEnum):
    HELLO = 0x01
    INFO = 0x02
    SET_TARGET = 0x03
    START_STREAM = 0x04
    STOP_STREAM = 0x05
    CAPTURE = 0x06
    DOTS = 0x07
    WRITE_CALIB = 0x08
    READ_CALIB = 0x09
    CALIB = 0x0A
    ACK = 0x0B
    NAK = 0x0C
    LOG = 0x0D
    GET_STATS = 0x0E
    STATS = 0x0F
    PROVISION_KEY = 0x10
    PREVIEW = 0x11
    PREVIEW_CHUNK = 0x12


class NakCode(enum.IntEnum):
    BAD_FRAME = 1
    UNKNOWN_TYPE = 2
    BAD_TARGET = 3
    BAD_STATE = 4
    NO_TARGET = 5
    NO_CALIB = 6
    CALIB_INVALID = 7
    CALIB_MISMATCH = 8
    STORE_FAILED = 9
    AUTH_FAILED = 10
    BUSY = 11
    INTERNAL = 12
    WRITE_PROTECTED = 13
    BAD_PREVIEW = 14


class LogLevel(enum.IntEnum):
    DEBUG = 0
    INFO = 1
    WARN = 2
    ERROR = 3


class DetectStatus(enum.IntEnum):
    """As firmware/vision/detect.h."""

    FOUND = 0
    PARTIAL = 1
    NOT_FOUND = 2


class DetectReason(enum.IntEnum):
    """As firmware/vision/detect.h."""

    NONE = 0
    BAD_IMAGE = 1
    ARENA_TOO_SMALL = 2
    NO_CONTRAST = 3
    NO_CANDIDATES = 4
    NO_GRID = 5
    AMBIGUOUS = 6
    BAD_TARGET = 7
    BAD_ARGUMENT = 8


class Capability(enum.IntFlag):
    TRIGGER = 0x01
    MEASURE = 0x02
    STATION_KEY = 0x04


TypeLike = MessageType | int | str


def message_type(t: TypeLike) -> MessageType:
    """MessageType from a member, its number or its name ("DOTS")."""
    if isinstance(t, str):
        try:
            return MessageType[t]
        except KeyError:
            raise ValueError(f"unknown message type '{t}'") from None
    return MessageType(t)


def encode_payload(t: TypeLike, fields: Mapping[str, Any]) -> bytes:
    """Payload bytes of one message; ValueError names what is wrong."""
    return _native.encode_message(int(message_type(t)), dict(fields))


def decode_payload(t: TypeLike, payload: bytes) -> dict[str, Any]:
    """Fields of one message payload; ValueError names what is wrong."""
    return _native.decode_message(int(message_type(t)), payload)


def encode_frame(t: TypeLike, seq: int, fields: Mapping[str, Any]) -> bytes:
    """The bytes to send for one message: 0x00 COBS(header payload CRC) 0x00."""
    mt = message_type(t)
    return _native.frame_encode(int(mt), seq, encode_payload(mt, fields))


@dataclass(frozen=True)
class Message:
    """One received frame. For a known type whose payload does not decode,
    ``error`` holds the reason and ``fields`` is empty (answer it with a NAK)."""

    type: int
    seq: int
    fields: dict[str, Any] = field(default_factory=dict)
    error: str | None = None

    @property
    def name(self) -> str:
        try:
            return MessageType(self.type).name
        except ValueError:
            return f"type {self.type}"


class FrameDecoder:
    """Streaming decoder: feed any chunks of the byte stream, get Messages.

    Framing errors (line noise, cut or oversize frames) are dropped and
    counted in ``stats``; undecodable payloads come back as Messages with
    ``error`` set and are counted in ``stats["bad_payloads"]``.
    """

    def __init__(self, max_payload: int = FRAME_MAX_PAYLOAD) -> None:
        self._native = _native.FrameDecoder(max_payload)
        self._bad_payloads = 0

    def feed(self, data: bytes) -> list[Message]:
        out: list[Message] = []
        for t, seq, payload in self._native.feed(bytes(data)):
            try:
                out.append(Message(t, seq, _native.decode_message(t, payload)))
            except ValueError as exc:
                self._bad_payloads += 1
                out.append(Message(t, seq, {}, str(exc)))
        return out

    def feed_all(self, chunks: Iterable[bytes]) -> list[Message]:
        return [m for chunk in chunks for m in self.feed(chunk)]

    @property
    def stats(self) -> dict[str, int]:
        """frames, cobs_errors, crc_errors, oversize, too_short, bad_version,
        bad_length (as common/frame.h) and bad_payloads."""
        s: dict[str, int] = dict(self._native.stats)
        s["bad_payloads"] = self._bad_payloads
        return s


def encode_calib(calib: Mapping[str, Any]) -> bytes:
    """Calibration record bytes; the record is validated as the camera would."""
    return _native.calib_encode(dict(calib))


def decode_calib(record: bytes) -> dict[str, Any]:
    """Fields of a calibration record; ValueError if it is not valid."""
    return _native.calib_decode(record)


def validate_calib(record: bytes) -> None:
    """Raise ValueError naming the problem unless record is valid."""
    _native.calib_validate(record)


def crc32c(data: bytes) -> int:
    return _native.crc32c(data)
