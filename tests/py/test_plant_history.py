"""`dotcal history` on either engine (`store_location`: a SQLite file and a
PostgreSQL database): the filters the plant's systems export by (serial,
station, date range, verdict, kind), the old positional SERIAL next to
--serial, the log named by --db or by DOTCAL_DB, and the CSV and JSON the
storage export writes."""

from __future__ import annotations

import csv
import io
import json
import shutil
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

import result_synth as rs
from dotcal.calibration.accept import Verdict
from dotcal.cli import main
from dotcal.storage import new_run_uuid, open_store
from record_synth import calib_record


@pytest.fixture(scope="module")
def results() -> tuple[dict[str, Any], dict[str, Any]]:
    good = rs.make_result(n_views=3, noise_px=0.03, noisy_view=None, seed=1)
    bad = rs.make_result(n_views=3, noise_px=0.3, noisy_view=None, seed=2)
    return good, bad


def _fill(location: str, results: Any) -> dict[str, str]:
    """Three cameras at two stations over three days; returns the run keys by name."""
    good, bad = results
    keys: dict[str, str] = {}
    with open_store(location) as store:
        for name, result, serial, station, when, passed in (
            ("a", good, "CAM-1", "line1", "2025-01-06T07:00:00Z", True),
            ("b", bad, "CAM-2", "line1", "2025-01-06T23:59:59Z", False),
            ("c", good, "CAM-1", "line2", "2025-01-07T00:00:00Z", False),
            ("d", good, "CAM-3", "line2", "2025-01-08T12:30:00Z", True),
        ):
            keys[name] = _calibration(store, result, serial, station, when, passed)
        store.add_flash(
            calib_record("CAM-1", 1),
            station="line1",
            calibration_uuid=keys["a"],
            time_utc="2025-01-06T07:01:00Z",
        )
        restored = store.last_accepted("CAM-1")
        assert restored is not None
        store.add_flash(
            restored["record"], station="line3", action="restore", calibration_uuid=keys["a"],
            restored_from=restored["run_uuid"], operator="kim", time_utc="2025-01-09T08:00:00Z",
        )  # fmt: skip
    return keys


def _calibration(
    store: Any, result: dict[str, Any], serial: str, station: str, when: str, passed: bool
) -> str:
    key = new_run_uuid()
    failures = [] if passed else ["rms<0.01: measured more"]
    store.add_calibration(
        result, serial=serial, station=station, verdict=Verdict(passed, failures), time_utc=when,
        operator="ana", run_uuid=key,
    )  # fmt: skip
    return key


def _json(*args: str, env: dict[str, str] | None = None) -> list[dict[str, Any]]:
    res = CliRunner().invoke(main, ["history", "--format", "json", *args], env=env)
    assert res.exit_code == 0, res.output
    return list(json.loads(res.stdout))


def _picked(*args: str) -> list[tuple[str, str, str]]:
    return [(r["serial"], r["station"], r["kind"]) for r in _json(*args)]


def test_history_filters_on_the_command_line(store_location: str, results: Any) -> None:
    _fill(store_location, results)
    db = ["--db", store_location]
    assert _picked(*db, "--serial", "CAM-1") == [
        ("CAM-1", "line1", "calibrate"),
        ("CAM-1", "line2", "calibrate"),
        ("CAM-1", "line3", "restore"),
    ]
    assert _picked(*db, "CAM-1") == _picked(*db, "--serial", "CAM-1")  # the old positional form
    assert _picked(*db, "--since", "2025-01-06", "--until", "2025-01-06") == [
        ("CAM-1", "line1", "calibrate"),
        ("CAM-2", "line1", "calibrate"),
    ]
    # a time with another zone is that moment: 03:00+03:00 is midnight UTC
    assert _picked(*db, "--since", "2025-01-07T03:00:00+03:00", "--until", "2025-01-08") == [
        ("CAM-1", "line2", "calibrate"),
        ("CAM-3", "line2", "calibrate"),
    ]
    assert _picked(*db, "--verdict", "fail") == [
        ("CAM-2", "line1", "calibrate"),
        ("CAM-1", "line2", "calibrate"),
    ]
    assert _picked(*db, "--verdict", "PASS", "--station", "line2") == [("CAM-3", "line2", "calibrate")]
    [restore] = _json(*db, "--kind", "restore")
    assert (restore["serial"], restore["operator"], restore["calib_sequence"]) == ("CAM-1", "kim", 1)
    assert restore["fx"] == results[0]["camera"]["fx"]  # the calibration it wrote back
    assert _picked(*db, "--serial", "CAM-3", "--kind", "verify") == []


def test_history_exports_and_the_log_named_by_the_environment(
    store_location: str, results: Any, tmp_path: Path
) -> None:
    keys = _fill(store_location, results)
    out = tmp_path / "cam1.csv"
    res = CliRunner().invoke(
        main,
        ["history", "--serial", "CAM-1", "--kind", "calibrate", "--format", "csv", "--out", str(out)],
        env={"DOTCAL_DB": store_location},
    )
    assert res.exit_code == 0, res.output
    rows = list(csv.DictReader(io.StringIO(out.read_text())))
    assert [(r["run_uuid"], r["result"], r["operator"]) for r in rows] == [
        (keys["a"], "PASS", "ana"),
        (keys["c"], "FAIL", "ana"),
    ]
    assert json.loads(rows[0]["dist"]) == results[0]["camera"]["dist"]
    assert (rows[0]["calib_sequence"], rows[1]["calib_sequence"]) == ("1", "")  # only a was flashed
    table = CliRunner().invoke(main, ["history", "--serial", "CAM-1"], env={"DOTCAL_DB": store_location})
    assert table.exit_code == 0, table.output
    assert "2 calibration(s), 1 restore(s) of CAM-1" in table.output and "kim" in table.output


def test_history_refuses_what_it_cannot_answer(tmp_path: Path, results: Any) -> None:
    path = tmp_path / "station.db"
    _fill(str(path), results)
    runner = CliRunner()
    both = runner.invoke(main, ["history", "CAM-1", "--serial", "CAM-2", "--db", str(path)])
    assert both.exit_code == 2 and "two serials" in both.output
    bad_date = runner.invoke(main, ["history", "--since", "2025-01-07T00:00:00", "--db", str(path)])
    assert bad_date.exit_code == 1 and "no time zone" in bad_date.output
    missing = runner.invoke(main, ["history", "--db", f"sqlite:///{tmp_path}/nope.db"])
    assert missing.exit_code == 1 and "no such station database" in missing.output
    assert not (tmp_path / "nope.db").exists()
    assert len(_json("--db", f"sqlite:///{path}")) == 5  # the same file as a sqlite:/// URL
    unknown = runner.invoke(main, ["history", "--db", "mysql://root:Pw-9@db/plant"])
    assert unknown.exit_code == 1 and "unknown database scheme" in unknown.output
    assert "Pw-9" not in unknown.output


def test_a_station_log_joins_the_plant_database(pg_url: str, tmp_path: Path) -> None:
    """`dotcal sync --from` pushes a station's own log (here one an older dotcal wrote,
    tests/data/station-schema2.db) into the plant database, each run once."""
    old = tmp_path / "station.db"
    shutil.copyfile(Path(__file__).resolve().parents[1] / "data" / "station-schema2.db", old)
    runner = CliRunner()
    first = runner.invoke(main, ["sync", "--db", pg_url, "--from", str(old)])
    assert first.exit_code == 0, first.output
    assert "pushed 8 record(s)" in first.stdout  # 4 calibrations, 2 verifications, 2 station settings
    again = runner.invoke(main, ["sync", "--db", pg_url, "--from", str(old)])
    assert "pushed 0 record(s)" in again.stdout
    local = _json("--db", str(old))
    remote = _json("--db", pg_url)
    assert [r["run_uuid"] for r in remote] == [r["run_uuid"] for r in local] and len(local) == 6
    assert [(r["serial"], r["result"]) for r in remote][:2] == [("CAM-0001", "PASS"), ("CAM-0002", "FAIL")]


def test_the_operator_is_the_login_name_unless_named(tmp_path: Path) -> None:
    """--operator, else DOTCAL_OPERATOR, else whoever is logged in, as the log keeps it."""
    db = str(tmp_path / "station.db")
    login = {"LOGNAME": "pat", "USER": "pat", "DOTCAL_OPERATOR": None}
    runner = CliRunner()
    for accept, extra, env in (
        ("rms<1", [], login),
        ("rms<0.5", [], {**login, "DOTCAL_OPERATOR": "lee"}),
        ("rms<0.2", ["--operator", "kim"], {**login, "DOTCAL_OPERATOR": "lee"}),
    ):
        res = runner.invoke(main, ["station", "st1", "--accept", accept, "--db", db, *extra], env=env)
        assert res.exit_code == 0, res.output
    with open_store(db) as store:
        history = store.station_history("st1")
    assert [(h["thresholds"], h["operator"]) for h in history] == [
        ("rms<1", "pat"),
        ("rms<0.5", "lee"),
        ("rms<0.2", "kim"),
    ]
