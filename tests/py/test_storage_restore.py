"""`restore` against the emulator, on each engine: a camera whose store is
wiped (a replaced board) gets its last accepted calibration back, read back
identical, and the restore is logged; a camera that holds a later record gets
the same calibration under a new sequence."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import pytest

import result_synth as rs
from dotcal.device import protocol
from dotcal.device.flash import flash_and_verify
from dotcal.device.link import Session
from dotcal.device.record import calibration_record
from dotcal.storage import StorageError, judge_and_log, new_run_uuid, open_store
from dotcal.storage.restore import restore
from emu_util import EMU, TEST_SCENARIO, Emulator

CAMERA = {
    "skew": 0.0,
    **{k: TEST_SCENARIO["camera"][k] for k in ("width", "height", "fx", "fy", "cx", "cy", "dist")},
}


@pytest.fixture(scope="module")
def results() -> tuple[dict[str, Any], dict[str, Any]]:
    assert EMU.exists(), f"{EMU} is not built (run `make firmware`)"
    good = rs.make_result(n_views=3, noise_px=0.03, noisy_view=None, seed=1)
    bad = rs.make_result(n_views=3, noise_px=0.3, noisy_view=None, seed=2)
    return good, bad


def _calibrate_and_flash(
    store: Any, session: Session, result: dict[str, Any], camera: dict[str, Any]
) -> bytes:
    """What `calibrate --flash [--force]` leaves in the log: the judged run, then the record it flashed."""
    info = session.hello()
    key = new_run_uuid()
    judge_and_log(
        store,
        result,
        serial=info["serial"],
        station="line-1",
        accept="rms<0.1",
        operator="ana",
        run_uuid=key,
    )
    rec = calibration_record(camera, info["serial"], info["calib_sequence"] + 1)
    flash_and_verify(session, rec)
    store.add_flash(
        rec,
        station="line-1",
        calibration_uuid=key,
        operator="ana",
        firmware=info["firmware_version"],
    )
    return rec


def _stored(session: Session) -> bytes:
    return bytes(session.read_calib()["record"])


def test_a_wiped_camera_gets_its_last_accepted_calibration_back(
    store_location: str, tmp_path: Path, results: Any
) -> None:
    good, bad = results
    store_dir = tmp_path / "camera-store"
    with open_store(store_location) as store:
        with Emulator(tmp_path / "emu1", store_dir) as emu, Session(emu.port) as s:
            accepted = _calibrate_and_flash(store, s, good, CAMERA)
            forced = _calibrate_and_flash(
                store, s, bad, dict(CAMERA, fx=CAMERA["fx"] * 1.01)
            )  # FAIL, --force
            assert _stored(s) == forced
        shutil.rmtree(store_dir)  # the board is replaced: an empty store, the same serial
        with Emulator(tmp_path / "emu2", store_dir) as emu, Session(emu.port) as s:
            assert not s.hello()["calib_present"]
            done = restore(s, store, station="line-9", operator="kim")
            assert _stored(s) == accepted == done.record  # the exact bytes that were flashed
            assert not done.resequenced and done.sequence == 1
            assert s.hello()["calib_crc"] == int(done.crc, 16)
            # the camera now holds a record the log does not accept: flash the FAIL again
            flash_and_verify(
                s,
                protocol.encode_calib(dict(protocol.decode_calib(forced), sequence=2)),
            )
            again = restore(s, store, station="line-9", operator="kim")
            now = _stored(s)
            assert now == again.record and again.resequenced and again.sequence == 3
            fields = protocol.decode_calib(now)
            original = protocol.decode_calib(accepted)
            assert fields["sequence"] == 3 and fields["crc"] == int(again.crc, 16)
            # the same calibration, one above what the camera held
            same = [k for k in original if k not in ("sequence", "crc")]
            assert len(same) > 10 and all(fields[k] == original[k] for k in same)
            with pytest.raises(StorageError, match="sequence 2 .* was not accepted"):
                restore(s, store, station="line-9", sequence=2)
        recs = store.records("EMU-TEST-42")
        flashes = store.flashes("EMU-TEST-42", with_record=True)
    assert [(r["kind"], r["result"], r["calib_sequence"]) for r in recs] == [
        ("calibrate", "PASS", 1),
        ("calibrate", "FAIL", 2),
        ("restore", "PASS", 1),
        ("restore", "PASS", 3),
    ]
    first_restore, second_restore = recs[2], recs[3]
    assert first_restore["station"] == "line-9" and first_restore["operator"] == "kim"
    assert first_restore["fx"] == good["camera"]["fx"]  # the calibration it brought back
    assert [f["action"] for f in flashes] == [
        "calibrate",
        "calibrate",
        "restore",
        "restore",
    ]
    assert flashes[2]["restored_from"] == flashes[0]["run_uuid"] and flashes[2]["record"] == accepted
    assert flashes[3]["restored_from"] == flashes[2]["run_uuid"] and flashes[3]["record"] == again.record
    assert flashes[2]["calibration_uuid"] == flashes[3]["calibration_uuid"] == flashes[0]["calibration_uuid"]
    assert second_restore["calib_crc"] == again.crc


def test_a_camera_with_no_history_is_a_clear_error(store_location: str, tmp_path: Path, results: Any) -> None:
    with (
        open_store(store_location) as store,
        Emulator(tmp_path / "emu", tmp_path / "store") as emu,
        Session(emu.port) as s,
    ):
        with pytest.raises(StorageError, match="EMU-TEST-42: no accepted calibration"):
            restore(s, store, station="line-9")
        assert not s.hello()["calib_present"]
        assert store.records() == []
