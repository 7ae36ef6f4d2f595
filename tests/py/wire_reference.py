"""An independent reference for the dotcal wire format, from common/PROTOCOL.md.

Written from the specification text alone, in plain Python (struct, its own
COBS and CRC-32C), and importing nothing from ``dotcal``: it is the third
description of the format, beside the C codec in ``common/`` and the
committed bytes in ``tests/vectors/``, so that none of the three can drift
without a test noticing.

A message is a *description*: a dict from PROTOCOL.md's field names to
values. Integers are ints; ``Qm.n`` fixed-point values are exact
``Fraction``s (``raw / 2^n``; a float that is a multiple of ``2^-n`` encodes
to the same bytes); enumerations are their names ("trigger", "NOT_FOUND");
flag fields are sets of bit names; strings are str; byte fields are bytes;
the calibration record inside WRITE_CALIB and CALIB is a nested record
description. Fields that follow from others (string and array lengths,
``payload_length``, ``total_length``, CRCs) and reserved fields (always 0)
are not in the description: the encoder writes them and the decoder checks
them.

Extending it:

- a new message type is one ``Message(...)`` entry in ``MESSAGES``;
- a new field is one line in its message's field tuple, in wire order;
- a new flag bit is one entry in its ``Flags`` mapping (and undefined bits
  stay an error);
- a new record section is one ``Section(...)`` entry in ``SECTIONS``.

Every decoder is strict as PROTOCOL.md requires (no trailing bytes,
reserved fields and undefined bits 0, the documented ranges), and every
encoder checks its output by decoding it, so the two apply the same rules.
"""

from __future__ import annotations

import itertools
import struct
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any, ClassVar, Protocol

PROTOCOL_VERSION = 1
RECORD_VERSION = 1
MAX_PAYLOAD = 262144
HEADER_SIZE = 8
CRC_SIZE = 4
IMAGE_MAX = 8192
MAX_DOTS = 2048
NAME_MAX = 32
TEXT_MAX = 255
SPEC_MAX = 64
TAG_MAX = 64
KEY_MIN, KEY_MAX = 16, 64
PREVIEW_WIDTH_MIN, PREVIEW_SIDE_MAX = 16, 1024
PREVIEW_CHUNK_MIN, PREVIEW_CHUNK_MAX = 64, 4096
PREVIEW_RATE_MAX_MFPS = 10000
RECORD_MAGIC = 0x4C414344
RECORD_FIXED_SIZE = 160
RECORD_MAX_SIZE = 131320
TABLE_MAX_NODES = 16384
TABLE_MAX_SIDE = 257

Description = dict[str, Any]


class WireError(ValueError):
    """Bytes that PROTOCOL.md does not allow, or a description that cannot be encoded."""


# ---- CRC-32C and COBS (section 1) ------------------------------------------


def _crc_table() -> tuple[int, ...]:
    table = []
    for n in range(256):
        c = n
        for _ in range(8):
            c = (c >> 1) ^ 0x82F63B78 if c & 1 else c >> 1
        table.append(c)
    return tuple(table)


_CRC_TABLE = _crc_table()


def crc32c(data: bytes) -> int:
    """CRC-32C (Castagnoli), reflected, init and final XOR 0xFFFFFFFF."""
    c = 0xFFFFFFFF
    for b in data:
        c = _CRC_TABLE[(c ^ b) & 0xFF] ^ (c >> 8)
    return c ^ 0xFFFFFFFF


def cobs_encode(block: bytes) -> bytes:
    """Groups of a code byte c and c - 1 non-zero bytes; c < 255 implies a 0x00
    after the group unless it is the last. A block that ends with a full group
    (c = 255) ends there: no empty group follows it."""
    out = bytearray()
    run = bytearray()
    full = False  # the last group written was a full one
    for b in block:
        if b == 0:
            out.append(len(run) + 1)
            out += run
            run.clear()
            full = False
            continue
        run.append(b)
        if len(run) == 254:
            out.append(255)
            out += run
            run.clear()
            full = True
    if run or not full:
        out.append(len(run) + 1)
        out += run
    return bytes(out)


def cobs_decode(chunk: bytes) -> bytes:
    """The block a chunk (the bytes between two 0x00) stands for."""
    out = bytearray()
    at = 0
    while at < len(chunk):
        code = chunk[at]
        if code == 0:
            raise WireError("0x00 inside a COBS chunk")
        end = at + code
        if end > len(chunk):
            raise WireError("a COBS group runs past the delimiter")
        out += chunk[at + 1 : end]
        at = end
        if code < 255 and at < len(chunk):
            out.append(0)
    return bytes(out)


#: The receiver's counters, in the order of section 1's table (STATS carries
#: the camera's in this order too, section 3.5).
COUNTERS = (
    "frames",
    "cobs_errors",
    "crc_errors",
    "oversize",
    "too_short",
    "bad_version",
    "bad_length",
)


# ---- field codecs ------------------------------------------------------------


class _Reader:
    def __init__(self, data: bytes) -> None:
        self.data = bytes(data)
        self.at = 0

    def take(self, n: int, what: str) -> bytes:
        if self.at + n > len(self.data):
            raise WireError(f"the bytes end inside {what}")
        got = self.data[self.at : self.at + n]
        self.at += n
        return got

    def unpack(self, fmt: str, what: str) -> int:
        (value,) = struct.unpack("<" + fmt, self.take(struct.calcsize(fmt), what))
        return int(value)

    def left(self) -> int:
        return len(self.data) - self.at


def _pack(fmt: str, value: int, what: str) -> bytes:
    if isinstance(value, bool) or not isinstance(value, int):
        raise WireError(f"{what}: {value!r} is not an integer")
    try:
        return struct.pack("<" + fmt, value)
    except struct.error:
        raise WireError(f"{what}: {value} does not fit in '{fmt}'") from None


class Field(Protocol):
    """One wire field. ``name`` is its description key, or None for fields that
    are not in the description (reserved, constants, lengths). ``ctx`` holds
    those hidden values while one structure is read or written."""

    name: str | None

    def read(self, r: _Reader, out: Description, ctx: dict[str, Any]) -> None: ...

    def write(self, w: bytearray, desc: Mapping[str, Any], ctx: dict[str, Any]) -> None: ...


@dataclass(frozen=True)
class _Scalar:
    """One integer on the wire (struct code ``fmt``) that stands for one
    description value; a subclass says which values are allowed and how
    each one is described."""

    name: str
    fmt: str

    def _value(self, raw: int) -> Any:
        """The description value of a raw integer read; WireError if it is not allowed."""
        return raw

    def _raw(self, value: Any) -> Any:
        """The raw integer of a description value; WireError if it has none."""
        return value

    def read(self, r: _Reader, out: Description, ctx: dict[str, Any]) -> None:
        out[self.name] = self._value(r.unpack(self.fmt, self.name))

    def write(self, w: bytearray, desc: Mapping[str, Any], ctx: dict[str, Any]) -> None:
        w += _pack(self.fmt, self._raw(desc[self.name]), self.name)


@dataclass(frozen=True)
class Int(_Scalar):
    """An integer (struct code B H I Q h i q), optionally in [lo, hi]."""

    lo: int | None = None
    hi: int | None = None

    def _value(self, raw: int) -> int:
        if (self.lo is not None and raw < self.lo) or (self.hi is not None and raw > self.hi):
            raise WireError(f"{self.name} = {raw} outside {self.lo or ''}..{self.hi or ''}")
        return raw


@dataclass(frozen=True)
class Bool(_Scalar):
    """A u8 that is 0 or 1."""

    fmt: str = "B"

    def _value(self, raw: int) -> bool:
        if raw > 1:
            raise WireError(f"{self.name} = {raw}, not 0 or 1")
        return raw == 1

    def _raw(self, value: Any) -> int:
        if not isinstance(value, bool):
            raise WireError(f"{self.name}: {value!r} is not a bool")
        return int(value)


def _to_raw(value: Any, frac: int, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | float | Fraction):
        raise WireError(f"{what}: {value!r} is not a number")
    scaled = Fraction(value) * (1 << frac)
    if scaled.denominator != 1:
        raise WireError(f"{what}: {value} is not a multiple of 2^-{frac}")
    return int(scaled)


@dataclass(frozen=True)
class Fixed:
    """A Qm.frac value (the raw integer in ``fmt``) as a Fraction; ``count``
    makes it a list of that many. Bounds: lo <= v <= hi, or v < below."""

    name: str
    fmt: str
    frac: int
    count: int | None = None
    lo: float | None = None
    hi: float | None = None
    below: float | None = None

    def _check(self, v: Fraction) -> None:
        if (
            (self.lo is not None and v < self.lo)
            or (self.hi is not None and v > self.hi)
            or (self.below is not None and v >= self.below)
        ):
            raise WireError(f"{self.name} = {float(v)} out of range")

    def read(self, r: _Reader, out: Description, ctx: dict[str, Any]) -> None:
        values = []
        for _ in range(self.count or 1):
            v = Fraction(r.unpack(self.fmt, self.name), 1 << self.frac)
            self._check(v)
            values.append(v)
        out[self.name] = values if self.count is not None else values[0]

    def write(self, w: bytearray, desc: Mapping[str, Any], ctx: dict[str, Any]) -> None:
        v = desc[self.name]
        values = list(v) if self.count is not None else [v]
        if len(values) != (self.count or 1):
            raise WireError(f"{self.name}: {len(values)} values, not {self.count}")
        for x in values:
            w += _pack(self.fmt, _to_raw(x, self.frac, self.name), self.name)


@dataclass(frozen=True)
class Enum(_Scalar):
    """An integer that must be one of ``names``' keys; described by its name."""

    names: Mapping[int, str]

    def _value(self, raw: int) -> Any:
        if raw not in self.names:
            raise WireError(f"{self.name} = {raw} is not one of {dict(self.names)}")
        return self.names[raw]

    def _raw(self, value: Any) -> int:
        by_name = {n: k for k, n in self.names.items()}
        if value not in by_name:
            raise WireError(f"{self.name}: {value!r} is not one of {sorted(by_name)}")
        return by_name[value]


@dataclass(frozen=True)
class OpenEnum(Enum):
    """An Enum whose list may grow without a version bump: any nonzero value
    it cannot name is taken both ways, described by its number."""

    def _value(self, raw: int) -> Any:
        if raw == 0:
            raise WireError(f"{self.name} = 0 is reserved")
        return self.names.get(raw, raw)

    def _raw(self, value: Any) -> int:
        if isinstance(value, int) and not isinstance(value, bool) and value not in self.names:
            if value == 0:
                raise WireError(f"{self.name} = 0 is reserved")
            return value
        return super()._raw(value)


@dataclass(frozen=True)
class Flags(_Scalar):
    """A bit field: ``bits`` maps bit numbers to names; any other bit is an error."""

    bits: Mapping[int, str]

    def _value(self, raw: int) -> frozenset[str]:
        undefined = raw & ~sum(1 << b for b in self.bits)
        if undefined:
            raise WireError(f"{self.name}: undefined bits 0x{undefined:x} set")
        return frozenset(n for b, n in self.bits.items() if raw >> b & 1)

    def _raw(self, value: Any) -> int:
        by_name = {n: b for b, n in self.bits.items()}
        names = set(value)
        if not names <= set(by_name):
            raise WireError(f"{self.name}: unknown flags {sorted(names - set(by_name))}")
        return sum(1 << by_name[n] for n in names)


@dataclass(frozen=True)
class Reserved:
    """A reserved field: written as 0, must read as 0."""

    fmt: str
    name: None = None

    def read(self, r: _Reader, out: Description, ctx: dict[str, Any]) -> None:
        if r.unpack(self.fmt, "a reserved field") != 0:
            raise WireError("a reserved field is not 0")

    def write(self, w: bytearray, desc: Mapping[str, Any], ctx: dict[str, Any]) -> None:
        w += _pack(self.fmt, 0, "reserved")


@dataclass(frozen=True)
class _Hidden:
    """One integer on the wire that is not in the description (a constant, a
    length, a value the enclosing structure computes); ``what`` names it in
    errors and keys it in ctx."""

    what: str
    fmt: str
    name: ClassVar[None] = None

    def _took(self, raw: int, ctx: dict[str, Any]) -> None:
        """Checks the integer read (WireError) and keeps in ctx what others need of it."""

    def _giving(self, desc: Mapping[str, Any], ctx: dict[str, Any]) -> int:
        """The integer to write."""
        raise NotImplementedError

    def read(self, r: _Reader, out: Description, ctx: dict[str, Any]) -> None:
        self._took(r.unpack(self.fmt, self.what), ctx)

    def write(self, w: bytearray, desc: Mapping[str, Any], ctx: dict[str, Any]) -> None:
        w += _pack(self.fmt, self._giving(desc, ctx), self.what)


@dataclass(frozen=True)
class Const(_Hidden):
    """A field with one allowed value (magic, version)."""

    value: int

    def _took(self, raw: int, ctx: dict[str, Any]) -> None:
        if raw != self.value:
            raise WireError(f"{self.what} is 0x{raw:x}, not 0x{self.value:x}")

    def _giving(self, desc: Mapping[str, Any], ctx: dict[str, Any]) -> int:
        return self.value


@dataclass(frozen=True)
class Count(_Hidden):
    """The length of the list field ``of`` (at most ``hi``); kept in ctx."""

    of: str
    hi: int

    def _took(self, raw: int, ctx: dict[str, Any]) -> None:
        if raw > self.hi:
            raise WireError(f"{self.what} = {raw} over {self.hi}")
        ctx[self.what] = raw

    def _giving(self, desc: Mapping[str, Any], ctx: dict[str, Any]) -> int:
        ctx[self.what] = len(desc[self.of])
        return ctx[self.what]


@dataclass(frozen=True)
class Product(_Hidden):
    """A value that must be the product of two fields read before it
    (total_size = width x height); not in the description."""

    factors: tuple[str, str]

    def read(self, r: _Reader, out: Description, ctx: dict[str, Any]) -> None:
        v = r.unpack(self.fmt, self.what)
        a, b = (out[k] for k in self.factors)
        if v != a * b:
            raise WireError(f"{self.what} = {v}, not {self.factors[0]} x {self.factors[1]} = {a * b}")

    def _giving(self, desc: Mapping[str, Any], ctx: dict[str, Any]) -> int:
        a, b = (desc[k] for k in self.factors)
        return a * b


@dataclass(frozen=True)
class Derived(_Hidden):
    """A value the enclosing structure computes (total_length); kept in ctx."""

    def _took(self, raw: int, ctx: dict[str, Any]) -> None:
        ctx[self.what] = raw

    def _giving(self, desc: Mapping[str, Any], ctx: dict[str, Any]) -> int:
        return ctx[self.what]


def _utf8(raw: bytes, what: str) -> str:
    try:
        text = raw.decode("utf-8")  # strict: no overlong forms, no surrogates
    except UnicodeDecodeError:
        raise WireError(f"{what} is not UTF-8") from None
    if "\0" in text:
        raise WireError(f"{what} holds U+0000")
    return text


@dataclass(frozen=True)
class Str8:
    """``str8``: u8 length, then that many bytes of UTF-8, at most ``max`` bytes."""

    name: str
    max: int

    def read(self, r: _Reader, out: Description, ctx: dict[str, Any]) -> None:
        n = r.unpack("B", self.name)
        if n > self.max:
            raise WireError(f"{self.name}: {n} bytes, over {self.max}")
        out[self.name] = _utf8(r.take(n, self.name), self.name)

    def write(self, w: bytearray, desc: Mapping[str, Any], ctx: dict[str, Any]) -> None:
        raw = str(desc[self.name]).encode("utf-8")
        w += _pack("B", len(raw), self.name) + raw


@dataclass(frozen=True)
class Blob:
    """Bytes after their length (``len_fmt``), lo..hi bytes."""

    name: str
    len_fmt: str
    lo: int
    hi: int

    def read(self, r: _Reader, out: Description, ctx: dict[str, Any]) -> None:
        n = r.unpack(self.len_fmt, self.name + " length")
        if not self.lo <= n <= self.hi:
            raise WireError(f"{self.name}: {n} bytes, not {self.lo}..{self.hi}")
        out[self.name] = r.take(n, self.name)

    def write(self, w: bytearray, desc: Mapping[str, Any], ctx: dict[str, Any]) -> None:
        raw = bytes(desc[self.name])
        w += _pack(self.len_fmt, len(raw), self.name) + raw


@dataclass(frozen=True)
class PaddedText:
    """A fixed-size UTF-8 string: at least one byte, NUL-padded."""

    name: str
    size: int

    def read(self, r: _Reader, out: Description, ctx: dict[str, Any]) -> None:
        raw = r.take(self.size, self.name)
        text, _, pad = raw.partition(b"\0")
        if not text or pad.strip(b"\0"):
            raise WireError(f"{self.name} is empty or not NUL-padded")
        out[self.name] = _utf8(text, self.name)

    def write(self, w: bytearray, desc: Mapping[str, Any], ctx: dict[str, Any]) -> None:
        raw = str(desc[self.name]).encode("utf-8")
        if len(raw) > self.size:
            raise WireError(f"{self.name}: {len(raw)} bytes, over {self.size}")
        w += raw.ljust(self.size, b"\0")


@dataclass(frozen=True)
class Group:
    """Named sub-fields read into a nested description."""

    name: str
    fields: tuple[Field, ...]

    def read(self, r: _Reader, out: Description, ctx: dict[str, Any]) -> None:
        out[self.name] = _read_fields(self.fields, r)

    def write(self, w: bytearray, desc: Mapping[str, Any], ctx: dict[str, Any]) -> None:
        w += _write_fields(self.fields, desc[self.name], self.name)


@dataclass(frozen=True)
class Repeat:
    """A list of items, each a description of ``item(parent)``'s fields; the
    number of items is ``count(parent, ctx)``."""

    name: str
    count: Callable[[Description, dict[str, Any]], int]
    item: Callable[[Mapping[str, Any]], tuple[Field, ...]]

    def read(self, r: _Reader, out: Description, ctx: dict[str, Any]) -> None:
        fields = self.item(out)
        out[self.name] = [_read_fields(fields, r) for _ in range(self.count(out, ctx))]

    def write(self, w: bytearray, desc: Mapping[str, Any], ctx: dict[str, Any]) -> None:
        items = list(desc[self.name])
        if len(items) != self.count(dict(desc), ctx):
            raise WireError(f"{self.name}: {len(items)} items, not {self.count(dict(desc), ctx)}")
        fields = self.item(desc)
        for k, it in enumerate(items):
            w += _write_fields(fields, it, f"{self.name}[{k}]")


@dataclass(frozen=True)
class Record:
    """``u32 record_length`` then a calibration record (section 4), described
    as a nested record description."""

    name: str

    def read(self, r: _Reader, out: Description, ctx: dict[str, Any]) -> None:
        n = r.unpack("I", "record_length")
        if n > RECORD_MAX_SIZE or n > r.left():
            raise WireError(f"record_length {n} over the maximum or the bytes left")
        out[self.name] = decode_record(r.take(n, "the record"))

    def write(self, w: bytearray, desc: Mapping[str, Any], ctx: dict[str, Any]) -> None:
        raw = encode_record(desc[self.name])
        w += _pack("I", len(raw), "record_length") + raw


def _read_fields(fields: Sequence[Field], r: _Reader) -> Description:
    out: Description = {}
    ctx: dict[str, Any] = {}
    for f in fields:
        f.read(r, out, ctx)
    return out


def _keys(fields: Sequence[Field]) -> set[str]:
    return {f.name for f in fields if f.name is not None}


def _write_fields(
    fields: Sequence[Field],
    desc: Mapping[str, Any],
    what: str,
    ctx: dict[str, Any] | None = None,
) -> bytes:
    if not isinstance(desc, Mapping):
        raise WireError(f"{what}: {desc!r} is not a description")
    want = _keys(fields)
    if set(desc) != want:
        raise WireError(f"{what}: missing {sorted(want - set(desc))}, unknown {sorted(set(desc) - want)}")
    w = bytearray()
    ctx = {} if ctx is None else ctx
    for f in fields:
        f.write(w, desc, ctx)
    return bytes(w)


# ---- messages (sections 2 and 3) -------------------------------------------------

Check = Callable[[Description], None]


@dataclass(frozen=True)
class Message:
    type: int
    name: str
    fields: tuple[Field, ...] = ()
    checks: tuple[Check, ...] = ()


def _rule(ok: bool, text: str) -> None:
    if not ok:
        raise WireError(text)


IMAGE_SIZE = (Int("width", "H", 1, IMAGE_MAX), Int("height", "H", 1, IMAGE_MAX))

DETECT_STATUS = {0: "FOUND", 1: "PARTIAL", 2: "NOT_FOUND"}
DETECT_REASON = {
    0: "NONE",
    1: "BAD_IMAGE",
    2: "ARENA_TOO_SMALL",
    3: "NO_CONTRAST",
    4: "NO_CANDIDATES",
    5: "NO_GRID",
    6: "AMBIGUOUS",
    7: "BAD_TARGET",
    8: "BAD_ARGUMENT",
}
LOG_LEVEL = {0: "debug", 1: "info", 2: "warn", 3: "error"}
CAPABILITIES = {0: "trigger", 1: "measure", 2: "station_key"}
NAK_CODE = {
    1: "BAD_FRAME",
    2: "UNKNOWN_TYPE",
    3: "BAD_TARGET",
    4: "BAD_STATE",
    5: "NO_TARGET",
    6: "NO_CALIB",
    7: "CALIB_INVALID",
    8: "CALIB_MISMATCH",
    9: "STORE_FAILED",
    10: "AUTH_FAILED",
    11: "BUSY",
    12: "INTERNAL",
    13: "WRITE_PROTECTED",
    14: "BAD_PREVIEW",
}

DOT = (
    Int("row", "h", 0, 99),
    Int("col", "h", 0, 99),
    Fixed("u", "i", 16),
    Fixed("v", "i", 16),
    Fixed("major", "i", 16, lo=0),
    Fixed("minor", "i", 16, lo=0),
    Fixed("angle_deg", "i", 16, lo=0, below=180),
    Fixed("residual", "i", 16, lo=0),
    Int("contrast", "H"),
    Int("edge_points", "H"),
)
DOT_MEASURED = (
    Fixed("x_mm", "i", 16),
    Fixed("y_mm", "i", 16),
    Fixed("radius_mm", "i", 16, lo=0),
)


def _dot_fields(dots_msg: Mapping[str, Any]) -> tuple[Field, ...]:
    return DOT + DOT_MEASURED if "measured" in dots_msg["flags"] else DOT


def _dots_rules(m: Description) -> None:
    not_found = m["status"] == "NOT_FOUND"
    _rule(
        not_found == (m["reason"] != "NONE"),
        "reason must be non-zero exactly for NOT_FOUND",
    )
    _rule(not (not_found and m["dots"]), "NOT_FOUND carries no dots")
    half = Fraction(1, 2)
    for d in m["dots"]:
        _rule(-half <= d["u"] <= m["width"] - half, "u outside the image")
        _rule(-half <= d["v"] <= m["height"] - half, "v outside the image")
        _rule(d["major"] >= d["minor"], "major < minor")
    order = [(d["row"], d["col"]) for d in m["dots"]]
    _rule(all(a < b for a, b in itertools.pairwise(order)), "dots not in board order")


def _info_rules(m: Description) -> None:
    _rule(
        m["calib_present"] or m["calib_sequence"] == m["calib_crc"] == 0,
        "calib_sequence and calib_crc must be 0 without a calibration",
    )


def _ack_rules(m: Description) -> None:
    _rule(m["acked_type"] in BY_TYPE, f"ACK of unknown type {m['acked_type']}")


def _preview_rules(m: Description) -> None:
    if m["max_width"] == 0:
        _rule(
            m["max_chunk"] == m["max_rate_mfps"] == 0, "previews off: max_chunk and max_rate_mfps must be 0"
        )
        return
    _rule(PREVIEW_WIDTH_MIN <= m["max_width"] <= PREVIEW_SIDE_MAX, "max_width outside 16..1024")
    _rule(PREVIEW_CHUNK_MIN <= m["max_chunk"] <= PREVIEW_CHUNK_MAX, "max_chunk outside 64..4096")
    _rule(1 <= m["max_rate_mfps"] <= PREVIEW_RATE_MAX_MFPS, "max_rate_mfps outside 1..10000")


def _preview_chunk_rules(m: Description) -> None:
    _rule(
        m["width"] * m["scale"] <= IMAGE_MAX and m["height"] * m["scale"] <= IMAGE_MAX,
        "the frame shown is over 8192 px",
    )
    _rule(m["offset"] + len(m["data"]) <= m["width"] * m["height"], "the chunk ends past total_size")


def _stats_rules(m: Description) -> None:
    _rule(m["detect_mean_us"] <= m["detect_max_us"], "detect_mean_us > detect_max_us")


MESSAGES: dict[str, Message] = {
    m.name: m
    for m in (
        Message(0x01, "HELLO", (Str8("host_version", NAME_MAX),)),
        Message(
            0x02,
            "INFO",
            (
                Str8("serial", NAME_MAX),
                Str8("firmware_version", NAME_MAX),
                Int("protocol_version", "B", 1),
                Str8("board", NAME_MAX),
                Str8("sensor", NAME_MAX),
                *IMAGE_SIZE,
                Bool("calib_present"),
                Int("calib_sequence", "I"),
                Int("calib_crc", "I"),
                Int("max_rate_mfps", "I"),
                Flags("capabilities", "I", CAPABILITIES),
            ),
            (_info_rules,),
        ),
        Message(0x03, "SET_TARGET", (Str8("spec", SPEC_MAX),)),
        Message(
            0x04,
            "START_STREAM",
            (
                Enum("mode", "B", {0: "free_run", 1: "trigger", 2: "single"}),
                Flags("flags", "B", {0: "measure", 1: "partial"}),
                Reserved("H"),
                Int("max_rate_mfps", "I"),
            ),
        ),
        Message(0x05, "STOP_STREAM"),
        Message(0x06, "CAPTURE"),
        Message(
            0x07,
            "DOTS",
            (
                Int("frame_id", "I"),
                Int("timestamp_us", "Q"),
                Enum("status", "B", DETECT_STATUS),
                Enum("reason", "B", DETECT_REASON),
                Flags("flags", "B", {0: "measured"}),
                Reserved("B"),
                Int("detect_time_us", "I"),
                *IMAGE_SIZE,
                Count("dot_count", "H", of="dots", hi=MAX_DOTS),
                Int("candidate_count", "H"),
                Repeat("dots", lambda m, ctx: ctx["dot_count"], _dot_fields),
            ),
            (_dots_rules,),
        ),
        Message(0x08, "WRITE_CALIB", (Record("record"), Blob("tag", "B", 0, TAG_MAX))),
        Message(0x09, "READ_CALIB"),
        Message(0x0A, "CALIB", (Enum("slot", "B", {0: "A", 1: "B"}), Record("record"))),
        Message(
            0x0B,
            "ACK",
            (Int("acked_type", "B"), Int("acked_seq", "H"), Int("value", "I")),
            (_ack_rules,),
        ),
        Message(
            0x0C,
            "NAK",
            (
                Int("acked_type", "B"),
                Int("acked_seq", "H"),
                OpenEnum("code", "H", NAK_CODE),
                Str8("text", TEXT_MAX),
            ),
        ),
        Message(
            0x0D,
            "LOG",
            (
                Enum("level", "B", LOG_LEVEL),
                Int("uptime_ms", "Q"),
                Str8("text", TEXT_MAX),
            ),
        ),
        Message(0x0E, "GET_STATS"),
        Message(
            0x0F,
            "STATS",
            (
                Int("frames", "I"),
                Int("dropped", "I"),
                Int("detect_mean_us", "I"),
                Int("detect_max_us", "I"),
                Int("rate_mfps", "I"),
                Int("uptime_ms", "Q"),
                Group("link", tuple(Int(n, "I") for n in COUNTERS)),
            ),
            (_stats_rules,),
        ),
        Message(
            0x10,
            "PROVISION_KEY",
            (Blob("key", "B", KEY_MIN, KEY_MAX), Blob("tag", "B", 0, TAG_MAX)),
        ),
        Message(
            0x11,
            "PREVIEW",
            (Int("max_width", "H"), Int("max_chunk", "H"), Int("max_rate_mfps", "I")),
            (_preview_rules,),
        ),
        Message(
            0x12,
            "PREVIEW_CHUNK",
            (
                Int("frame_id", "I"),
                Int("width", "H", 1, PREVIEW_SIDE_MAX),
                Int("height", "H", 1, PREVIEW_SIDE_MAX),
                Int("scale", "H", 1),
                Product("total_size", "I", ("width", "height")),
                Int("offset", "I"),
                Blob("data", "H", 1, PREVIEW_CHUNK_MAX),
            ),
            (_preview_chunk_rules,),
        ),
    )
}

BY_TYPE: dict[int, Message] = {m.type: m for m in MESSAGES.values()}


def _message(t: str | int) -> Message:
    m = BY_TYPE.get(t) if isinstance(t, int) else MESSAGES.get(t)
    if m is None:
        raise WireError(f"unknown message type {t!r}")
    return m


def decode_payload(t: str | int, payload: bytes) -> Description:
    """The description of one payload of message type t (name or number)."""
    m = _message(t)
    if len(payload) > MAX_PAYLOAD:
        raise WireError("payload over 256 KiB")
    r = _Reader(payload)
    desc = _read_fields(m.fields, r)
    if r.left():
        raise WireError(f"{r.left()} bytes after the last field")
    for check in m.checks:
        check(desc)
    return desc


def encode_payload(t: str | int, desc: Mapping[str, Any], check: bool = True) -> bytes:
    """The payload of a description. ``check=False`` skips the rules (not the
    layout), to write the invalid messages that tests need."""
    m = _message(t)
    payload = _write_fields(m.fields, desc, m.name)
    if check:
        decode_payload(m.type, payload)  # the decoder's rules are the encoder's
    return payload


# ---- frames ----------------------------------------------------------------------


@dataclass(frozen=True)
class Frame:
    type: str
    seq: int
    fields: Description = field(default_factory=dict)


def frame_bytes(type_number: int, seq: int, payload: bytes, version: int = PROTOCOL_VERSION) -> bytes:
    """One whole frame, both 0x00 delimiters included, of any payload."""
    block = struct.pack("<BBHI", version, type_number, seq, len(payload)) + payload
    return b"\0" + cobs_encode(block + struct.pack("<I", crc32c(block))) + b"\0"


def encode_frame(t: str | int, seq: int, desc: Mapping[str, Any]) -> bytes:
    m = _message(t)
    return frame_bytes(m.type, seq, encode_payload(m.type, desc))


def open_block(block: bytes) -> tuple[int, int, bytes]:
    """(type, seq, payload) of a decoded COBS block, checked in the receiver's
    order: length, CRC, version, payload_length."""
    if len(block) < HEADER_SIZE + CRC_SIZE:
        raise WireError("too_short: fewer than 12 bytes")
    body, (crc,) = block[:-CRC_SIZE], struct.unpack("<I", block[-CRC_SIZE:])
    if crc32c(body) != crc:
        raise WireError("crc_errors: the CRC does not match")
    version, type_number, seq, length = struct.unpack_from("<BBHI", body)
    if version != PROTOCOL_VERSION:
        raise WireError(f"bad_version: version {version}")
    payload = body[HEADER_SIZE:]
    if length != len(payload) or length > MAX_PAYLOAD:
        raise WireError(f"bad_length: payload_length {length}, {len(payload)} payload bytes")
    return type_number, seq, payload


def decode_frame(data: bytes) -> Frame:
    """Exactly one frame with both delimiters, to its description."""
    if len(data) < 2 or data[0] != 0 or data[-1] != 0 or 0 in data[1:-1]:
        raise WireError("not one frame between two 0x00 delimiters")
    type_number, seq, payload = open_block(cobs_decode(data[1:-1]))
    m = _message(type_number)
    return Frame(m.name, seq, decode_payload(m.type, payload))


def decode_stream(
    data: bytes, capacity: int = HEADER_SIZE + MAX_PAYLOAD + CRC_SIZE
) -> tuple[list[tuple[int, int, bytes]], dict[str, int]]:
    """The receiver of section 1 over a whole byte stream: the valid frames as
    (type, seq, payload) and the counters. ``capacity`` is the decode buffer's
    size; bytes after the last 0x00 are an unfinished chunk and not judged."""
    counts = dict.fromkeys(COUNTERS, 0)
    frames = []
    for chunk in data.split(b"\0")[:-1]:
        if not chunk:
            continue
        try:
            block = cobs_decode(chunk)
        except WireError:
            decoded = _cobs_prefix_size(chunk)
            counts["oversize" if decoded > capacity else "cobs_errors"] += 1
            continue
        if len(block) > capacity:
            counts["oversize"] += 1
            continue
        try:
            frames.append(open_block(block))
            counts["frames"] += 1
        except WireError as exc:
            counts[str(exc).split(":")[0]] += 1
    return frames, counts


def _cobs_prefix_size(chunk: bytes) -> int:
    """How many bytes a broken chunk decodes to before its last group overruns."""
    n = at = 0
    while at < len(chunk):
        code = chunk[at]
        n += min(code - 1, len(chunk) - at - 1)
        at += code
        if code < 255 and at < len(chunk):
            n += 1
    return n


# ---- calibration record (section 4) ------------------------------------------------

MODELS = {1: "opencv5", 2: "rational8"}
MODEL_COEFFICIENTS = {"opencv5": 5, "rational8": 8}

RECORD_FIXED: tuple[Field, ...] = (
    Const("magic", "I", RECORD_MAGIC),
    Const("version", "H", RECORD_VERSION),
    Reserved("H"),
    Derived("total_length", "I"),
    Int("sequence", "I"),
    PaddedText("serial", 32),
    *IMAGE_SIZE,
    Enum("model", "B", MODELS),
    Reserved("B"),
    Reserved("H"),
    Fixed("fx", "q", 32),
    Fixed("fy", "q", 32),
    Fixed("cx", "q", 32),
    Fixed("cy", "q", 32),
    Fixed("skew", "q", 32),
    Fixed("dist", "q", 48, count=8),
)

SectionCheck = Callable[[Description, Description], None]


@dataclass(frozen=True)
class Section:
    """An optional record section: its description key, body fields and the
    rules it must meet (given the section and the whole record)."""

    name: str
    fields: tuple[Field, ...]
    check: SectionCheck


def _pose_rules(pose: Description, record: Description) -> None:
    r = [pose["rotation"][3 * i : 3 * i + 3] for i in range(3)]
    tol = Fraction(1, 1 << 12)
    for i in range(3):
        for j in range(3):
            dot = sum(a * b for a, b in zip(r[i], r[j], strict=True))
            _rule(abs(dot - (i == j)) <= tol, "pose rows not orthonormal")
    (a0, a1, a2), (b0, b1, b2) = r[0], r[1]
    cross = (a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0)
    _rule(
        all(abs(c - e) <= tol for c, e in zip(cross, r[2], strict=True)),
        "pose is not a rotation",
    )
    _rule(pose["translation_mm"][2] > 0, "the plane is behind the camera")


def _table_rules(table: Description, record: Description) -> None:
    step, nx, ny = table["step_px"], table["nodes_x"], table["nodes_y"]
    _rule(
        step in {1 << k for k in range(2, 9)},
        f"table step {step} not a power of two 4..256",
    )
    _rule(nx * ny <= TABLE_MAX_NODES, "more than 16384 table nodes")
    w, h = record["width"], record["height"]
    _rule(
        (nx - 1) * step >= w - 1 and (ny - 1) * step >= h - 1,
        "the table does not cover the image",
    )
    limit = max(w, h)
    _rule(
        all(abs(o["du"]) <= limit and abs(o["dv"]) <= limit for o in table["offsets"]),
        "a table offset is over max(width, height)",
    )


TABLE_OFFSET = (Fixed("du", "i", 16), Fixed("dv", "i", 16))

SECTIONS: dict[int, Section] = {
    1: Section(
        "pose",
        (
            Fixed("rotation", "i", 30, count=9, lo=-1, hi=1),
            Fixed("translation_mm", "q", 32, count=3),
        ),
        _pose_rules,
    ),
    2: Section(
        "table",
        (
            Int("step_px", "H"),
            Int("nodes_x", "H", 2, TABLE_MAX_SIDE),
            Int("nodes_y", "H", 2, TABLE_MAX_SIDE),
            Reserved("H"),
            Repeat(
                "offsets",
                lambda t, ctx: t["nodes_x"] * t["nodes_y"],
                lambda t: TABLE_OFFSET,
            ),
        ),
        _table_rules,
    ),
}
SECTION_TAGS = {s.name: tag for tag, s in SECTIONS.items()}


def _unknown_section_key(tag: int) -> str:
    """An unknown section is kept, by tag, as its body bytes."""
    return f"section_{tag}"


def _record_rules(rec: Description) -> None:
    one, million = 1, 10**6
    fx, fy = rec["fx"], rec["fy"]
    _rule(one <= fx <= million and one <= fy <= million, "fx or fy out of range")
    _rule(Fraction(1, 4) <= fx / fy <= 4, "aspect beyond 4:1")
    for c, size in ((rec["cx"], rec["width"]), (rec["cy"], rec["height"])):
        _rule(
            -Fraction(size, 4) <= c <= Fraction(5 * size, 4),
            "principal point too far outside",
        )
    _rule(abs(rec["skew"]) <= fx, "|skew| > fx")
    used = MODEL_COEFFICIENTS[rec["model"]]
    _rule(
        all(k == 0 for k in rec["dist"][used:]),
        "a coefficient the model does not use is not 0",
    )


def decode_record(data: bytes) -> Description:
    """The description of a calibration record (fields, then one key per
    section present), checked in the order of PROTOCOL.md's error table."""
    data = bytes(data)
    if len(data) < RECORD_FIXED_SIZE + CRC_SIZE:
        raise WireError("record shorter than its fixed part and CRC")
    magic, version, total_length = struct.unpack_from("<IH2xI", data)
    _rule(magic == RECORD_MAGIC, "not a calibration record (magic)")
    _rule(version == RECORD_VERSION, f"record version {version} not supported")
    _rule(
        total_length == len(data),
        f"total_length {total_length}, {len(data)} bytes given",
    )
    _rule(len(data) <= RECORD_MAX_SIZE, f"{len(data)} bytes, over {RECORD_MAX_SIZE}")
    _rule(
        crc32c(data[:-CRC_SIZE]) == struct.unpack("<I", data[-CRC_SIZE:])[0],
        "record CRC mismatch",
    )
    r = _Reader(data[:-CRC_SIZE])
    rec = _read_fields(RECORD_FIXED, r)
    ctx: dict[str, Any] = {}
    _record_rules(rec)
    last_tag = 0  # tags start at 1
    while r.left():
        tag = r.unpack("H", "section tag")
        Reserved("H").read(r, rec, ctx)
        n = r.unpack("I", "section body_length")
        _rule(tag > last_tag, "sections out of order or repeated")
        last_tag = tag
        body = _Reader(r.take(n, f"section {tag}"))
        sec = SECTIONS.get(tag)
        if sec is None:
            rec[_unknown_section_key(tag)] = body.data
            continue
        rec[sec.name] = _read_fields(sec.fields, body)
        _rule(
            body.left() == 0,
            f"section {sec.name}: {body.left()} bytes after its fields",
        )
        sec.check(rec[sec.name], rec)
    return rec


def encode_record(desc: Mapping[str, Any], check: bool = True) -> bytes:
    """The record of a description, its CRC computed; ``check=False`` skips
    the rules (not the layout)."""
    fixed_keys = _keys(RECORD_FIXED)
    sections = bytearray()
    extra = {k: v for k, v in desc.items() if k not in fixed_keys}
    by_tag: dict[int, bytes] = {}
    for key, value in extra.items():
        if key in SECTION_TAGS:
            tag = SECTION_TAGS[key]
            by_tag[tag] = _write_fields(SECTIONS[tag].fields, value, key)
        elif key.startswith("section_") and key[8:].isdigit():
            by_tag[int(key[8:])] = bytes(value)
        else:
            raise WireError(f"record: unknown key {key!r}")
    for tag in sorted(by_tag):
        sections += _pack("H", tag, "section tag") + b"\0\0"
        sections += _pack("I", len(by_tag[tag]), "body_length") + by_tag[tag]
    ctx = {"total_length": RECORD_FIXED_SIZE + len(sections) + CRC_SIZE}
    fixed = _write_fields(RECORD_FIXED, {k: desc[k] for k in fixed_keys if k in desc}, "record", ctx)
    body = fixed + bytes(sections)
    record = body + struct.pack("<I", crc32c(body))
    if check:
        decode_record(record)  # the decoder's rules are the encoder's
    return record
