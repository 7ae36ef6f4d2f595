"""Offline stations lose nothing and credentials stay secret, through the real CLI.

A station whose plant database cannot be reached (a wrong password, an unknown
host, a server that is down) says so in one line per run, with the URL's
password masked, and carries on into its local spool; `dotcal sync` and any
later run that reaches the server push the spool, each run once. No output of
any command, no file a station writes (its spool, reports, exports) and not the
server's own log ever holds the password, whether it came in the URL or in
PGPASSWORD."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path
from typing import Any

import pytest

import test_solver_cli
from dotcal.device.link import Session
from dotcal.storage import open_store
from dotcal.storage.url import parse_postgres
from emu_util import EMU, TEST_SCENARIO, Emulator, built
from pg_server import STATION_PASSWORD, PgServer, own_server
from plant_station import Station, files_holding, notices

#: The rendered views of the wide-angle rig that test_solver_cli calibrates from.
image_files = test_solver_cli.image_files


@pytest.fixture(scope="module")
def images(request: pytest.FixtureRequest) -> tuple[Any, list[str]]:
    """(rig, image files), as image_files gives them."""
    return request.getfixturevalue("image_files")


def _calibrate(
    station: Station, images: tuple[Any, list[str]], serial: str, *extra: str, db: str | None = None
) -> Any:
    """`calibrate --images` of the rendered views (test_solver_cli.image_files)."""
    rig, paths = images
    res = station.run(
        "calibrate", "--images", *paths, "--target", rig.target, "--serial", serial, "--accept", "rms<1",
        "--json", *extra, db=db,
    )  # fmt: skip
    return json.loads(res.stdout), res.stderr


def _spool(station: Station, url: str) -> Path:
    return station.data / "dotcal" / parse_postgres(url).spool_name


def test_a_wrong_password_is_one_line_and_the_run_goes_on_into_the_spool(
    pg_server: PgServer, tmp_path: Path, images: tuple[Any, list[str]]
) -> None:
    db = pg_server.create_database()
    good, bad = pg_server.url(db), pg_server.url(db, password="Wrong-Pass-42")
    station = Station(tmp_path / "st", "line3-st2", "lee", bad)
    result, stderr = _calibrate(station, images, "CAM-77")
    assert result["acceptance"]["passed"]
    [line] = notices(stderr)  # one line, and the run went on
    assert "password authentication failed" in line and "station:***@" in line
    assert "Wrong-Pass-42" not in stderr and str(_spool(station, bad)) in line
    with sqlite3.connect(_spool(station, bad)) as con:
        assert con.execute("SELECT run_uuid, operator FROM calibrations").fetchall() == [
            (result["station_log"]["run_uuid"], "lee")
        ]
    # offline, history shows what this station spooled, and says so
    table = station.run("history", "--serial", "CAM-77")
    assert "1 calibration(s) of CAM-77" in table.stdout and "offline" in table.stdout
    assert len(notices(table.stderr)) == 1
    refused = station.run("sync", ok=False)
    assert refused.returncode == 1 and len(refused.stderr.strip().splitlines()) == 1
    assert "nothing pushed" in refused.stderr and "Wrong-Pass-42" not in refused.stderr
    # the right password: sync pushes the spool, once however often it runs
    assert "pushed 1 record(s)" in station.run("sync", db=good).stdout
    assert "pushed 0 record(s)" in station.run("sync", db=good).stdout
    [online] = station.history("--serial", "CAM-77", db=good)
    assert online["run_uuid"] == result["station_log"]["run_uuid"]
    assert (online["station"], online["operator"], online["result"]) == ("line3-st2", "lee", "PASS")
    # reading the server pushes nothing; the next run that logs into it pushes what was
    # spooled since, before its own row, so the server has them in the order they were made
    second, _ = _calibrate(station, images, "CAM-77")
    read = station.run("history", "--serial", "CAM-77", "--format", "json", db=good)
    assert "pushed" not in read.stderr and len(json.loads(read.stdout)) == 1
    third, stderr = _calibrate(station, images, "CAM-77", db=good)
    assert "pushed 1 spooled record(s)" in stderr
    runs = [r["station_log"]["run_uuid"] for r in (result, second, third)]
    assert [r["run_uuid"] for r in station.history("--serial", "CAM-77", db=good)] == runs


def test_an_unknown_host_is_one_line_and_the_run_goes_on_into_the_spool(
    tmp_path: Path, images: tuple[Any, list[str]]
) -> None:
    url = "postgresql://station:Top-Secret-1@nosuchhost.invalid:5432/plant?sslmode=require"
    station = Station(tmp_path / "st", "line9-st1", "ana", url, by_environment=True)
    result, stderr = _calibrate(station, images, "CAM-78")
    [line] = notices(stderr)
    assert "nosuchhost.invalid" in line and "postgresql://station:***@nosuchhost.invalid:5432/plant" in line
    assert result["acceptance"]["passed"] and result["station_log"]["station"] == "line9-st1"
    with sqlite3.connect(_spool(station, url)) as con:
        assert con.execute("SELECT serial, station, operator FROM calibrations").fetchall() == [
            ("CAM-78", "line9-st1", "ana")
        ]
    refused = station.run("sync", ok=False)
    assert refused.returncode == 1 and "nosuchhost.invalid" in refused.stderr
    assert len(refused.stderr.strip().splitlines()) == 1
    assert not any("Top-Secret-1" in text for text in station.outputs)
    assert files_holding(tmp_path, "Top-Secret-1") == []


def test_an_offline_station_flashes_a_camera_and_syncs_it_later(tmp_path: Path) -> None:
    built(EMU)
    with own_server() as server:
        url = server.url(server.create_database())
        station = Station(tmp_path / "st", "line4-st1", "ana", url)
        server.stop()
        with Emulator(tmp_path / "emu", tmp_path / "camera-store") as emu:
            args = ["calibrate", "--port", emu.port, "--target", TEST_SCENARIO["target"], "--views", "12"]
            res = station.run(*args, "--flash", "--yes", "--accept", "rms<0.05", "--json")
            with Session(emu.port) as s:
                flashed = bytes(s.read_calib()["record"])
        out = json.loads(res.stdout)
        assert out["flash"]["written"] and out["flash"]["station_log"]["record"] > 0
        assert len(notices(res.stderr)) == 1  # said once, though the run logged twice
        server.start()
        assert "pushed 2 record(s)" in station.run("sync").stdout  # the calibration and its flash
        [rec] = station.history("--serial", TEST_SCENARIO["serial"])
        assert rec["run_uuid"] == out["station_log"]["run_uuid"]
        assert (rec["calib_sequence"], rec["calib_crc"]) == (1, out["flash"]["crc"])
        with open_store(url) as store:
            [flash] = store.flashes(TEST_SCENARIO["serial"], with_record=True)
        assert flash["record"] == flashed and flash["operator"] == "ana"


def test_a_password_never_shows(tmp_path: Path, images: tuple[Any, list[str]]) -> None:
    """Every command a station runs, online and offline, with the password in the URL
    (one station) or in PGPASSWORD (another): the password is in no output and no file."""
    with own_server() as server:
        db = server.create_database()
        in_url = Station(tmp_path / "a", "st-a", "ana", server.url(db))
        in_env = Station(
            tmp_path / "b", "st-b", "kim", server.url(db, password=None), by_environment=True,
            env={"PGPASSWORD": STATION_PASSWORD},
        )  # fmt: skip
        seen_offline = 0
        for phase in ("online", "offline", "back"):
            if phase == "offline":
                server.stop()
            if phase == "back":
                server.start()
            for station in (in_url, in_env):
                where = station.root / phase
                where.mkdir()
                station.run("station", station.name, "--accept", "rms<1")
                report = ["--report", str(where / "report")] if phase == "offline" else []
                _, stderr = _calibrate(
                    station, images, f"CAM-{station.name}", "--out", str(where / "result.json"), *report
                )
                seen_offline += len(notices(stderr))
                fmt = {"online": "table", "offline": "csv", "back": "json"}[phase]
                station.run("history", "--format", fmt, "--out", str(where / f"history.{fmt}"))
                station.run("history", "--serial", f"CAM-{station.name}")
                station.run("sync", ok=phase != "offline")
        server_log = (server.root / "server.log").read_bytes()
        for station in (in_url, in_env):  # every phase's calibration reached the server, once
            recs = station.history("--station", station.name)
            assert len({r["run_uuid"] for r in recs}) == len(recs) == 3
    assert seen_offline == 2  # each station's offline calibration said it once
    assert STATION_PASSWORD.encode() not in server_log
    for station in (in_url, in_env):
        assert not [t for t in station.outputs if STATION_PASSWORD in t], station.name
        assert (station.root / "offline" / "report" / "report.html").exists()
    assert files_holding(tmp_path, STATION_PASSWORD) == []
