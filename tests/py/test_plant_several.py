"""Several cameras at one station, logged into the plant database through the
real CLI: `calibrate --port A --port B --flash` files each camera's flashed
record under that camera's own calibration, a camera that refuses the write
leaves its calibration in the log and no flash, and `verify` logs its operator
and the record it checked."""

from __future__ import annotations

import json
from pathlib import Path

from dotcal.device.link import Session
from dotcal.storage import open_store
from emu_util import EMU, TEST_SCENARIO, Emulator, built, second_scenario
from pg_server import PgServer
from plant_station import Station

TARGET = TEST_SCENARIO["target"]


def test_two_cameras_flashed_at_once_each_log_their_own_record(pg_server: PgServer, tmp_path: Path) -> None:
    built(EMU)
    url = pg_server.url(pg_server.create_database())
    line = Station(tmp_path / "line5", "line5-st2", "ana", url)
    checker = Station(tmp_path / "qa", "line5-qa", "kim", url, by_environment=True)
    good, refusing = TEST_SCENARIO, second_scenario()
    with (
        Emulator(tmp_path / "a", tmp_path / "store_a", good) as a,
        Emulator(tmp_path / "b", tmp_path / "store_b", refusing) as b,
    ):
        b.set_write_protect(True)
        args = ["calibrate", "--port", a.port, "--port", b.port, "--target", TARGET, "--views", "12"]
        res = line.run(*args, "--flash", "--yes", "--accept", "rms<0.05", "--json", ok=False)
        with Session(a.port) as s:
            flashed = bytes(s.read_calib()["record"])
        with Session(b.port) as s:
            assert not s.hello()["calib_present"]
        verified = checker.run("verify", "--port", a.port, "--target", TARGET, "--views", "2", "--json")
    assert res.returncode == 1  # one camera did not get its calibration
    out = json.loads(res.stdout[: res.stdout.rindex("]") + 1])
    assert out[0]["flash"]["written"] and out[0]["flash"]["station_log"]["record"] > 0
    assert "WRITE_PROTECTED" in out[1]["error"]
    check = json.loads(verified.stdout)
    assert check["acceptance"]["passed"]

    with open_store(url) as store:
        [flash] = store.flashes(good["serial"], with_record=True)
        assert store.flashes(refusing["serial"]) == []  # refused: never logged as flashed
    assert flash["record"] == flashed and flash["crc"] == out[0]["flash"]["crc"]
    assert flash["calibration_uuid"] == out[0]["station_log"]["run_uuid"]
    assert (flash["station"], flash["operator"], flash["action"]) == ("line5-st2", "ana", "calibrate")

    [kept] = checker.history("--serial", refusing["serial"])  # the calibration itself is kept
    assert (kept["kind"], kept["result"], kept["calib_sequence"]) == ("calibrate", "PASS", None)
    recs = checker.history("--serial", good["serial"])
    assert [(r["kind"], r["station"], r["operator"]) for r in recs] == [
        ("calibrate", "line5-st2", "ana"),
        ("verify", "line5-qa", "kim"),
    ]
    assert recs[0]["run_uuid"] == out[0]["station_log"]["run_uuid"]
    assert (recs[1]["calib_sequence"], recs[1]["calib_crc"]) == (1, flash["crc"])
