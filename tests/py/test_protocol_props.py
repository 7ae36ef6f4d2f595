"""Round-trip properties with hypothesis: random messages of every type and
random calibration records survive encode -> frame -> stream decode ->
decode unchanged, and random bytes never decode to a non-canonical message."""

from __future__ import annotations

import math
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dotcal import _native
from dotcal.device import protocol
from dotcal.device.protocol import FrameDecoder
from dotcal.device.protocol import MessageType as T

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])

u16 = st.integers(0, 0xFFFF)
u32 = st.integers(0, 0xFFFFFFFF)
u64 = st.integers(0, 2**64 - 1)


def utf8_text(max_bytes: int) -> st.SearchStrategy[str]:
    chars = st.characters(blacklist_categories=("Cs",), blacklist_characters="\0")
    return st.text(chars, max_size=max_bytes).filter(lambda s: len(s.encode()) <= max_bytes)


def q16(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Floats on the Q16.16 grid, so a round trip is exact."""
    return st.integers(math.ceil(lo * 65536), math.floor(hi * 65536)).map(lambda v: v / 65536)


@st.composite
def specs(draw: st.DrawFn) -> str:
    kind = draw(st.sampled_from(["dots", "adots"]))
    cols, rows = draw(st.integers(2, 45)), draw(st.integers(2, 45))
    pitch = draw(st.integers(1, 999_999))
    spec = f"{kind}:{cols}x{rows}:{pitch // 1000}.{pitch % 1000:03d}".rstrip("0").rstrip(".")
    if draw(st.booleans()) and pitch > 1:
        d = draw(st.integers(1, pitch - 1))
        spec += f":d{d // 1000}.{d % 1000:03d}".rstrip("0").rstrip(".")
    if kind == "dots" and draw(st.booleans()):
        spec += ":marker"
    return spec


@st.composite
def dots_messages(draw: st.DrawFn) -> dict[str, Any]:
    width, height = draw(st.integers(1, 8192)), draw(st.integers(1, 8192))
    status = draw(st.sampled_from([0, 1, 2]))
    measured = draw(st.booleans())
    positions = sorted(draw(st.sets(st.tuples(st.integers(0, 99), st.integers(0, 99)), max_size=40)))
    if status == 2:
        positions = []
    dots = []
    for row, col in positions:
        minor = draw(q16(0, 500))
        d = {
            "row": row,
            "col": col,
            "u": draw(q16(-0.5, width - 0.5)),
            "v": draw(q16(-0.5, height - 0.5)),
            "major": draw(q16(minor, 1000)),
            "minor": minor,
            "angle_deg": draw(q16(0, 180 - 1 / 65536)),
            "residual": draw(q16(0, 100)),
            "contrast": draw(u16),
            "edge_points": draw(u16),
        }
        if measured:
            d.update(
                x_mm=draw(q16(-30000, 30000)),
                y_mm=draw(q16(-30000, 30000)),
                radius_mm=draw(q16(0, 1000)),
            )
        dots.append(d)
    return {
        "frame_id": draw(u32),
        "timestamp_us": draw(u64),
        "status": status,
        "reason": draw(st.integers(1, 8)) if status == 2 else 0,
        "measured": measured,
        "detect_time_us": draw(u32),
        "width": width,
        "height": height,
        "candidate_count": draw(u16),
        "dots": dots,
    }


def rotation_on_grid(q: tuple[float, float, float, float]) -> list[float]:
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    r = [
        1 - 2 * (y * y + z * z),
        2 * (x * y - w * z),
        2 * (x * z + w * y),
        2 * (x * y + w * z),
        1 - 2 * (x * x + z * z),
        2 * (y * z - w * x),
        2 * (x * z - w * y),
        2 * (y * z + w * x),
        1 - 2 * (x * x + y * y),
    ]
    return [round(v * 2**30) / 2**30 for v in r]


@st.composite
def calib_dicts(draw: st.DrawFn) -> dict[str, Any]:
    width, height = draw(st.integers(16, 8192)), draw(st.integers(16, 8192))
    fx_raw = draw(st.integers(2**32, 200_000 * 2**32))
    fy_raw = draw(st.integers(max(2**32, fx_raw // 4 + 1), fx_raw * 4 - 1))
    model = draw(st.sampled_from(["opencv5", "rational8"]))
    n = 5 if model == "opencv5" else 8
    c: dict[str, Any] = {
        "sequence": draw(u32),
        "serial": draw(utf8_text(32).filter(len)),
        "width": width,
        "height": height,
        "model": model,
        "fx": fx_raw / 2**32,
        "fy": fy_raw / 2**32,
        "cx": draw(st.integers(-(width * 2**32) // 4 + 1, width * 2**32 + (width * 2**32) // 4 - 1)) / 2**32,
        "cy": draw(st.integers(-(height * 2**32) // 4 + 1, height * 2**32 + (height * 2**32) // 4 - 1))
        / 2**32,
        "skew": draw(st.integers(-fx_raw, fx_raw)) / 2**32,
        "dist": [v / 2**48 for v in draw(st.lists(st.integers(-(2**53), 2**53), min_size=n, max_size=n))],
        "pose": None,
        "table": None,
    }
    if draw(st.booleans()):
        q = draw(
            st.tuples(*[st.floats(-1, 1) for _ in range(4)]).filter(lambda t: sum(v * v for v in t) > 0.01)
        )
        c["pose"] = {
            "rotation": rotation_on_grid(q),
            "translation_mm": [
                draw(st.integers(-(2**50), 2**50)) / 2**32,
                draw(st.integers(-(2**50), 2**50)) / 2**32,
                draw(st.integers(1, 2**50)) / 2**32,
            ],
        }
    if draw(st.booleans()):
        shift = draw(st.integers(2, 8))
        step = 1 << shift
        nx, ny = (width - 1 + step - 1) // step + 1, (height - 1 + step - 1) // step + 1
        extra_x, extra_y = draw(st.integers(0, 2)), draw(st.integers(0, 2))
        nx, ny = max(2, nx + extra_x), max(2, ny + extra_y)
        if nx <= 257 and ny <= 257 and nx * ny <= 4096:
            limit = max(width, height)
            offsets = draw(
                st.lists(
                    st.tuples(q16(-limit, limit), q16(-limit, limit)),
                    min_size=nx * ny,
                    max_size=nx * ny,
                )
            )
            c["table"] = {
                "step_px": step,
                "nodes_x": nx,
                "nodes_y": ny,
                "offsets": offsets,
            }
    return c


MESSAGES: dict[T, st.SearchStrategy[dict[str, Any]]] = {
    T.HELLO: st.fixed_dictionaries({"host_version": utf8_text(32)}),
    T.INFO: st.fixed_dictionaries(
        {
            "serial": utf8_text(32),
            "firmware_version": utf8_text(32),
            "protocol_version": st.integers(1, 255),
            "board": utf8_text(32),
            "sensor": utf8_text(32),
            "width": st.integers(1, 8192),
            "height": st.integers(1, 8192),
            "calib_present": st.just(True),
            "calib_sequence": u32,
            "calib_crc": u32,
            "max_rate_mfps": u32,
            "capabilities": st.integers(0, 3),
        }
    ),
    T.SET_TARGET: st.fixed_dictionaries({"spec": specs()}),
    T.START_STREAM: st.fixed_dictionaries(
        {
            "mode": st.sampled_from(["free_run", "trigger", "single"]),
            "measure": st.booleans(),
            "partial": st.booleans(),
            "max_rate_mfps": u32,
        }
    ),
    T.STOP_STREAM: st.just({}),
    T.CAPTURE: st.just({}),
    T.DOTS: dots_messages(),
    T.READ_CALIB: st.just({}),
    T.ACK: st.fixed_dictionaries({"acked_type": st.integers(1, 15), "acked_seq": u16, "value": u32}),
    T.NAK: st.fixed_dictionaries(
        {
            "acked_type": st.integers(0, 255),
            "acked_seq": u16,
            "code": st.integers(1, max(protocol.NakCode)),
            "text": utf8_text(255),
        }
    ),
    T.LOG: st.fixed_dictionaries({"level": st.integers(0, 3), "uptime_ms": u64, "text": utf8_text(255)}),
    T.GET_STATS: st.just({}),
    T.STATS: st.integers(0, 2**32 - 1).flatmap(
        lambda mx: st.fixed_dictionaries(
            {
                "frames": u32,
                "dropped": u32,
                "detect_mean_us": st.integers(0, mx),
                "detect_max_us": st.just(mx),
                "rate_mfps": u32,
                "uptime_ms": u64,
                # the camera's receive counters: the receiver's own (PROTOCOL.md 3.5)
                "link": st.fixed_dictionaries({k: u32 for k in _native.FrameDecoder().stats}),
            }
        )
    ),
}


def record_messages(t: T) -> st.SearchStrategy[dict[str, Any]]:
    record = calib_dicts().map(protocol.encode_calib)
    if t == T.WRITE_CALIB:
        return st.fixed_dictionaries({"record": record, "auth_tag": st.binary(max_size=64)})
    return st.fixed_dictionaries({"record": record, "slot": st.integers(0, 1)})


MESSAGES[T.WRITE_CALIB] = record_messages(T.WRITE_CALIB)
MESSAGES[T.CALIB] = record_messages(T.CALIB)
MESSAGES[T.PROVISION_KEY] = st.fixed_dictionaries(
    {"key": st.binary(min_size=16, max_size=64), "auth_tag": st.binary(max_size=64)}
)
MESSAGES[T.PREVIEW] = st.one_of(
    st.just({"max_width": 0, "max_chunk": 0, "max_rate_mfps": 0}),
    st.fixed_dictionaries(
        {
            "max_width": st.integers(16, 1024),
            "max_chunk": st.integers(64, 4096),
            "max_rate_mfps": st.integers(1, 10000),
        }
    ),
)


@st.composite
def preview_chunks(draw: st.DrawFn) -> dict[str, Any]:
    width, height = draw(st.integers(1, 1024)), draw(st.integers(1, 1024))
    scale = draw(st.integers(1, 8192 // max(width, height)))
    data = draw(st.binary(min_size=1, max_size=min(4096, width * height)))
    offset = draw(st.integers(0, width * height - len(data)))
    return {
        "frame_id": draw(u32),
        "width": width,
        "height": height,
        "scale": scale,
        "offset": offset,
        "data": data,
    }


MESSAGES[T.PREVIEW_CHUNK] = preview_chunks()


def test_every_type_has_a_strategy() -> None:
    assert set(MESSAGES) == set(T)


any_message = st.sampled_from(sorted(T)).flatmap(lambda t: st.tuples(st.just(t), MESSAGES[t]))


@SETTINGS
@given(st.lists(st.tuples(any_message, u16), min_size=1, max_size=6), st.integers(1, 64))
def test_messages_round_trip_through_a_chunked_stream(msgs: list, chunk: int) -> None:
    wire = b"".join(protocol.encode_frame(t, seq, fields) for (t, fields), seq in msgs)
    dec = FrameDecoder()
    got = dec.feed_all(wire[i : i + chunk] for i in range(0, len(wire), chunk))
    assert [(m.type, m.seq, m.fields, m.error) for m in got] == [(t, seq, f, None) for (t, f), seq in msgs]
    assert dec.stats["frames"] == len(msgs)


@SETTINGS
@given(calib_dicts())
def test_calibration_records_round_trip(c: dict[str, Any]) -> None:
    rec = protocol.encode_calib(c)
    protocol.validate_calib(rec)
    back = protocol.decode_calib(rec)
    assert back.pop("crc") == protocol.crc32c(rec[:-4])
    if back["table"] is not None:
        back["table"]["offsets"] = [tuple(p) for p in back["table"]["offsets"]]
    assert back == c
    assert protocol.encode_calib(back) == rec


@SETTINGS
@given(calib_dicts(), st.data())
def test_any_changed_byte_of_a_record_is_refused(c: dict[str, Any], data: st.DataObject) -> None:
    rec = bytearray(protocol.encode_calib(c))
    at = data.draw(st.integers(0, len(rec) - 1))
    rec[at] ^= data.draw(st.integers(1, 255))
    try:
        protocol.validate_calib(bytes(rec))
    except ValueError:
        return
    raise AssertionError(f"a record with byte {at} changed still validates")


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(sorted(T)), st.binary(max_size=80))
def test_random_payloads_decode_only_to_canonical_messages(t: T, payload: bytes) -> None:
    try:
        fields = protocol.decode_payload(t, payload)
    except ValueError as exc:
        assert str(exc).startswith(t.name + ": ")
        return
    assert protocol.encode_payload(t, fields) == payload


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=400), st.integers(1, 50))
def test_random_bytes_never_yield_a_frame(noise: bytes, chunk: int) -> None:
    dec = _native.FrameDecoder(1024)
    frames = []
    for i in range(0, len(noise), chunk):
        frames += dec.feed(noise[i : i + chunk])
    # A random chunk passes CRC-32C with probability 2^-32: none may appear.
    assert frames == []
    good = _native.frame_encode(1, 7, b"ok")
    assert dec.feed(good) == [(1, 7, b"ok")]
