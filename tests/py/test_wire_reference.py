"""The golden vectors against an independent reference of the wire format.

tests/py/wire_reference.py is written from common/PROTOCOL.md alone and
shares no code with the C codec. For every file in tests/vectors/ this module
requires:

- the reference decodes it, field by field, to the description written out
  below (the values of tests/vectors/README.md and tests/c/common/golden.h),
  and encodes that description back to the identical bytes;
- the host codec (dotcal.device.protocol, the C codec through dotcal._native)
  decodes the file to the same values and encodes the reference's
  description to the file's bytes;
- the C vector program accepts the bytes the reference writes;
- any changed byte fails the reference check, and the C program, whatever
  the environment holds.
"""

from __future__ import annotations

import hashlib
import os
import random
import re
import shutil
import subprocess
from collections.abc import Callable, Mapping
from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest

import wire_reference as ref
from dotcal import _native
from dotcal.device import protocol

ROOT = Path(__file__).resolve().parents[2]
VECTORS = ROOT / "tests" / "vectors"
PROTOCOL_MD = ROOT / "common" / "PROTOCOL.md"
C_VECTOR_TEST = ROOT / "build" / "native" / "tests" / "common" / "test_vectors"
RECORD_FILE = "calib_record.bin"
Q16 = Fraction(1, 1 << 16)  # one step of Q16.16
Q32 = Fraction(1, 1 << 32)  # one step of Q32.32


# ---- the expected descriptions, written out ----------------------------------------


def table_offsets() -> list[dict[str, Fraction]]:
    """11 x 9 nodes, row-major: du = (i - 5)(|j - 4| + 1)/8, dv = 3 (j - 4)(|i - 5| + 1)/16 px."""
    return [
        {
            "du": Fraction((i - 5) * (abs(j - 4) + 1), 8),
            "dv": Fraction(3 * (j - 4) * (abs(i - 5) + 1), 16),
        }
        for j in range(9)
        for i in range(11)
    ]


RECORD: dict[str, Any] = {
    "sequence": 7,
    "serial": "DC-0001",
    "width": 640,
    "height": 480,
    "model": "rational8",
    "fx": 800.5,
    "fy": 801.0625,
    "cx": 319.75,
    "cy": 241.125,
    "skew": 0,
    "dist": [
        -0.2109375,
        0.09375,
        0.0009765625,
        -0.00048828125,
        -0.03125,
        0.125,
        -0.0625,
        12.5,
    ],
    "pose": {
        "rotation": [0, -1, 0, 1, 0, 0, 0, 0, 1],
        "translation_mm": [-120.5, -80.5, 500.125],
    },
    "table": {"step_px": 64, "nodes_x": 11, "nodes_y": 9, "offsets": table_offsets()},
}

# Q16.16 values of the DOTS vector that are not short decimals.
RESIDUAL = Fraction(3276, 65536)  # 1/20 px, truncated to Q16.16
RADIUS_MM = Fraction(314572, 65536)  # 4.8 mm, truncated to Q16.16

DOTS = [
    {
        "row": 0,
        "col": 0,
        "u": 100.5,
        "v": 200.25,
        "major": 20,
        "minor": 18,
        "angle_deg": 30,
        "residual": RESIDUAL,
        "contrast": 150,
        "edge_points": 64,
        "x_mm": 0,
        "y_mm": 0,
        "radius_mm": RADIUS_MM,
    },
    {
        "row": 0,
        "col": 1,
        "u": 160.5,
        "v": 207.25,
        "major": 20 + Fraction(1234, 65536),
        "minor": 18,
        "angle_deg": 75,
        "residual": RESIDUAL,
        "contrast": 149,
        "edge_points": 65,
        "x_mm": -24,
        "y_mm": 0,
        "radius_mm": RADIUS_MM,
    },
    {
        "row": 1,
        "col": 3,
        "u": 220.5,
        "v": 214.25,
        "major": 20 + Fraction(2468, 65536),
        "minor": 18,
        "angle_deg": 120,
        "residual": RESIDUAL,
        "contrast": 148,
        "edge_points": 66,
        "x_mm": -48,
        "y_mm": 24,
        "radius_mm": RADIUS_MM,
    },
]

# The last chunk of a 518 x 388 preview: bytes 37 i + 11 (mod 256).
PREVIEW_DATA = bytes((37 * i + 11) % 256 for i in range(300))

# file -> (message type, seq, description)
EXPECTED: dict[str, tuple[str, int, dict[str, Any]]] = {
    "hello.bin": ("HELLO", 1, {"host_version": "dotcal 0.1.0"}),
    "hello_utf8.bin": ("HELLO", 0xFFFF, {"host_version": "dötcal ✓"}),
    "info.bin": (
        "INFO",
        1,
        {
            "serial": "DC-0001",
            "firmware_version": "0.1.0",
            "protocol_version": 1,
            "board": "emulator",
            "sensor": "imx219",
            "width": 1640,
            "height": 1232,
            "calib_present": True,
            "calib_sequence": 7,
            "calib_crc": 0x1234ABCD,
            "max_rate_mfps": 30000,
            "capabilities": {"trigger", "measure"},
        },
    ),
    "set_target.bin": ("SET_TARGET", 2, {"spec": "dots:8x6:24:d9.6"}),
    "start_stream.bin": (
        "START_STREAM",
        3,
        {"mode": "trigger", "flags": {"measure"}, "max_rate_mfps": 15000},
    ),
    "stop_stream.bin": ("STOP_STREAM", 4, {}),
    "capture.bin": ("CAPTURE", 5, {}),
    "dots.bin": (
        "DOTS",
        0xBEEF,
        {
            "frame_id": 123456,
            "timestamp_us": 0x0001020304050607,
            "status": "PARTIAL",
            "reason": "NONE",
            "flags": {"measured"},
            "detect_time_us": 8421,
            "width": 1640,
            "height": 1232,
            "candidate_count": 5,
            "dots": DOTS,
        },
    ),
    "dots_not_found.bin": (
        "DOTS",
        0xBEF0,
        {
            "frame_id": 123457,
            "timestamp_us": 0x0001020304060000,
            "status": "NOT_FOUND",
            "reason": "NO_GRID",
            "flags": set(),
            "detect_time_us": 5012,
            "width": 1640,
            "height": 1232,
            "candidate_count": 2,
            "dots": [],
        },
    ),
    "write_calib.bin": ("WRITE_CALIB", 6, {"record": RECORD, "tag": b""}),
    "read_calib.bin": ("READ_CALIB", 7, {}),
    "calib.bin": ("CALIB", 7, {"slot": "B", "record": RECORD}),
    "ack.bin": ("ACK", 6, {"acked_type": 0x08, "acked_seq": 6, "value": 0xCAFEF00D}),
    "nak.bin": (
        "NAK",
        2,
        {
            "acked_type": 0x03,
            "acked_seq": 2,
            "code": "BAD_TARGET",
            "text": "expected ROWS after 'x'",
        },
    ),
    "log.bin": (
        "LOG",
        8,
        {
            "level": "warn",
            "uptime_ms": 3723004,
            "text": "sensor at 71 °C, slowing to 10 fps",
        },
    ),
    "get_stats.bin": ("GET_STATS", 9, {}),
    "stats.bin": (
        "STATS",
        9,
        {
            "frames": 1000,
            "dropped": 3,
            "detect_mean_us": 8100,
            "detect_max_us": 12050,
            "rate_mfps": 29970,
            "uptime_ms": 3 * 86400000,
            "link": {
                "frames": 250,
                "cobs_errors": 1,
                "crc_errors": 2,
                "oversize": 3,
                "too_short": 4,
                "bad_version": 5,
                "bad_length": 6,
            },
        },
    ),
    "provision_key.bin": (
        "PROVISION_KEY",
        10,
        {"key": bytes(range(32)), "tag": b"\xa5" * 32},
    ),
    "preview.bin": ("PREVIEW", 11, {"max_width": 640, "max_chunk": 4096, "max_rate_mfps": 5000}),
    "preview_chunk.bin": (
        "PREVIEW_CHUNK",
        0xBEF1,
        {
            "frame_id": 123456,
            "width": 518,
            "height": 388,
            "scale": 5,
            "offset": 518 * 388 - 300,
            "data": PREVIEW_DATA,
        },
    ),
}


def vector_names() -> list[str]:
    return sorted(p.name for p in VECTORS.glob("*.bin"))


def vector(name: str) -> bytes:
    path = VECTORS / name
    assert path.is_file(), f"golden vector {path} is missing"
    return path.read_bytes()


def reference_check(name: str, data: bytes) -> str | None:
    """None when data is exactly the golden vector `name` by the reference
    alone: it decodes to the expected description and that description
    encodes to the same bytes."""
    try:
        if name == RECORD_FILE:
            if ref.decode_record(data) != RECORD:
                return "decodes to another record"
            return None if ref.encode_record(RECORD) == data else "the record re-encodes differently"
        t, seq, fields = EXPECTED[name]
        got = ref.decode_frame(data)
        if (got.type, got.seq, got.fields) != (t, seq, fields):
            return f"decodes to another message: {got}"
        return None if ref.encode_frame(t, seq, fields) == data else "re-encodes differently"
    except ref.WireError as exc:
        return f"refused: {exc}"


# ---- the host's view of a reference description --------------------------------------
# dotcal.device.protocol names some fields differently (auth_tag, measure/partial
# booleans, numbers for enumerations) and leaves out what follows from
# others; these functions translate, so both codecs can be compared.


def _num(x: Any) -> Any:
    """A float for a Fraction (exact for the golden values), else x."""
    if isinstance(x, Fraction):
        assert float(x) == x, f"{x} is not exact in a float"
        return float(x)
    return x


def _number(names: Mapping[int, str], name: str | int) -> int:
    return name if isinstance(name, int) else {n: k for k, n in names.items()}[name]


def _bits(names: Mapping[int, str], flags: set[str] | frozenset[str]) -> int:
    return sum(1 << b for b, n in names.items() if n in flags)


def host_record(rec: Mapping[str, Any]) -> dict[str, Any]:
    used = ref.MODEL_COEFFICIENTS[rec["model"]]
    out = {k: _num(rec[k]) for k in ("sequence", "serial", "width", "height", "model")}
    out |= {k: _num(rec[k]) for k in ("fx", "fy", "cx", "cy", "skew")}
    out["dist"] = [_num(k) for k in rec["dist"][:used]]
    pose = rec.get("pose")
    out["pose"] = (
        None if pose is None else {k: [_num(x) for x in pose[k]] for k in ("rotation", "translation_mm")}
    )
    table = rec.get("table")
    out["table"] = (
        None
        if table is None
        else {
            "step_px": table["step_px"],
            "nodes_x": table["nodes_x"],
            "nodes_y": table["nodes_y"],
            "offsets": [(_num(o["du"]), _num(o["dv"])) for o in table["offsets"]],
        }
    )
    return out


def _host_dots(m: Mapping[str, Any]) -> dict[str, Any]:
    out = {k: v for k, v in m.items() if k not in ("flags", "dots")}
    out["status"] = _number(ref.DETECT_STATUS, m["status"])
    out["reason"] = _number(ref.DETECT_REASON, m["reason"])
    out["measured"] = "measured" in m["flags"]
    out["dots"] = [{k: _num(v) for k, v in d.items()} for d in m["dots"]]
    return out


HOST_VIEW: dict[str, Callable[[Mapping[str, Any]], dict[str, Any]]] = {
    "INFO": lambda m: dict(m, capabilities=_bits(ref.CAPABILITIES, m["capabilities"])),
    "START_STREAM": lambda m: {
        "mode": m["mode"],
        "measure": "measure" in m["flags"],
        "partial": "partial" in m["flags"],
        "max_rate_mfps": m["max_rate_mfps"],
    },
    "DOTS": _host_dots,
    "WRITE_CALIB": lambda m: {
        "record": ref.encode_record(m["record"]),
        "auth_tag": m["tag"],
    },
    "CALIB": lambda m: {
        "record": ref.encode_record(m["record"]),
        "slot": "AB".index(m["slot"]),
    },
    "NAK": lambda m: dict(m, code=_number(ref.NAK_CODE, m["code"])),
    "LOG": lambda m: dict(m, level=_number(ref.LOG_LEVEL, m["level"])),
    "PROVISION_KEY": lambda m: {"key": m["key"], "auth_tag": m["tag"]},
}


def host_view(t: str, fields: Mapping[str, Any]) -> dict[str, Any]:
    return HOST_VIEW.get(t, dict)(fields)


def host_decoded_record(record: bytes) -> dict[str, Any]:
    got = protocol.decode_calib(record)
    assert got.pop("crc") == ref.crc32c(record[:-4])
    if got["table"] is not None:
        got["table"]["offsets"] = [tuple(p) for p in got["table"]["offsets"]]
    return got


# ---- the reference covers the specification -----------------------------------------


def test_reference_has_every_type_of_protocol_md() -> None:
    text = PROTOCOL_MD.read_text(encoding="utf-8")
    listed = {
        name: int(number, 16)
        for number, name in re.findall(r"^\| 0x([0-9A-F]{2}) \| ([A-Z_]+)\s*\|", text, re.MULTILINE)
    }
    assert len(listed) >= 16, "the message type table of PROTOCOL.md section 2 was not found"
    assert {m.name: m.type for m in ref.MESSAGES.values()} == listed
    assert {t.name: int(t) for t in protocol.MessageType} == listed


def test_every_type_has_a_golden_vector() -> None:
    assert set(vector_names()) == set(EXPECTED) | {RECORD_FILE}
    assert {t for t, _, _ in EXPECTED.values()} == set(ref.MESSAGES)


def test_reference_crc_and_cobs() -> None:
    assert ref.crc32c(b"123456789") == 0xE3069283  # PROTOCOL.md's check value
    assert ref.crc32c(b"") == 0
    run = bytes(range(1, 255))
    cases = {
        b"": b"\x01",
        b"\x00": b"\x01\x01",
        b"\x11\x22\x00\x33": b"\x03\x11\x22\x02\x33",
        b"\x00\x00": b"\x01\x01\x01",
        run: b"\xff" + run,  # a last full group is not followed by an empty one
        run + b"\x00": b"\xff" + run + b"\x01\x01",
        run + b"\xff": b"\xff" + run + b"\x02\xff",
    }
    for block, encoded in cases.items():
        assert ref.cobs_encode(block) == encoded, block[:4]
        assert ref.cobs_decode(encoded) == block
    rng = random.Random(3)
    for k in (1, 253, 254, 255, 508, 509, 1000):
        for alphabet in ((0,), (1, 2, 255), (0, 7, 7, 7)):
            block = bytes(rng.choice(alphabet) for _ in range(k))
            enc = ref.cobs_encode(block)
            assert 0 not in enc and len(enc) <= k + k // 254 + 1
            assert ref.cobs_decode(enc) == block
    with pytest.raises(ref.WireError, match="runs past"):
        ref.cobs_decode(b"\x05\x01\x02")


# ---- the reference against the committed bytes ----------------------------------------


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_reference_decodes_vector(name: str) -> None:
    t, seq, fields = EXPECTED[name]
    got = ref.decode_frame(vector(name))
    assert (got.type, got.seq) == (t, seq)
    assert got.fields == fields


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_reference_encodes_vector(name: str) -> None:
    t, seq, fields = EXPECTED[name]
    assert ref.encode_frame(t, seq, fields) == vector(name)


def test_reference_record() -> None:
    data = vector(RECORD_FILE)
    assert ref.decode_record(data) == RECORD
    assert ref.encode_record(RECORD) == data
    # fixed part, pose section, table section (its own 8-byte head, 99 nodes), CRC
    assert len(data) == 160 + (8 + 60) + (8 + 8 + 8 * 11 * 9) + 4


def test_records_inside_messages_are_the_record_file() -> None:
    data = vector(RECORD_FILE)
    for name in ("write_calib.bin", "calib.bin"):
        t, _, fields = EXPECTED[name]
        payload = ref.encode_payload(t, fields)
        assert data in payload, name


# ---- the host codec against the reference ---------------------------------------------


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_host_decodes_like_reference(name: str) -> None:
    data = vector(name)
    dec = protocol.FrameDecoder()
    got = dec.feed(data)
    assert dec.stats["frames"] == 1 and len(got) == 1 and got[0].error is None, got
    want = ref.decode_frame(data)
    assert (protocol.MessageType(got[0].type).name, got[0].seq) == (want.type, want.seq)
    assert got[0].fields == host_view(want.type, want.fields)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_host_encodes_reference_description(name: str) -> None:
    t, seq, fields = EXPECTED[name]
    assert protocol.encode_frame(t, seq, host_view(t, fields)) == vector(name)


def test_host_record_agrees_with_reference() -> None:
    data = vector(RECORD_FILE)
    assert host_decoded_record(data) == host_record(RECORD)
    assert protocol.encode_calib(host_record(RECORD)) == data
    for name in ("write_calib.bin", "calib.bin"):
        record = protocol.FrameDecoder().feed(vector(name))[0].fields["record"]
        assert host_decoded_record(record) == host_record(RECORD), name


def test_host_framing_of_any_payload_is_the_reference() -> None:
    """Framing alone, over payloads chosen to hit COBS group boundaries."""
    rng = random.Random(11)
    for n in [*range(40), *range(230, 262), *range(480, 520), 4096]:
        for alphabet in (range(1, 256), (0, 0, 1, 255), (0,)):
            payload = bytes(rng.choice(alphabet) for _ in range(n))
            for seq in (0, 0x0101, 0xFFFF):
                assert _native.frame_encode(7, seq, payload) == ref.frame_bytes(7, seq, payload), n


def test_host_receive_counters_are_the_reference() -> None:
    """Every single-byte change of every frame vector, through both receivers."""
    for name in sorted(EXPECTED):
        data = vector(name)
        for at in range(len(data)):
            for mask in (0x01, 0x80, 0xFF):
                bad = bytearray(data)
                bad[at] ^= mask
                dec = _native.FrameDecoder()
                frames = [(t, s, bytes(p)) for t, s, p in dec.feed(bytes(bad))]
                assert (frames, dict(dec.stats)) == ref.decode_stream(bytes(bad)), (
                    name,
                    at,
                    mask,
                )


def _judged(decode: Callable[[], Any]) -> tuple[bool, Any]:
    try:
        return True, decode()
    except ValueError as exc:  # ref.WireError is a ValueError too
        return False, str(exc)


def test_payload_changes_are_judged_alike() -> None:
    """Each single-bit change (lowest and highest bit of every byte) of every
    golden payload: the reference accepts it exactly when the host does, and
    then both read the same values. SET_TARGET's grammar belongs to the target
    parser, not to PROTOCOL.md, so there only the host may refuse more."""
    for name in sorted(EXPECTED):
        t, _, _ = EXPECTED[name]
        number = ref.MESSAGES[t].type
        _, _, payload = ref.open_block(ref.cobs_decode(vector(name)[1:-1]))
        record_at = payload.find(vector(RECORD_FILE)) if "record" in EXPECTED[name][2] else -1
        for at in range(len(payload)):
            if record_at >= 0 and record_at <= at < record_at + len(vector(RECORD_FILE)):
                continue  # the record's own rules: test_record_changes_are_judged_alike
            for mask in (0x01, 0x80):
                bad = bytearray(payload)
                bad[at] ^= mask
                b = bytes(bad)
                r_ok, r = _judged(lambda t=t, b=b: ref.decode_payload(t, b))
                h_ok, h = _judged(lambda n=number, b=b: _native.decode_message(n, b))
                where = (name, at, mask, r, h)
                if t == "SET_TARGET":
                    assert r_ok or not h_ok, where
                    continue
                assert r_ok == h_ok, where
                if r_ok:
                    assert h == host_view(t, r), where


def test_record_changes_are_judged_alike() -> None:
    """Each single-bit change of the record with its CRC made right again, so
    the field rules (not the CRC) decide."""
    data = vector(RECORD_FILE)
    for at in range(len(data) - 4):
        for mask in (0x01, 0x80):
            body = bytearray(data[:-4])
            body[at] ^= mask
            bad = bytes(body) + ref.crc32c(bytes(body)).to_bytes(4, "little")
            r_ok, r = _judged(lambda b=bad: ref.decode_record(b))
            h_ok, h = _judged(lambda b=bad: host_decoded_record(b))
            assert r_ok == h_ok, (at, mask, r, h)
            if r_ok:
                assert h == host_record(r), (at, mask)


# Edge cases of PROTOCOL.md's rules: a change to a golden description, and
# whether the specification allows the result. Both codecs must say the same.
Change = Callable[[dict[str, Any]], None]


def msg(**change: Any) -> Change:
    return lambda m: m.update(change)


def dot(i: int, **change: Any) -> Change:
    return lambda m: m["dots"][i].update(change)


EDGES: list[tuple[str, str, Change, bool]] = [
    ("dots.bin", "u at width - 0.5", dot(2, u=1639.5), True),
    ("dots.bin", "u past width - 0.5", dot(2, u=1639.5 + Q16), False),
    ("dots.bin", "u at -0.5", dot(0, u=-0.5), True),
    ("dots.bin", "v below -0.5", dot(0, v=-0.5 - Q16), False),
    ("dots.bin", "angle just under 180", dot(0, angle_deg=180 - Q16), True),
    ("dots.bin", "angle 180", dot(0, angle_deg=180), False),
    ("dots.bin", "row 99", dot(2, row=99), True),
    ("dots.bin", "col 100", dot(2, col=100), False),
    ("dots.bin", "a repeated board position", dot(1, col=0), False),
    ("dots.bin", "minor = major", dot(0, minor=20), True),
    ("dots.bin", "minor > major", dot(0, minor=20 + Q16), False),
    ("dots.bin", "a negative radius", dot(0, radius_mm=-Q16), False),
    ("dots.bin", "FOUND with no dots", msg(status="FOUND", dots=[]), True),
    ("dots.bin", "a reason without NOT_FOUND", msg(reason="NO_GRID"), False),
    ("dots_not_found.bin", "NOT_FOUND without a reason", msg(reason="NONE"), False),
    ("info.bin", "width 8192", msg(width=8192), True),
    ("info.bin", "width 8193", msg(width=8193), False),
    ("info.bin", "protocol_version 0", msg(protocol_version=0), False),
    ("info.bin", "a 32-byte serial", msg(serial="S" * 32), True),
    ("info.bin", "a 33-byte serial", msg(serial="S" * 33), False),
    ("info.bin", "a sequence, no calibration", msg(calib_present=False), False),
    (
        "info.bin",
        "no calibration",
        msg(calib_present=False, calib_sequence=0, calib_crc=0),
        True,
    ),
    ("stats.bin", "mean = max", msg(detect_mean_us=12050), True),
    ("stats.bin", "mean > max", msg(detect_mean_us=12051), False),
    ("ack.bin", "ACK of PROVISION_KEY", msg(acked_type=0x10), True),
    ("ack.bin", "ACK of PREVIEW", msg(acked_type=0x11), True),
    ("ack.bin", "ACK of an unknown type", msg(acked_type=0x13), False),
    ("nak.bin", "NAK of an unknown type", msg(acked_type=0xFF), True),
    ("log.bin", "a 255-byte text", msg(text="t" * 255), True),
    ("log.bin", "a text holding NUL", msg(text="a\0b"), False),
    ("write_calib.bin", "a 64-byte tag", msg(tag=b"t" * 64), True),
    ("write_calib.bin", "a 65-byte tag", msg(tag=b"t" * 65), False),
    ("provision_key.bin", "a 16-byte key", msg(key=b"k" * 16), True),
    ("provision_key.bin", "a 15-byte key", msg(key=b"k" * 15), False),
    ("provision_key.bin", "a 65-byte key", msg(key=b"k" * 65), False),
    ("preview.bin", "previews off", msg(max_width=0, max_chunk=0, max_rate_mfps=0), True),
    ("preview.bin", "off with a rate", msg(max_width=0, max_chunk=0), False),
    ("preview.bin", "off with a chunk size", msg(max_width=0, max_rate_mfps=0), False),
    ("preview.bin", "max_width 16", msg(max_width=16), True),
    ("preview.bin", "max_width 15", msg(max_width=15), False),
    ("preview.bin", "max_width 1024", msg(max_width=1024), True),
    ("preview.bin", "max_width 1025", msg(max_width=1025), False),
    ("preview.bin", "max_chunk 64", msg(max_chunk=64), True),
    ("preview.bin", "max_chunk 63", msg(max_chunk=63), False),
    ("preview.bin", "max_chunk 4097", msg(max_chunk=4097), False),
    ("preview.bin", "10 previews a second", msg(max_rate_mfps=10000), True),
    ("preview.bin", "over 10 a second", msg(max_rate_mfps=10001), False),
    ("preview.bin", "a rate of 0", msg(max_rate_mfps=0), False),
    ("preview.bin", "one preview per 1000 s", msg(max_rate_mfps=1), True),
    ("preview_chunk.bin", "the first chunk", msg(offset=0), True),
    ("preview_chunk.bin", "a chunk past total_size", msg(offset=518 * 388 - 299), False),
    ("preview_chunk.bin", "4096 bytes", msg(offset=0, data=b"\x01" * 4096), True),
    ("preview_chunk.bin", "4097 bytes", msg(offset=0, data=b"\x01" * 4097), False),
    ("preview_chunk.bin", "no bytes", msg(data=b""), False),
    ("preview_chunk.bin", "1024 x 1024 at scale 8", msg(width=1024, height=1024, scale=8, offset=0), True),
    ("preview_chunk.bin", "a frame over 8192 px", msg(width=1024, height=1024, scale=9, offset=0), False),
    ("preview_chunk.bin", "height 1025", msg(width=1, height=1025, scale=1, offset=0), False),
    ("preview_chunk.bin", "width 0", msg(width=0, offset=0), False),
    ("preview_chunk.bin", "scale 0", msg(scale=0), False),
    (
        "preview_chunk.bin",
        "1 x 1 at scale 8192",
        msg(width=1, height=1, scale=8192, offset=0, data=b"\x07"),
        True,
    ),
]


@pytest.mark.parametrize(("name", "what", "change", "allowed"), EDGES, ids=[e[1] for e in EDGES])
def test_edges_of_the_rules(name: str, what: str, change: Change, allowed: bool) -> None:
    t = EXPECTED[name][0]
    fields = ref.decode_frame(vector(name)).fields
    change(fields)
    payload = ref.encode_payload(t, fields, check=False)
    r_ok, r = _judged(lambda: ref.decode_payload(t, payload))
    h_ok, h = _judged(lambda: _native.decode_message(ref.MESSAGES[t].type, payload))
    assert (r_ok, h_ok) == (allowed, allowed), (r, h)


def flat_table(step: int, nx: int, ny: int) -> dict[str, Any]:
    return {
        "step_px": step,
        "nodes_x": nx,
        "nodes_y": ny,
        "offsets": [{"du": 0, "dv": 0}] * (nx * ny),
    }


def rotation(*r: Any) -> dict[str, Any]:
    return {"pose": {**RECORD["pose"], "rotation": list(r)}}


RECORD_EDGES: list[tuple[str, dict[str, Any], bool]] = [
    ("fx = 1 px", {"fx": 1, "fy": 1}, True),
    ("fx under 1 px", {"fx": 1 - Q32, "fy": 1}, False),
    ("fx = 10^6 px", {"fx": 10**6, "fy": 10**6 / 4}, True),
    ("fx over 10^6 px", {"fx": 10**6 + Q32, "fy": 10**6}, False),
    ("aspect 1:4", {"fx": 200, "fy": 800}, True),
    ("aspect under 1:4", {"fx": 200 - Q32, "fy": 800}, False),
    ("cx = -width/4", {"cx": -160}, True),
    ("cx under -width/4", {"cx": -160 - Q32}, False),
    ("cy = 5 height/4", {"cy": 600}, True),
    ("cy over 5 height/4", {"cy": 600 + Q32}, False),
    ("skew = -fx", {"skew": -800.5}, True),
    ("skew over fx", {"skew": 800.5 + Q32}, False),
    ("opencv5 with k4..k6", {"model": "opencv5"}, False),
    ("opencv5", {"model": "opencv5", "dist": [*RECORD["dist"][:5], 0, 0, 0]}, True),
    ("serial of 32 bytes", {"serial": "S" * 32}, True),
    ("no sections", {"pose": None, "table": None}, True),
    ("an unknown section", {"section_7": b"abc"}, True),
    ("section tag 0", {"section_0": b""}, False),
    (
        "the plane behind",
        {"pose": {**RECORD["pose"], "translation_mm": [0, 0, 0]}},
        False,
    ),
    ("a reflection", rotation(0, -1, 0, 1, 0, 0, 0, 0, -1), False),
    (
        "rotation off by 2^-13",
        rotation(1, 0, 0, 0, 1, 0, Fraction(1, 8192), 0, 1),
        True,
    ),
    (
        "rotation off by 2^-11",
        rotation(1, 0, 0, 0, 1, 0, Fraction(1, 2048), 0, 1),
        False,
    ),
    (
        "an entry over 1",
        rotation(1 + Fraction(1, 1 << 30), 0, 0, 0, 1, 0, 0, 0, 1),
        False,
    ),
    (
        "a table that covers 641 px",
        {"width": 641, "table": flat_table(128, 6, 5)},
        True,
    ),
    ("a table short of 642 px", {"width": 642, "table": flat_table(128, 6, 5)}, False),
    ("table step 256", {"table": flat_table(256, 4, 3)}, True),
    ("table step 96", {"table": flat_table(96, 8, 6)}, False),
    ("table step 512", {"table": flat_table(512, 2, 2)}, False),
    ("one table column", {"table": flat_table(256, 1, 3)}, False),
    ("16384 table nodes", {"table": flat_table(8, 128, 128)}, True),
    (
        "an offset of max(width, height)",
        {"table": {**RECORD["table"], "offsets": [{"du": 640, "dv": -640}] * 99}},
        True,
    ),
    (
        "an offset over max(width, height)",
        {"table": {**RECORD["table"], "offsets": [{"du": 640 + Q16, "dv": 0}] * 99}},
        False,
    ),
]


@pytest.mark.parametrize(("what", "change", "allowed"), RECORD_EDGES, ids=[e[0] for e in RECORD_EDGES])
def test_edges_of_the_record_rules(what: str, change: dict[str, Any], allowed: bool) -> None:
    rec = {k: v for k, v in {**RECORD, **change}.items() if v is not None}
    data = ref.encode_record(rec, check=False)
    r_ok, r = _judged(lambda: ref.decode_record(data))
    h_ok, h = _judged(lambda: _native.calib_validate(data))
    assert (r_ok, h_ok) == (allowed, allowed), (r, h)


# ---- the C codec against the reference --------------------------------------------------


def run_c_vectors(vectors_dir: Path) -> subprocess.CompletedProcess[str]:
    assert C_VECTOR_TEST.is_file(), (
        f"the C vector test program {C_VECTOR_TEST} is not built (run `make c-build`)"
    )
    env = dict(os.environ, DOTCAL_VECTORS=str(vectors_dir))
    return subprocess.run(
        [str(C_VECTOR_TEST)],
        check=False,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


def write_reference_vectors(folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for name, (t, seq, fields) in EXPECTED.items():
        (folder / name).write_bytes(ref.encode_frame(t, seq, fields))
    (folder / RECORD_FILE).write_bytes(ref.encode_record(RECORD))


def test_c_program_accepts_what_the_reference_writes(tmp_path: Path) -> None:
    write_reference_vectors(tmp_path / "reference")
    result = run_c_vectors(tmp_path / "reference")
    assert result.returncode == 0, result.stdout + result.stderr
    result = run_c_vectors(VECTORS)
    assert result.returncode == 0, result.stdout + result.stderr


# ---- a changed byte is caught, whatever the environment ------------------------------------


def digest(folder: Path) -> str:
    h = hashlib.sha256()
    for p in sorted(folder.glob("*.bin")):
        h.update(p.name.encode() + b"\0" + p.read_bytes())
    return h.hexdigest()


@pytest.mark.parametrize("write_variable", [None, "1"], ids=["plain", "DOTCAL_WRITE_VECTORS=1"])
def test_any_changed_byte_fails_the_reference(
    write_variable: str | None, monkeypatch: pytest.MonkeyPatch
) -> None:
    if write_variable is None:
        monkeypatch.delenv("DOTCAL_WRITE_VECTORS", raising=False)
    else:
        monkeypatch.setenv("DOTCAL_WRITE_VECTORS", write_variable)
    before = digest(VECTORS)
    checked = 0
    for name in vector_names():
        data = vector(name)
        assert reference_check(name, data) is None, name
        for at in range(len(data)):
            for mask in (0x01, 0x80):
                bad = bytearray(data)
                bad[at] ^= mask
                assert reference_check(name, bytes(bad)) is not None, (name, at, mask)
                checked += 1
    assert checked == 2 * sum(len(vector(n)) for n in vector_names())
    assert digest(VECTORS) == before


def test_changed_byte_fails_the_c_program_with_the_write_variable_set(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The variable that used to make the C program rewrite the vectors: a
    corrupted copy still fails, and nothing is written, there or in tests/vectors."""
    monkeypatch.setenv("DOTCAL_WRITE_VECTORS", "1")
    before = digest(VECTORS)
    folder = tmp_path / "vectors"
    shutil.copytree(VECTORS, folder)
    for name in vector_names():
        data = vector(name)
        n = len(data)
        for at, mask in (
            (0, 0x01),
            (1, 0x80),
            (n // 2, 0x01),
            (n - 2, 0x80),
            (n - 1, 0x01),
        ):
            bad = bytearray(data)
            bad[at] ^= mask
            (folder / name).write_bytes(bytes(bad))
            result = run_c_vectors(folder)
            assert result.returncode != 0, f"C test passed with byte {at} of {name} changed"
            assert (folder / name).read_bytes() == bytes(bad), f"the C test rewrote {name}"
            assert reference_check(name, bytes(bad)) is not None
        (folder / name).write_bytes(data)
    assert digest(VECTORS) == before
    assert run_c_vectors(folder).returncode == 0
