"""The station log (SQLite) and `dotcal history`."""

from __future__ import annotations

import csv
import io
import json
from datetime import datetime

import pytest
from click.testing import CliRunner

import result_synth as rs
from dotcal.calibration.accept import evaluate, parse_accept
from dotcal.cli import main
from dotcal.storage.station import StationError, StationLog, default_db_path, open_db, station_db


def log_calibration(result, *, serial, station, db_path, accept=None, firmware=None) -> int:
    """One judged calibration logged as `calibrate` logs it; its record id."""
    result = dict(result)
    with StationLog(station, accept, db_path) as log:
        log.judge(result, serial, firmware)
    return result["station_log"]["record"]


@pytest.fixture(scope="module")
def results():
    good = rs.make_result(n_views=3, noise_px=0.03, noisy_view=None, seed=1)
    bad = rs.make_result(n_views=3, noise_px=0.3, noisy_view=None, seed=2)
    bad["serial"], bad["firmware"] = "CAM-0002", "dotcamd 0.2.0"
    return good, bad


@pytest.fixture()
def db_file(tmp_path, results):
    path = tmp_path / "sub" / "station.db"
    good, bad = results
    with station_db(path) as db:
        db.set_station_thresholds("line1-st3", "rms<0.1, fx_std<0.5")
    log_calibration(
        good,
        serial="CAM-0001",
        station="line1-st3",
        db_path=path,
        firmware="dotcamd 0.1.0",
    )
    log_calibration(
        bad,
        serial="CAM-0002",
        station="line1-st3",
        db_path=path,
        firmware="dotcamd 0.2.0",
    )
    log_calibration(good, serial="CAM-0001", station="line2-st1", db_path=path, accept="rms<0.01")
    return path


def test_records_hold_what_the_issue_lists(db_file, results) -> None:
    good, bad = results
    with station_db(db_file) as db:
        recs = db.records()
        assert [r["serial"] for r in recs] == ["CAM-0001", "CAM-0002", "CAM-0001"]
        first, second, third = recs
        assert first["station"] == "line1-st3" and first["result"] == "PASS"
        assert first["thresholds"] == "rms<0.1,fx_std<0.5"  # the station's defaults were used
        assert first["fx"] == good["camera"]["fx"] and first["dist"] == good["camera"]["dist"]
        assert first["std"]["fx"] == good["std"]["fx"] and first["std"]["dist"] == good["std"]["dist"]
        assert first["rms_px"] == good["rms_px"] and first["firmware"] == "dotcamd 0.1.0"
        assert datetime.fromisoformat(first["time_utc"]).utcoffset().total_seconds() == 0
        assert second["result"] == "FAIL" and second["failures"][0].startswith("rms<0.1: measured")
        assert second["rms_px"] == pytest.approx(bad["rms_px"]) and bad["rms_px"] > 0.1
        # Thresholds given for a run win over the station's.
        assert third["result"] == "FAIL" and third["thresholds"] == "rms<0.01"
        assert [r["id"] for r in db.records("CAM-0001")] == [first["id"], third["id"]]
        assert [r["id"] for r in db.records(station="line2-st1")] == [third["id"]]
        assert db.stations() == {"line1-st3": "rms<0.1,fx_std<0.5"}


def test_station_thresholds_update_and_are_checked(tmp_path) -> None:
    with station_db(tmp_path / "s.db") as db:
        assert db.station_thresholds("A") is None
        db.set_station_thresholds("A", "rms<0.2")
        db.set_station_thresholds("A", "rms<0.15,views>=10")
        assert db.station_thresholds("A") == "rms<0.15,views>=10"
        assert db.resolve_thresholds("A", None) == "rms<0.15,views>=10"
        assert db.resolve_thresholds("A", "rms<1") == "rms<1"
        assert db.resolve_thresholds("B", None) == ""
        with pytest.raises(ValueError, match="unknown metric"):
            db.set_station_thresholds("A", "rmss<0.1")


def test_record_needs_serial_and_station(tmp_path, results) -> None:
    verdict = evaluate(parse_accept(""), results[0])
    with (
        station_db(tmp_path / "s.db") as db,
        pytest.raises(StationError, match="serial"),
    ):
        db.add_calibration(results[0], serial="", station="A", verdict=verdict)


def test_default_path_follows_xdg(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path))
    assert default_db_path() == tmp_path / "dotcal" / "station.db"
    monkeypatch.delenv("XDG_DATA_HOME")
    monkeypatch.setenv("HOME", str(tmp_path))
    assert default_db_path() == tmp_path / ".local" / "share" / "dotcal" / "station.db"


def test_not_a_database_is_a_clear_error(tmp_path) -> None:
    junk = tmp_path / "junk.db"
    junk.write_text("this is not sqlite " * 50)
    with pytest.raises(StationError, match="cannot open the station database"):
        open_db(junk)
    res = CliRunner().invoke(main, ["history", "--db", str(junk)])
    assert res.exit_code == 1 and "junk.db" in res.output


def test_history_table_lists_records(db_file) -> None:
    res = CliRunner().invoke(main, ["history", "--db", str(db_file)])
    assert res.exit_code == 0, res.output
    assert "3 calibration(s)" in res.output
    assert res.output.count("CAM-0001") == 2 and res.output.count("CAM-0002") == 1
    assert "PASS" in res.output and "FAIL" in res.output
    one = CliRunner().invoke(main, ["history", "CAM-0002", "--db", str(db_file)])
    assert "1 calibration(s) of CAM-0002" in one.output and "CAM-0001" not in one.output


def test_history_csv_and_json_exports(db_file, tmp_path, results) -> None:
    runner = CliRunner()
    out = tmp_path / "h.csv"
    res = runner.invoke(main, ["history", "--db", str(db_file), "--format", "csv", "--out", str(out)])
    assert res.exit_code == 0, res.output
    rows = list(csv.DictReader(io.StringIO(out.read_text())))
    assert [r["serial"] for r in rows] == ["CAM-0001", "CAM-0002", "CAM-0001"]
    assert float(rows[1]["rms_px"]) == pytest.approx(results[1]["rms_px"])
    assert json.loads(rows[0]["dist"]) == results[0]["camera"]["dist"]
    assert rows[1]["result"] == "FAIL" and rows[1]["firmware"] == "dotcamd 0.2.0"

    res = runner.invoke(main, ["history", "CAM-0001", "--db", str(db_file), "--format", "json"])
    data = json.loads(res.output)
    assert [r["station"] for r in data] == ["line1-st3", "line2-st1"]
    assert data[0]["cy"] == results[0]["camera"]["cy"]


def test_history_with_a_missing_db_says_so(tmp_path) -> None:
    res = CliRunner().invoke(main, ["history", "--db", str(tmp_path / "nope.db")])
    assert res.exit_code == 1 and "no such station database" in res.output
    assert not (tmp_path / "nope.db").exists()


def test_station_command_sets_and_shows_thresholds(tmp_path) -> None:
    db = tmp_path / "s.db"
    runner = CliRunner()
    res = runner.invoke(main, ["station", "st1", "--db", str(db), "--accept", "rms < 0.1, views>=12"])
    assert res.exit_code == 0 and "st1: rms<0.1,views>=12" in res.output
    runner.invoke(main, ["station", "st2", "--db", str(db), "--accept", "fx_std<1"])
    res = runner.invoke(main, ["station", "--db", str(db)])
    assert res.output.splitlines() == ["st1: rms<0.1,views>=12", "st2: fx_std<1"]
    res = runner.invoke(main, ["station", "st1", "--db", str(db), "--accept", "rmz<1"])
    assert res.exit_code == 1 and "unknown metric 'rmz'" in res.output
    res = runner.invoke(main, ["station", "st9", "--db", str(db)])
    assert res.exit_code == 1 and "st9" in res.output and "--accept" in res.output


def test_concurrent_loggers_lose_no_record(tmp_path, results) -> None:
    """Several cameras finishing at once (one thread per port) each log their record."""
    from concurrent.futures import ThreadPoolExecutor

    path = tmp_path / "s.db"
    with StationLog("st", None, path) as station_log:  # one log, one connection, four threads

        def log(i: int) -> int:
            result = dict(results[0])
            station_log.judge(result, f"CAM-{i % 4}", None)
            return result["station_log"]["record"]

        with ThreadPoolExecutor(4) as pool:
            ids = list(pool.map(log, range(40)))
    assert len(set(ids)) == 40
    with station_db(path) as db:
        assert len(db.records()) == 40 and len(db.records("CAM-3")) == 10


def test_history_without_a_log_creates_none(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path))
    res = CliRunner().invoke(main, ["history"])
    assert res.exit_code == 1 and "no station database at" in res.output
    assert not (tmp_path / "dotcal").exists()
