"""Golden byte vectors (tests/vectors/) through the host codec.

The messages are described here as dotcal.device.protocol's dicts, apart from the C
description in tests/c/common/golden.h: both must produce the committed
bytes. These checks run through dotcal._native, that is the C codec itself;
the check that does not is tests/py/test_wire_reference.py, against a
reference written from PROTOCOL.md alone. A changed byte in any vector must
make both the Python check and the C test program fail.
"""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
from pathlib import Path
from typing import Any

import pytest

from dotcal.device import protocol
from dotcal.device.protocol import MessageType as T

ROOT = Path(__file__).resolve().parents[2]
VECTORS = ROOT / "tests" / "vectors"
C_VECTOR_TEST = ROOT / "build" / "native" / "tests" / "common" / "test_vectors"


def golden_table() -> list[tuple[float, float]]:
    """11 x 9 nodes: du = (i - 5) * (|j - 4| + 1) / 8, dv = (j - 4) * (|i - 5| + 1) * 3 / 16."""
    return [
        ((i - 5) * (abs(j - 4) + 1) / 8, (j - 4) * (abs(i - 5) + 1) * 3 / 16)
        for j in range(9)
        for i in range(11)
    ]


GOLDEN_CALIB: dict[str, Any] = {
    "sequence": 7,
    "serial": "DC-0001",
    "width": 640,
    "height": 480,
    "model": "rational8",
    "fx": 800.5,
    "fy": 801.0625,
    "cx": 319.75,
    "cy": 241.125,
    "skew": 0.0,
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
        "rotation": [0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        "translation_mm": [-120.5, -80.5, 500.125],
    },
    "table": {"step_px": 64, "nodes_x": 11, "nodes_y": 9, "offsets": golden_table()},
}


def golden_dots() -> list[dict[str, Any]]:
    dots = []
    for i in range(3):
        dots.append(
            {
                "row": i // 2,
                "col": i % 2 + 3 * (i // 2),
                "u": 100 + 60 * i + 0.5,
                "v": 200 + 7 * i + 0.25,
                "major": 20 + 1234 * i / 65536,
                "minor": 18.0,
                "angle_deg": 30.0 + 45 * i,
                "residual": (65536 // 20) / 65536,
                "contrast": 150 - i,
                "edge_points": 64 + i,
                "x_mm": -24.0 * i,
                "y_mm": 24.0 * (i // 2),
                "radius_mm": (48 * 65536 // 10) / 65536,
            }
        )
    return dots


def golden_messages() -> list[tuple[str, T, int, dict[str, Any]]]:
    record = protocol.encode_calib(GOLDEN_CALIB)
    link = {
        "frames": 250,
        "cobs_errors": 1,
        "crc_errors": 2,
        "oversize": 3,
        "too_short": 4,
        "bad_version": 5,
        "bad_length": 6,
    }
    return [
        ("hello.bin", T.HELLO, 1, {"host_version": "dotcal 0.1.0"}),
        (
            "info.bin",
            T.INFO,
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
                "capabilities": 3,
            },
        ),
        ("set_target.bin", T.SET_TARGET, 2, {"spec": "dots:8x6:24:d9.6"}),
        (
            "start_stream.bin",
            T.START_STREAM,
            3,
            {
                "mode": "trigger",
                "measure": True,
                "partial": False,
                "max_rate_mfps": 15000,
            },
        ),
        ("stop_stream.bin", T.STOP_STREAM, 4, {}),
        ("capture.bin", T.CAPTURE, 5, {}),
        (
            "dots.bin",
            T.DOTS,
            0xBEEF,
            {
                "frame_id": 123456,
                "timestamp_us": 0x0001020304050607,
                "status": 1,
                "reason": 0,
                "measured": True,
                "detect_time_us": 8421,
                "width": 1640,
                "height": 1232,
                "candidate_count": 5,
                "dots": golden_dots(),
            },
        ),
        (
            "dots_not_found.bin",
            T.DOTS,
            0xBEF0,
            {
                "frame_id": 123457,
                "timestamp_us": 0x0001020304060000,
                "status": 2,
                "reason": 5,
                "measured": False,
                "detect_time_us": 5012,
                "width": 1640,
                "height": 1232,
                "candidate_count": 2,
                "dots": [],
            },
        ),
        ("write_calib.bin", T.WRITE_CALIB, 6, {"record": record, "auth_tag": b""}),
        ("read_calib.bin", T.READ_CALIB, 7, {}),
        ("calib.bin", T.CALIB, 7, {"record": record, "slot": 1}),
        ("ack.bin", T.ACK, 6, {"acked_type": 8, "acked_seq": 6, "value": 0xCAFEF00D}),
        (
            "nak.bin",
            T.NAK,
            2,
            {
                "acked_type": 3,
                "acked_seq": 2,
                "code": 3,
                "text": "expected ROWS after 'x'",
            },
        ),
        (
            "log.bin",
            T.LOG,
            8,
            {
                "level": 2,
                "uptime_ms": 3723004,
                "text": "sensor at 71 °C, slowing to 10 fps",
            },
        ),
        ("get_stats.bin", T.GET_STATS, 9, {}),
        (
            "stats.bin",
            T.STATS,
            9,
            {
                "frames": 1000,
                "dropped": 3,
                "detect_mean_us": 8100,
                "detect_max_us": 12050,
                "rate_mfps": 29970,
                "uptime_ms": 86400000 * 3,
                "link": link,
            },
        ),
        ("hello_utf8.bin", T.HELLO, 0xFFFF, {"host_version": "dötcal ✓"}),
        (
            "provision_key.bin",
            T.PROVISION_KEY,
            10,
            {"key": bytes(range(32)), "auth_tag": b"\xa5" * 32},
        ),
        (
            "preview.bin",
            T.PREVIEW,
            11,
            {"max_width": 640, "max_chunk": 4096, "max_rate_mfps": 5000},
        ),
        (
            "preview_chunk.bin",
            T.PREVIEW_CHUNK,
            0xBEF1,
            {
                "frame_id": 123456,
                "width": 518,
                "height": 388,
                "scale": 5,
                "offset": 518 * 388 - 300,
                "data": bytes((37 * i + 11) & 0xFF for i in range(300)),
            },
        ),
    ]


GOLDEN = {name: (t, seq, fields) for name, t, seq, fields in golden_messages()}


def check_frame(data: bytes, t: T, seq: int, fields: dict[str, Any]) -> str | None:
    """None if data is exactly the golden frame and decodes back to it."""
    if data != protocol.encode_frame(t, seq, fields):
        return "bytes differ from the encoded golden message"
    dec = protocol.FrameDecoder()
    got = dec.feed(data)
    if len(got) != 1 or got[0].error or got[0].type != t or got[0].seq != seq:
        return f"does not decode to one good frame: {got} {dec.stats}"
    if got[0].fields != fields:
        return "decoded fields differ"
    return None


def check_record(data: bytes) -> str | None:
    if data != protocol.encode_calib(GOLDEN_CALIB):
        return "record bytes differ"
    try:
        back = protocol.decode_calib(data)
    except ValueError as exc:
        return str(exc)
    back.pop("crc")
    back["table"]["offsets"] = [tuple(p) for p in back["table"]["offsets"]]
    return None if back == GOLDEN_CALIB else "decoded record differs"


def check_file(path: Path) -> str | None:
    data = path.read_bytes()
    if path.name == "calib_record.bin":
        return check_record(data)
    if path.name not in GOLDEN:
        return "not a known vector"
    return check_frame(data, *GOLDEN[path.name])


def vector_files() -> list[Path]:
    return sorted(VECTORS.glob("*.bin"))


def test_every_message_type_has_a_vector() -> None:
    names = {p.name for p in vector_files()}
    assert names == set(GOLDEN) | {"calib_record.bin"}
    assert {t for t, _, _ in GOLDEN.values()} == set(T)


@pytest.mark.parametrize("path", vector_files(), ids=lambda p: p.name)
def test_vector_matches(path: Path) -> None:
    assert check_file(path) is None


def test_record_layout_by_hand() -> None:
    """A few fields read with struct, straight from PROTOCOL.md's table."""
    rec = (VECTORS / "calib_record.bin").read_bytes()
    magic, version, reserved, total, sequence = struct.unpack_from("<4sHHII", rec, 0)
    assert (magic, version, reserved, total, sequence) == (b"DCAL", 1, 0, len(rec), 7)
    assert rec[16:48].rstrip(b"\0") == b"DC-0001"
    assert struct.unpack_from("<HHB", rec, 48) == (640, 480, 2)
    fx, fy, cx, cy, skew = struct.unpack_from("<5q", rec, 56)
    assert (fx, fy, cx, cy, skew) == (
        int(800.5 * 2**32),
        int(801.0625 * 2**32),
        int(319.75 * 2**32),
        1929 << 29,
        0,
    )
    assert struct.unpack_from("<q", rec, 96 + 7 * 8)[0] == int(12.5 * 2**48)
    assert struct.unpack_from("<HHI", rec, 160) == (1, 0, 60)
    assert struct.unpack_from("<I", rec, len(rec) - 4)[0] == protocol.crc32c(rec[:-4])


def flipped_copies(tmp: Path, path: Path, positions: list[int]) -> list[Path]:
    dirs = []
    for k, at in enumerate(positions):
        d = tmp / f"{path.stem}_{k}"
        shutil.copytree(VECTORS, d)
        data = bytearray(path.read_bytes())
        data[at] ^= 0x01 if k % 2 == 0 else 0xFF
        (d / path.name).write_bytes(bytes(data))
        dirs.append(d)
    return dirs


def run_c_vectors(vectors_dir: Path) -> int:
    assert C_VECTOR_TEST.is_file(), (
        f"the C vector test program {C_VECTOR_TEST} is not built (run `make c-build`)"
    )
    env = dict(os.environ, DOTCAL_VECTORS=str(vectors_dir))
    return subprocess.run(
        [str(C_VECTOR_TEST)], check=False, env=env, capture_output=True, timeout=60
    ).returncode


def test_any_changed_byte_fails_in_python() -> None:
    for path in vector_files():
        original = path.read_bytes()
        for at in range(len(original)):
            for mask in (0x01, 0x80):
                data = bytearray(original)
                data[at] ^= mask
                if path.name == "calib_record.bin":
                    assert check_record(bytes(data)) is not None, (path.name, at)
                else:
                    assert check_frame(bytes(data), *GOLDEN[path.name]) is not None, (
                        path.name,
                        at,
                    )


def test_changed_byte_fails_in_c_and_python(tmp_path: Path) -> None:
    assert run_c_vectors(VECTORS) == 0, "the C vector test must pass on the committed vectors"
    for path in vector_files():
        n = path.stat().st_size
        for d in flipped_copies(tmp_path, path, [1, n // 2, n - 2]):
            assert check_file(d / path.name) is not None, d
            assert run_c_vectors(d) != 0, f"C test passed with a changed byte in {d / path.name}"
            shutil.rmtree(d)
