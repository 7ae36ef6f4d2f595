"""Write protection and record validation, end to end against dotcam-emu.

`dotcal calibrate --port --flash --yes` under write-protect reports the
refusal and leaves the store alone; records that fail validation are refused
with a NAK that names the reason, at the protocol level (frames built by
hand, since the host's encoder refuses to make such records)."""

from __future__ import annotations

import math
import struct
from collections.abc import Iterator
from pathlib import Path

import pytest
from click.testing import CliRunner

from dotcal.cli import main
from dotcal.device import protocol
from dotcal.device.link import Session
from dotcal.device.protocol import MessageType, NakCode
from emu_util import Emulator, live_calibrate_args, raw_answer
from test_emu_store import record, slot_files, stored_crc

OLD = record(4)


@pytest.fixture
def emu(tmp_path: Path) -> Iterator[Emulator]:
    """A camera of its own for every test, holding OLD."""
    with Emulator(tmp_path / "emu", tmp_path / "store") as e:
        with Session(e.port) as s:
            s.write_calib(OLD)
        e.store_dir = tmp_path / "store"  # type: ignore[attr-defined]
        yield e


def with_crc(rec: bytearray) -> bytes:
    rec[-4:] = struct.pack("<I", protocol.crc32c(bytes(rec[:-4])))
    return bytes(rec)


def raw_write_calib(port: str, rec: bytes, seq: int) -> dict:
    """Sends WRITE_CALIB with `rec` as is; returns the camera's NAK or ACK fields."""
    with Session(port) as s:
        return raw_answer(s, "WRITE_CALIB", seq, struct.pack("<I", len(rec)) + rec + b"\x00")


def patch_i64(rec: bytes, offset: int, value: int) -> bytes:
    b = bytearray(rec)
    b[offset : offset + 8] = struct.pack("<q", value)
    return with_crc(b)


FX_OFFSET = 56  # PROTOCOL.md section 4: fx is i64 Q32.32 at offset 56


@pytest.mark.parametrize(
    ("name", "make", "code", "text"),
    [
        (
            "focal too large",
            lambda: patch_i64(record(5), FX_OFFSET, int(2e6 * 2**32)),
            NakCode.CALIB_INVALID,
            "focal",
        ),
        (
            "focal negative",
            lambda: patch_i64(record(5), FX_OFFSET, -(700 << 32)),
            NakCode.CALIB_INVALID,
            "focal",
        ),
        # A NaN pushed through a C cast to int64 lands on INT64_MIN: not a number the camera takes.
        (
            "non-number fx",
            lambda: patch_i64(record(5), FX_OFFSET, -(2**63)),
            NakCode.CALIB_INVALID,
            "focal",
        ),
        (
            "non-number cx",
            lambda: patch_i64(record(5), 72, 2**63 - 1),
            NakCode.CALIB_INVALID,
            "principal",
        ),
        (
            "image size of another sensor",
            lambda: record(5, width=1024),
            NakCode.CALIB_MISMATCH,
            "1024x600",
        ),
        (
            "bad CRC",
            lambda: record(5)[:-1] + bytes([record(5)[-1] ^ 0x5A]),
            NakCode.CALIB_INVALID,
            "CRC",
        ),
    ],
)
def test_invalid_records_are_refused_with_a_reason(
    emu: Emulator, name: str, make, code: int, text: str
) -> None:
    files = slot_files(emu.store_dir)  # type: ignore[attr-defined]
    answer = raw_write_calib(emu.port, make(), seq=300)
    assert answer["type"] == MessageType.NAK, name
    assert answer["code"] == code and text in answer["text"], answer
    assert slot_files(emu.store_dir) == files  # type: ignore[attr-defined]
    with Session(emu.port) as s:
        assert s.hello()["calib_crc"] == stored_crc(OLD)


def test_host_refuses_to_encode_non_numbers() -> None:
    fields = protocol.decode_calib(record(5))
    for bad in (math.nan, math.inf):
        with pytest.raises(ValueError):
            protocol.encode_calib({**fields, "fx": bad})


def test_write_protect_names_its_reason(emu: Emulator) -> None:
    emu.set_write_protect(True)
    try:
        answer = raw_write_calib(emu.port, record(6), seq=301)
        assert answer["type"] == MessageType.NAK
        assert answer["code"] == NakCode.WRITE_PROTECTED and "write-protect" in answer["text"]
    finally:
        emu.set_write_protect(False)


def test_calibrate_flash_reports_write_protect_and_keeps_the_store(
    tmp_path: Path,
) -> None:
    store = tmp_path / "store"
    with Emulator(tmp_path / "emu", store) as emu:
        with Session(emu.port) as s:
            s.write_calib(OLD)
        files = slot_files(store)
        emu.set_write_protect(True)
        args = [*live_calibrate_args(emu.port, views=12), "--db", str(tmp_path / "db"), "--flash", "--yes"]
        result = CliRunner().invoke(main, args)
        assert result.exit_code != 0
        assert "WRITE_PROTECTED" in result.output and "write-protect asserted" in result.output
        assert slot_files(store) == files
        with Session(emu.port) as s:
            assert s.hello()["calib_crc"] == stored_crc(OLD)
            assert bytes(s.read_calib()["record"]) == OLD
