"""A replaced camera board gets its last good calibration back, end to end: two
line stations (processes with their own data folders) log into one PostgreSQL
database through the real CLI; one calibrates and flashes a dotcam-emu, whose
store is then wiped; the other runs `dotcal restore --serial`. The camera reads
back the very bytes that were flashed, and both stations' `history --serial`
shows the restore. A flash the camera refused is never logged as flashed, and a
camera that is not the one named is left alone."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

from dotcal.device.link import Session
from dotcal.storage import open_store
from emu_util import EMU, TEST_SCENARIO, Emulator, built
from pg_server import STATION_PASSWORD, PgServer
from plant_station import Station, files_holding

TARGET = TEST_SCENARIO["target"]
SERIAL = TEST_SCENARIO["serial"]


def _calibrate(station: Station, port: str, ok: bool = True) -> subprocess.CompletedProcess[str]:
    args = ["calibrate", "--port", port, "--target", TARGET, "--views", "12", "--flash", "--yes"]
    return station.run(*args, "--accept", "rms<0.05", "--json", ok=ok)


def test_a_wiped_camera_is_restored_from_the_plant_database(pg_server: PgServer, tmp_path: Path) -> None:
    built(EMU)
    url = pg_server.url(pg_server.create_database())  # the password is in the URL
    first = Station(tmp_path / "line1", "line1-st1", "ana", url)
    second = Station(tmp_path / "line2", "line2-st4", "kim", url, by_environment=True)
    camera_store = tmp_path / "camera-store"
    with Emulator(tmp_path / "emu1", camera_store) as emu:
        emu.set_write_protect(True)  # the camera refuses the write: not a flash
        refused = _calibrate(first, emu.port, ok=False)
        assert refused.returncode == 1 and "WRITE_PROTECTED" in refused.stderr
        emu.set_write_protect(False)
        out = _calibrate(first, emu.port)
        with Session(emu.port) as s:
            flashed = bytes(s.read_calib()["record"])
            held = s.hello()
    result = json.loads(out.stdout)
    assert result["acceptance"]["passed"] and result["flash"]["written"]
    assert held["calib_present"] and f"{held['calib_crc']:08x}" == result["flash"]["crc"]
    log = result["station_log"]
    assert log["station"] == "line1-st1" and result["flash"]["station_log"]["record"] > 0

    # what the plant database holds: both calibrations, one flash with the camera's bytes
    with open_store(url) as store:
        flashes = store.flashes(SERIAL, with_record=True)
    assert [(f["action"], f["station"], f["operator"], f["passed"]) for f in flashes] == [
        ("calibrate", "line1-st1", "ana", 1)
    ]
    assert flashes[0]["record"] == flashed and flashes[0]["calibration_uuid"] == log["run_uuid"]
    assert flashes[0]["crc"] == result["flash"]["crc"] and flashes[0]["sequence"] == 1

    # the board is replaced: an empty store, the same serial
    shutil.rmtree(camera_store)
    with Emulator(tmp_path / "emu2", camera_store) as emu:
        with Session(emu.port) as s:
            assert not s.hello()["calib_present"]
        other = second.run("restore", "--serial", "CAM-OTHER", "--port", emu.port, ok=False)
        assert other.returncode == 1 and f"the camera there is {SERIAL}, not CAM-OTHER" in other.stderr
        with Session(emu.port) as s:
            assert not s.hello()["calib_present"]  # nothing written
        done = second.json("restore", "--serial", SERIAL, "--port", emu.port, "--json")
        with Session(emu.port) as s:
            back = bytes(s.read_calib()["record"])
            now = s.hello()
        again = second.run("restore", "--serial", SERIAL, "--port", emu.port)
    assert back == flashed and len(back) == done["record_bytes"]  # the very bytes that were flashed
    assert f"{now['calib_crc']:08x}" == done["crc"] == result["flash"]["crc"]
    assert done["written"] and not done["resequenced"] and done["sequence"] == 1
    assert done["restored_from"]["run_uuid"] == flashes[0]["run_uuid"]
    assert done["restored_from"]["station"] == "line1-st1"
    assert "already holds sequence 1" in again.stdout and "nothing written" in again.stdout

    # both stations see the whole story of the camera: the refused flash left a
    # calibration that was never flashed (no sequence), then the flash, then the restore
    for station in (first, second):
        recs = station.history("--serial", SERIAL)
        assert [(r["kind"], r["station"], r["operator"], r["calib_sequence"]) for r in recs] == [
            ("calibrate", "line1-st1", "ana", None),
            ("calibrate", "line1-st1", "ana", 1),
            ("restore", "line2-st4", "kim", 1),
        ]
        assert recs[2]["calib_crc"] == result["flash"]["crc"] and recs[2]["result"] == "PASS"
        assert recs[2]["fx"] == recs[1]["fx"] == result["camera"]["fx"]  # the calibration it brought back
        restores = station.history("--serial", SERIAL, "--kind", "restore")
        assert [r["run_uuid"] for r in restores] == [done["station_log"]["run_uuid"]]
    table = second.run("history", SERIAL).stdout
    assert "2 calibration(s), 1 restore(s) of EMU-TEST-42" in table
    assert "line2-st4" in table and "kim" in table and f"1 ({result['flash']['crc']})" in table

    # no station wrote or printed the password of the URL it was given
    assert not any(STATION_PASSWORD in text for text in first.outputs + second.outputs)
    assert files_holding(tmp_path, STATION_PASSWORD) == []
