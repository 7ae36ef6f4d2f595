"""The codec through the native module: published check values, framing
on a damaged stream, and errors that name what is wrong."""

from __future__ import annotations

import copy
import random
import struct

import pytest

from dotcal import _native
from dotcal.device import protocol
from dotcal.device.protocol import FrameDecoder, MessageType
from test_vectors import GOLDEN, GOLDEN_CALIB


def test_crc32c_check_values() -> None:
    assert protocol.crc32c(b"123456789") == 0xE3069283
    assert protocol.crc32c(bytes(32)) == 0x8A9136AA
    assert protocol.crc32c(b"\xff" * 32) == 0x62A8AB43
    assert protocol.crc32c(bytes(range(32))) == 0x46DD794E


def test_cobs_published_examples() -> None:
    pairs = [
        (b"\x00", b"\x01\x01"),
        (b"\x11\x22\x00\x33", b"\x03\x11\x22\x02\x33"),
        (b"\x11\x00\x00\x00", b"\x02\x11\x01\x01\x01"),
        (bytes(range(1, 255)), b"\xff" + bytes(range(1, 255))),
        (bytes(range(255)), b"\x01\xff" + bytes(range(1, 255))),
    ]
    for raw, enc in pairs:
        assert _native.cobs_encode(raw) == enc
        assert _native.cobs_decode(enc) == raw
    with pytest.raises(ValueError, match="runs past"):
        _native.cobs_decode(b"\x05\x11")


def test_enums_match_the_native_tables() -> None:
    assert {m.name: int(m) for m in MessageType} == _native.MESSAGE_TYPES
    assert {m.name: int(m) for m in protocol.NakCode} == _native.NAK_CODES
    assert protocol.PROTOCOL_VERSION == 1


def test_frame_layout_by_hand() -> None:
    wire = _native.frame_encode("ACK", 0x0102, b"\xaa\x00\xbb")
    assert wire[0] == 0 and wire[-1] == 0 and 0 not in wire[1:-1]
    body = _native.cobs_decode(wire[1:-1])
    version, mtype, seq, length = struct.unpack_from("<BBHI", body)
    assert (version, mtype, seq, length) == (1, 0x0B, 0x0102, 3)
    assert body[8:11] == b"\xaa\x00\xbb"
    assert struct.unpack_from("<I", body, 11)[0] == protocol.crc32c(body[:11])


def test_damaged_stream_returns_every_good_frame() -> None:
    rng = random.Random(5)
    limit = 2000
    dec = FrameDecoder(max_payload=limit)
    good: list[tuple[int, int, bytes]] = []
    stream = bytearray()
    bad = {"garbage": 0, "cut": 0, "flip": 0, "oversize": 0}
    for i in range(150):
        kind = list(bad)[i % 4]
        if kind == "garbage":
            stream += bytes(rng.randrange(1, 256) for _ in range(rng.randrange(1, 200)))
        elif kind == "cut":
            w = _native.frame_encode(3, 1, rng.randbytes(rng.randrange(0, 300)))
            stream += w[: rng.randrange(2, len(w) - 1)]
        elif kind == "flip":
            w = bytearray(_native.frame_encode(4, 1, rng.randbytes(rng.randrange(0, 300))))
            while True:
                at, mask = rng.randrange(1, len(w) - 1), 1 << rng.randrange(8)
                if w[at] ^ mask:
                    break
            w[at] ^= mask
            stream += w
        else:
            stream += _native.frame_encode(5, 1, rng.randbytes(limit + 1 + rng.randrange(3000)))
        bad[kind] += 1
        frame = (
            rng.randrange(1, 16),
            rng.randrange(65536),
            rng.randbytes(rng.randrange(0, limit + 1)),
        )
        good.append(frame)
        stream += _native.frame_encode(*frame)
    native = _native.FrameDecoder(limit)
    got: list[tuple[int, int, bytes]] = []
    at = 0
    while at < len(stream):
        n = rng.randrange(1, 500)
        got += native.feed(bytes(stream[at : at + n]))
        at += n
    assert got == good
    s = native.stats
    assert s["frames"] == len(good)
    assert s["oversize"] == bad["oversize"]
    assert s["cobs_errors"] + s["crc_errors"] + s["too_short"] == bad["garbage"] + bad["cut"] + bad["flip"]
    assert s["bad_version"] == 0 and s["bad_length"] == 0
    # The typed wrapper: frames of unknown type or bad payload come back flagged.
    msgs = dec.feed(_native.frame_encode(0x40, 9, b"") + _native.frame_encode("ACK", 10, b"\x01"))
    assert [(m.seq, m.error is not None) for m in msgs] == [(9, True), (10, True)]
    assert "ACK: short" in (msgs[1].error or "")
    assert dec.stats["bad_payloads"] == 2


def test_decoder_limit_is_checked() -> None:
    with pytest.raises(ValueError, match="over the protocol limit"):
        _native.FrameDecoder(protocol.FRAME_MAX_PAYLOAD + 1)
    with pytest.raises(ValueError, match="over the limit"):
        _native.frame_encode(1, 0, bytes(protocol.FRAME_MAX_PAYLOAD + 1))


def test_every_golden_message_round_trips_through_frames() -> None:
    dec = FrameDecoder()
    wire = b"".join(protocol.encode_frame(t, seq, f) for t, seq, f in GOLDEN.values())
    msgs = dec.feed(wire)
    assert [(m.type, m.seq, m.fields) for m in msgs] == [(t, seq, f) for t, seq, f in GOLDEN.values()]


@pytest.mark.parametrize(
    ("mtype", "change", "error"),
    [
        ("SET_TARGET", {"spec": "dots:9x:30"}, "SET_TARGET: target"),
        ("START_STREAM", {"mode": "fast"}, "'mode' must be"),
        ("HELLO", {"host_version": "x" * 33}, "at most 32 bytes"),
        ("HELLO", {"host_version": "a\0b"}, "without NUL"),
        ("ACK", {"acked_type": 0x40}, "ACK: range"),
        ("NAK", {"code": 0}, "NAK: range"),
        ("LOG", {"level": 9}, "LOG: range"),
        ("STATS", {"detect_mean_us": 10**6}, "STATS: range"),
        ("INFO", {"capabilities": 0x100}, "INFO: reserved"),
        ("INFO", {"width": 0}, "INFO: range"),
        ("CALIB", {"slot": 2}, "CALIB: range"),
        ("WRITE_CALIB", {"record": b"DCAL" + bytes(200)}, "calib"),
        ("HELLO", {"extra": 1}, "unknown key 'extra'"),
    ],
)
def test_encode_errors_are_named(mtype: str, change: dict, error: str) -> None:
    fields = next(copy.deepcopy(f) for t, _, f in GOLDEN.values() if t.name == mtype)
    fields.update(change)
    with pytest.raises(ValueError, match=error):
        protocol.encode_payload(mtype, fields)


def test_missing_key_and_wrong_type() -> None:
    with pytest.raises(ValueError, match="missing key 'host_version'"):
        protocol.encode_payload("HELLO", {})
    with pytest.raises(TypeError, match="must be an int"):
        protocol.encode_payload("ACK", {"acked_type": "8", "acked_seq": 1, "value": 0})


def test_dots_errors() -> None:
    _, _, fields = GOLDEN["dots.bin"]
    bad = copy.deepcopy(fields)
    bad["dots"][1]["u"] = 5000.0  # outside the 1640 px image
    with pytest.raises(ValueError, match="DOTS: range"):
        protocol.encode_payload("DOTS", bad)
    bad = copy.deepcopy(fields)
    bad["dots"] = bad["dots"][::-1]  # not row-major
    with pytest.raises(ValueError, match="DOTS: range"):
        protocol.encode_payload("DOTS", bad)
    bad = copy.deepcopy(fields)
    del bad["dots"][0]["x_mm"]
    with pytest.raises(ValueError, match="missing key 'x_mm'"):
        protocol.encode_payload("DOTS", bad)
    payload = protocol.encode_payload("DOTS", fields)
    with pytest.raises(ValueError, match="DOTS: trailing"):
        protocol.decode_payload("DOTS", payload + b"\0")
    with pytest.raises(ValueError, match="DOTS: short"):
        protocol.decode_payload("DOTS", payload[:-1])


def test_q16_values_are_rounded_to_1_65536() -> None:
    _, _, fields = GOLDEN["dots.bin"]
    f = copy.deepcopy(fields)
    f["dots"][0]["u"] = 100.123456789
    back = protocol.decode_payload("DOTS", protocol.encode_payload("DOTS", f))
    assert back["dots"][0]["u"] == round(100.123456789 * 65536) / 65536
    assert abs(back["dots"][0]["u"] - 100.123456789) <= 0.5 / 65536


def test_calib_validate_names_the_problem() -> None:
    rec = bytearray(protocol.encode_calib(GOLDEN_CALIB))
    protocol.validate_calib(bytes(rec))
    rec[100] ^= 1
    with pytest.raises(ValueError, match="calibration record: crc"):
        protocol.validate_calib(bytes(rec))
    with pytest.raises(ValueError, match="calibration record: magic"):
        protocol.validate_calib(b"XCAL" + bytes(rec[4:]))
    with pytest.raises(ValueError, match="calibration record: short"):
        protocol.validate_calib(bytes(rec[:50]))
    for key, value, error in [
        ("fx", 0.5, "focal"),
        ("cx", -500.0, "principal"),
        ("width", 0, "image_size"),
        ("skew", 10000.0, "skew"),
    ]:
        c = copy.deepcopy(GOLDEN_CALIB)
        c[key] = value
        with pytest.raises(ValueError, match=f"calibration record: {error}"):
            protocol.encode_calib(c)
    c = copy.deepcopy(GOLDEN_CALIB)
    c["pose"]["rotation"][0] = 1.0
    with pytest.raises(ValueError, match="calibration record: pose"):
        protocol.encode_calib(c)
    c = copy.deepcopy(GOLDEN_CALIB)
    c["table"]["nodes_x"] = 10
    with pytest.raises(ValueError, match="offsets"):
        protocol.encode_calib(c)
    c["table"]["offsets"] = c["table"]["offsets"][:90]
    with pytest.raises(ValueError, match="calibration record: table"):
        protocol.encode_calib(c)
    c = copy.deepcopy(GOLDEN_CALIB)
    c["model"] = "opencv5"
    with pytest.raises(ValueError, match="5 coefficients"):
        protocol.encode_calib(c)


def project(k: dict, x: float, y: float) -> tuple[float, float]:
    """OpenCV's rational model, written out here (the test's own reference)."""
    k1, k2, p1, p2, k3, k4, k5, k6 = k["dist"]
    r2 = x * x + y * y
    radial = (1 + k1 * r2 + k2 * r2**2 + k3 * r2**3) / (1 + k4 * r2 + k5 * r2**2 + k6 * r2**3)
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return k["fx"] * xd + k["skew"] * yd + k["cx"], k["fy"] * yd + k["cy"]


def test_intrinsics_quantisation_is_far_below_a_micro_pixel() -> None:
    """Q32.32 intrinsics and Q16.48 distortion: the projection of every
    corner of a 4096 x 3072 image moves by far less than 1e-6 px."""
    rng = random.Random(1)
    worst = 0.0
    tried = 0
    while tried < 300:
        c = copy.deepcopy(GOLDEN_CALIB)
        c.update(width=4096, height=3072, pose=None, table=None)
        c["fx"] = rng.uniform(1000, 8000)
        c["fy"] = c["fx"] * rng.uniform(0.95, 1.05)
        c["cx"], c["cy"], c["skew"] = (
            rng.uniform(1800, 2300),
            rng.uniform(1300, 1800),
            rng.uniform(-1, 1),
        )
        k = [
            rng.uniform(-1, 1),
            rng.uniform(-1, 1),
            rng.uniform(-0.01, 0.01),
            rng.uniform(-0.01, 0.01),
        ]
        k.append(rng.uniform(-1, 1))
        k += [
            k[0] + rng.uniform(-0.5, 0.5),
            k[1] + rng.uniform(-0.5, 0.5),
            k[4] + rng.uniform(-0.5, 0.5),
        ]
        c["dist"] = k
        corners = [((u - c["cx"]) / c["fx"], (v - c["cy"]) / c["fy"]) for u in (0, 4095) for v in (0, 3071)]
        r2s = [x * x + y * y for x, y in corners]
        if min(1 + k[5] * r + k[6] * r * r + k[7] * r**3 for r in r2s) < 0.5:
            continue  # a model whose denominator nears zero is not a lens
        tried += 1
        back = protocol.decode_calib(protocol.encode_calib(c))
        for x, y in corners:
            a, b = project(c, x, y), project(back, x, y)
            worst = max(worst, abs(a[0] - b[0]), abs(a[1] - b[1]))
    print(f"worst projection change from quantisation: {worst:.3g} px")
    assert worst < 5e-8  # 20x below the 1e-6 px requirement in the worst case drawn


def test_a_nak_code_newer_than_the_host_is_reported_by_number() -> None:
    """NAK codes may be added without a version bump (PROTOCOL.md, version
    rules): an older host decodes one it cannot name and says its number."""
    from dotcal.device.link import NakError

    payload = bytes([int(protocol.MessageType.WRITE_CALIB), 7, 0, 200, 0]) + bytes([4]) + b"busy"
    fields = protocol.decode_payload(protocol.MessageType.NAK, payload)
    assert fields["code"] == 200 and fields["text"] == "busy"
    err = NakError("/dev/x", protocol.MessageType.WRITE_CALIB, fields["code"], fields["text"])
    assert "code 200" in str(err) and "busy" in str(err)
    assert protocol.encode_payload(protocol.MessageType.NAK, fields) == payload
    with pytest.raises(ValueError):
        protocol.encode_payload(protocol.MessageType.NAK, dict(fields, code=0))
