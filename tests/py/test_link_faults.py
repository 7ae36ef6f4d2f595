"""Link faults end to end against dotcam-emu: raw bytes written to its pty.

After every fault `dotcal info` must still answer, and the stored
calibration must be the old one or the new one, checked by its CRC (READ_CALIB
compared with the CRC that INFO reports and with the records written)."""

from __future__ import annotations

import json
import os
import struct
from collections.abc import Iterator
from pathlib import Path

import pytest
import serial
from click.testing import CliRunner

from dotcal import _native
from dotcal.cli import main
from dotcal.device import protocol
from dotcal.device.link import Session
from dotcal.device.protocol import Message, MessageType
from emu_util import EVENT_TIMEOUT_S, Emulator
from test_emu_store import record, stored_crc

OLD = record(5, fx=702.0)
NEW = record(6, fx=703.5)


@pytest.fixture
def emu(tmp_path: Path) -> Iterator[Emulator]:
    """A camera of its own for every test, holding OLD."""
    with Emulator(tmp_path / "emu", tmp_path / "store") as e:
        with Session(e.port) as s:
            assert s.write_calib(OLD) == stored_crc(OLD)
        yield e


def raw_write(port: str, data: bytes, chunk: int = 4096) -> None:
    """Writes bytes as they are and closes the port, as a broken host would."""
    with serial.serial_for_url(port, timeout=0.1, write_timeout=10) as ser:
        for i in range(0, len(data), chunk):
            ser.write(data[i : i + chunk])
        ser.flush()


def link_counters(port: str, timeout: float = EVENT_TIMEOUT_S) -> dict[str, int]:
    with Session(port, timeout=timeout) as s:
        return dict(s.stats()["link"])


def assert_camera_healthy(port: str, allowed: tuple[bytes, ...] = (OLD,)) -> bytes:
    """`dotcal info` answers and the stored record is one of `allowed`, by CRC."""
    result = CliRunner().invoke(main, ["info", "--port", port, "--json"])
    assert result.exit_code == 0, result.output
    info = json.loads(result.output)
    with Session(port) as s:
        stored = bytes(s.read_calib()["record"])
    assert protocol.crc32c(stored[:-4]) == stored_crc(stored)  # the record is whole
    assert info["calibration"]["crc"] == f"{stored_crc(stored):08x}"
    assert stored in allowed, "the store holds neither the old nor the new record"
    return stored


def hello_frame(seq: int) -> bytes:
    return protocol.encode_frame(MessageType.HELLO, seq, {"host_version": "fault-test"})


def test_random_garbage(emu: Emulator) -> None:
    raw_write(emu.port, os.urandom(4096))
    assert_camera_healthy(emu.port)


def test_flipped_byte_inside_a_frame_is_a_crc_error(emu: Emulator) -> None:
    before = link_counters(emu.port)
    frame = bytearray(hello_frame(7))
    frame[len(frame) // 2] ^= 0x10  # inside the COBS block, never a delimiter
    assert 0 not in frame[1:-1]
    raw_write(emu.port, bytes(frame))
    after = link_counters(emu.port)
    bad = sum(after[k] - before[k] for k in ("cobs_errors", "crc_errors", "too_short", "bad_length"))
    assert bad == 1
    assert after["frames"] - before["frames"] == 1  # only the STATS request itself
    assert_camera_healthy(emu.port)


def test_dropped_byte_inside_a_frame(emu: Emulator) -> None:
    before = link_counters(emu.port)
    frame = hello_frame(8)
    cut = len(frame) // 2
    raw_write(emu.port, frame[:cut] + frame[cut + 1 :])
    after = link_counters(emu.port)
    assert sum(after[k] - before[k] for k in after if k != "frames") == 1
    assert_camera_healthy(emu.port)


def test_frame_cut_short_then_a_good_one(emu: Emulator) -> None:
    frame = protocol.encode_frame(MessageType.WRITE_CALIB, 9, {"record": NEW, "auth_tag": b""})
    # A cut frame directly followed by a whole request: the request's leading
    # delimiter closes the cut chunk, and the request is still answered.
    with Session(emu.port) as s:
        s.send_raw(frame[: len(frame) // 3])
        info = s.hello()
    assert info["calib_sequence"] == 5
    assert_camera_healthy(emu.port)


def test_one_mib_of_noise(emu: Emulator) -> None:
    before = link_counters(emu.port)
    raw_write(emu.port, os.urandom(1 << 20))
    # The request queues behind the noise, so its answer comes after the
    # camera has judged every chunk of it.
    after = link_counters(emu.port, timeout=30)
    assert after["frames"] - before["frames"] == 1
    assert sum(after[k] - before[k] for k in after if k != "frames") > 1000
    assert_camera_healthy(emu.port)


def cobs(block: bytes) -> bytes:
    return _native.cobs_encode(block)


def test_wrong_protocol_version_is_dropped_and_counted(emu: Emulator) -> None:
    payload = bytes([10]) + b"fault-test"
    header = struct.pack("<BBHI", protocol.PROTOCOL_VERSION + 1, int(MessageType.HELLO), 11, len(payload))
    body = header + payload
    frame = b"\x00" + cobs(body + struct.pack("<I", protocol.crc32c(body))) + b"\x00"
    before = link_counters(emu.port)
    seen: list[Message] = []
    with Session(emu.port, timeout=EVENT_TIMEOUT_S) as s:
        feed = s._decoder.feed

        def keep(data: bytes) -> list[Message]:
            got = feed(data)
            seen.extend(got)
            return got

        s._decoder.feed = keep  # type: ignore[method-assign]
        s.send_raw(frame)
        # answered only once the camera has judged the frame sent before it
        s.hello()
    assert seen and not any(m.seq == 11 for m in seen)  # no answer to a foreign version
    after = link_counters(emu.port)
    assert after["bad_version"] - before["bad_version"] == 1
    assert_camera_healthy(emu.port)


def test_host_disconnects_in_the_middle_of_write_calib(emu: Emulator) -> None:
    stored_before = assert_camera_healthy(emu.port)
    frame = protocol.encode_frame(MessageType.WRITE_CALIB, 12, {"record": NEW, "auth_tag": b""})
    raw_write(emu.port, frame[: len(frame) // 2])  # half the frame, then close
    assert assert_camera_healthy(emu.port) == stored_before
    # The camera still takes the whole write afterwards: then it holds NEW.
    with Session(emu.port) as s:
        assert s.write_calib(NEW) == stored_crc(NEW)
    assert assert_camera_healthy(emu.port, (NEW,)) == NEW
