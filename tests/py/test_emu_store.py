"""End to end against dotcam-emu: WRITE_CALIB / READ_CALIB, restart after
SIGKILL, power cuts at every step of a save, write-protect."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from dotcal.cli import main
from dotcal.device.link import LinkError, NakError, Session
from dotcal.device.protocol import NakCode
from emu_util import EVENT_TIMEOUT_S, Emulator
from record_synth import calib_record

POWER_CUT_EXIT = 75
SAVE_STEPS = ("write", "fsync", "rename", "fsync-dir")


def record(sequence: int, fx: float = 701.25, serial: str = "EMU-TEST-42", width: int = 800) -> bytes:
    dist = (-0.2201, 0.0799, 0.0005, -0.0003, -0.0101)
    return calib_record(serial, sequence, fx=fx, width=width, dist=dist)


def stored_crc(rec: bytes) -> int:
    return int.from_bytes(rec[-4:], "little")


def read_back(port: str) -> bytes | None:
    with Session(port) as s:
        try:
            return bytes(s.read_calib()["record"])
        except NakError as exc:
            assert exc.code == NakCode.NO_CALIB
            return None


def slot_files(store: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(store.glob("slot_*.bin"))}


def test_write_read_and_restart_after_sigkill(tmp_path: Path) -> None:
    store = tmp_path / "store"
    rec = record(1)
    with Emulator(tmp_path / "a", store) as emu:
        with Session(emu.port) as s:
            assert s.write_calib(rec) == stored_crc(rec)
            back = s.read_calib()
            info = s.hello()
        assert bytes(back["record"]) == rec
        assert info["calib_present"] and info["calib_sequence"] == 1 and info["calib_crc"] == stored_crc(rec)
        emu.kill()  # SIGKILL: no clean shutdown
    with Emulator(tmp_path / "b", store) as emu:
        assert read_back(emu.port) == rec
        result = CliRunner().invoke(main, ["read", "--port", emu.port, "--json"])
        assert result.exit_code == 0, result.output
        c = json.loads(result.output)["calibration"]
        assert c["sequence"] == 1 and c["serial"] == "EMU-TEST-42"
        assert c["crc"] == f"{stored_crc(rec):08x}"
        assert abs(c["fx"] - 701.25) < 1e-9 and abs(c["dist"][0] + 0.2201) < 1e-12
        table = CliRunner().invoke(main, ["read", "--port", emu.port])
        assert table.exit_code == 0 and "701.25" in table.output


def test_refused_records_leave_the_store_alone(tmp_path: Path) -> None:
    store = tmp_path / "store"
    old = record(3)
    with Emulator(tmp_path / "a", store) as emu, Session(emu.port) as s:
        s.write_calib(old)
        files = slot_files(store)
        cases: list[tuple[bytes, int, str]] = [
            (record(4, width=640), NakCode.CALIB_MISMATCH, "640x600"),
            (record(4, serial="SOMEONE-ELSE"), NakCode.CALIB_MISMATCH, "SOMEONE-ELSE"),
            (record(2), NakCode.BAD_STATE, "sequence 2"),
        ]
        for rec, code, text in cases:
            with pytest.raises(NakError) as e:
                s.write_calib(rec)
            assert e.value.code == code and text in e.value.text
        emu.set_write_protect(True)
        with pytest.raises(NakError) as e:
            s.write_calib(record(4))
        assert e.value.code == NakCode.WRITE_PROTECTED and "write-protect" in e.value.text
        assert slot_files(store) == files
        assert bytes(s.read_calib()["record"]) == old
        emu.set_write_protect(False)
        new = record(4)
        assert s.write_calib(new) == stored_crc(new)
        assert bytes(s.read_calib()["record"]) == new


@pytest.mark.parametrize("prior_writes", [1, 2])
def test_power_cut_at_every_step_of_a_save(tmp_path: Path, prior_writes: int) -> None:
    base = tmp_path / "base"
    old = [record(k + 1, fx=700.0 + k) for k in range(prior_writes)][-1]
    with Emulator(tmp_path / "setup", base) as emu, Session(emu.port) as s:
        for k in range(prior_writes):
            s.write_calib(record(k + 1, fx=700.0 + k))
    new = record(prior_writes + 1, fx=712.5)
    outcomes: dict[str, str] = {}
    for step, name in enumerate(SAVE_STEPS, start=1):
        store = tmp_path / f"cut{step}"
        shutil.copytree(base, store)
        emu = Emulator(tmp_path / f"e{step}", store, extra=["--power-cut-after", str(step)])
        try:
            # the camera dies before it answers: its port goes away
            with Session(emu.port) as s, pytest.raises(LinkError):
                s.write_calib(new, timeout=EVENT_TIMEOUT_S)
            assert emu.wait_exit(EVENT_TIMEOUT_S) == POWER_CUT_EXIT
        finally:
            emu.stop()
        with Emulator(tmp_path / f"r{step}", store) as emu2:
            got = read_back(emu2.port)
        assert got is not None, f"power cut after {name}: no calibration at all"
        assert got in (old, new), f"power cut after {name}: a record that is neither old nor new"
        outcomes[name] = "new" if got == new else "old"
    # Until the rename the old record must survive; after it the new one is whole.
    assert outcomes == {
        "write": "old",
        "fsync": "old",
        "rename": "new",
        "fsync-dir": "new",
    }
