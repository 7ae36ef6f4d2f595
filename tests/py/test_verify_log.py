"""`dotcal verify` runs in the station log: a row per run with its verdict,
figures and the calibration it checked; `dotcal history --kind`; and a file
written by the old schema (1: calibrations only) migrated in place."""

from __future__ import annotations

import json
import sqlite3
from datetime import datetime
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from dotcal.cli import main
from dotcal.device.flash import flash_and_verify
from dotcal.device.link import Session
from dotcal.device.record import calibration_record
from dotcal.storage.station import SCHEMA_VERSION, StationError, open_db, station_db, utc_now
from emu_util import TEST_SCENARIO, Emulator

TARGET = TEST_SCENARIO["target"]

#: Schema 1 as dotcal wrote it before verifications were logged (frozen here:
#: the test is that such a file still opens).
SCHEMA_1 = """
CREATE TABLE IF NOT EXISTS calibrations (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    serial TEXT NOT NULL,
    time_utc TEXT NOT NULL,
    station TEXT NOT NULL,
    model TEXT NOT NULL,
    width INTEGER NOT NULL,
    height INTEGER NOT NULL,
    fx REAL NOT NULL, fy REAL NOT NULL, cx REAL NOT NULL, cy REAL NOT NULL, skew REAL NOT NULL,
    dist TEXT NOT NULL,
    std TEXT NOT NULL,
    rms_px REAL,
    rms_raw_px REAL,
    physical_error_mean_mm REAL,
    views INTEGER,
    passed INTEGER NOT NULL,
    failures TEXT NOT NULL,
    firmware TEXT,
    thresholds TEXT NOT NULL,
    source TEXT
);
CREATE INDEX IF NOT EXISTS calibrations_serial ON calibrations (serial, time_utc);
CREATE TABLE IF NOT EXISTS stations (
    station TEXT PRIMARY KEY,
    thresholds TEXT NOT NULL,
    updated_utc TEXT NOT NULL
);
PRAGMA user_version = 1;
"""

OLD_ROWS = [
    (
        "CAM-0001", "2024-03-01T08:00:00Z", "line1-st3", "opencv5", 800, 600,
        701.5, 702.25, 401.0, 299.5, 0.0, "[-0.2, 0.07, 0.0, 0.0, -0.01]",
        '{"fx": 0.3, "fy": 0.3, "cx": 0.2, "cy": 0.2, "skew": null, "dist": [0.001]}',
        0.041, 0.05, 0.012, 14, 1, "[]", "dotcamd 0.1.0", "rms<0.1", None,
    ),
    (
        "CAM-0002", "2024-03-01T09:30:00Z", "line1-st3", "opencv5", 800, 600,
        690.0, 691.0, 398.0, 301.0, 0.0, "[-0.1, 0.02, 0.0, 0.0, 0.0]",
        '{"fx": 2.0, "fy": 2.0, "cx": 1.0, "cy": 1.0, "skew": null, "dist": [0.01]}',
        0.31, 0.35, 0.09, 9, 0, '["rms 0.31 >= 0.1"]', "dotcamd 0.1.0", "rms<0.1", "old.json",
    ),
]  # fmt: skip


def _old_db(path: Path) -> Path:
    con = sqlite3.connect(path)
    con.executescript(SCHEMA_1)
    with con:
        con.executemany(
            "INSERT INTO calibrations (serial, time_utc, station, model, width, height, fx, fy, cx, cy,"
            " skew, dist, std, rms_px, rms_raw_px, physical_error_mean_mm, views, passed, failures,"
            " firmware, thresholds, source) VALUES (" + ",".join("?" * 22) + ")",
            OLD_ROWS,
        )
        con.execute(
            "INSERT INTO stations VALUES ('line1-st3', 'rms<0.1,verify_rms<0.2', '2024-01-01T00:00:00Z')"
        )
    con.close()
    return path


def _stdout(result: Any) -> str:
    return getattr(result, "stdout", result.output)


def _history(db: Path, *extra: str) -> list[dict[str, Any]]:
    res = CliRunner().invoke(main, ["history", "--db", str(db), "--format", "json", *extra])
    assert res.exit_code == 0, res.output
    return json.loads(_stdout(res))


def _verification(serial: str = "CAM-0001") -> dict[str, Any]:
    """What `verify_port` returns, with made-up figures."""
    return {
        "camera_serial": serial,
        "firmware": "dotcamd 0.3.0",
        "target": "dots:9x7:20:d10",
        "calibration": {
            "sequence": 4,
            "crc": "0badcafe",
            "model": "opencv5",
            "width": 800,
            "height": 600,
            "fx": 701.5,
            "fy": 702.25,
            "cx": 401.0,
            "cy": 299.5,
            "skew": 0.0,
            "dist": [-0.2, 0.07, 0.0, 0.0, -0.01],
        },
        "views": [{"frame_id": 7}, {"frame_id": 19}],
        "verify_rms_px": 0.031,
        "verify_max_px": 0.09,
        "verify_mean_mm": 0.004,
        "verify_max_mm": 0.011,
    }


def test_old_schema_file_migrates_in_place_and_keeps_its_rows(tmp_path: Path) -> None:
    from dotcal.calibration.accept import Verdict

    path = _old_db(tmp_path / "old.db")
    size_before = path.stat().st_size
    with station_db(path) as db:
        version = db.connection.execute("PRAGMA user_version").fetchone()[0]
        assert version == SCHEMA_VERSION == 3
        recs = db.records()
        # the old rows, unchanged, now of kind "calibrate"
        assert [(r["serial"], r["time_utc"], r["result"]) for r in recs] == [
            ("CAM-0001", "2024-03-01T08:00:00Z", "PASS"),
            ("CAM-0002", "2024-03-01T09:30:00Z", "FAIL"),
        ]
        assert all(r["kind"] == "calibrate" for r in recs)
        assert recs[0]["fx"] == 701.5 and recs[0]["dist"] == [
            -0.2,
            0.07,
            0.0,
            0.0,
            -0.01,
        ]
        assert recs[0]["std"]["fx"] == 0.3 and recs[0]["views"] == 14
        assert recs[1]["failures"] == ["rms 0.31 >= 0.1"] and recs[1]["source"] == "old.json"
        assert recs[0]["calib_sequence"] is None and recs[0]["verify_rms_px"] is None
        assert db.station_thresholds("line1-st3") == "rms<0.1,verify_rms<0.2"
        # and the migrated file takes verifications
        verdict = Verdict(passed=True, failures=[])
        vid = db.add_verification(
            _verification(),
            station="line1-st3",
            verdict=verdict,
            thresholds="verify_rms<0.2",
        )
        assert vid == 1
    assert path.stat().st_size >= size_before
    # opening again is a no-op: same rows, same version
    with station_db(path) as db:
        assert db.connection.execute("PRAGMA user_version").fetchone()[0] == 3
        assert [r["kind"] for r in db.records()] == ["calibrate", "calibrate", "verify"]
    listed = _history(path)
    assert [(r["kind"], r["serial"]) for r in listed] == [
        ("calibrate", "CAM-0001"),
        ("calibrate", "CAM-0002"),
        ("verify", "CAM-0001"),
    ]
    verify = listed[2]
    assert verify["calib_sequence"] == 4 and verify["calib_crc"] == "0badcafe"
    assert verify["verify_rms_px"] == 0.031 and verify["verify_max_mm"] == 0.011
    assert verify["views"] == 2 and verify["result"] == "PASS" and verify["fx"] == 701.5
    assert verify["thresholds"] == "verify_rms<0.2" and verify["firmware"] == "dotcamd 0.3.0"


def test_a_file_of_a_newer_schema_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "new.db"
    con = sqlite3.connect(path)
    con.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    con.close()
    with pytest.raises(StationError, match="newer dotcal"):
        open_db(path)


def test_history_kind_filter_and_table(tmp_path: Path) -> None:
    from dotcal.calibration.accept import Verdict

    path = _old_db(tmp_path / "s.db")
    with station_db(path) as db:
        failing = Verdict(passed=False, failures=["verify_rms 0.4 >= 0.2"])
        db.add_verification(
            _verification("CAM-0002"),
            station="line2",
            verdict=failing,
            thresholds="verify_rms<0.2",
        )
    assert [r["kind"] for r in _history(path, "--kind", "verify")] == ["verify"]
    assert [r["kind"] for r in _history(path, "--kind", "calibrate")] == ["calibrate"] * 2
    assert [r["kind"] for r in _history(path, "CAM-0002")] == ["calibrate", "verify"]
    assert _history(path, "CAM-0001", "--kind", "verify") == []
    table = CliRunner().invoke(main, ["history", "--db", str(path)])
    assert table.exit_code == 0, table.output
    assert "2 calibration(s), 1 verification(s)" in table.output
    row = next(line for line in table.output.splitlines() if "line2" in line)
    assert "verify" in row and "FAIL" in row and "4 (0badcafe)" in row and "0.0310" in row
    none = CliRunner().invoke(main, ["history", "CAM-0001", "--db", str(path), "--kind", "verify"])
    assert none.exit_code == 0 and "no verifications of CAM-0001" in none.output
    bad = CliRunner().invoke(main, ["history", "--db", str(path), "--kind", "measure"])
    assert bad.exit_code == 2


def test_verify_runs_are_logged_with_their_verdicts(tmp_path: Path) -> None:
    db = tmp_path / "station.db"
    truth = {
        "skew": 0.0,
        **{k: TEST_SCENARIO["camera"][k] for k in ("width", "height", "fx", "fy", "cx", "cy", "dist")},
    }
    with Emulator(tmp_path / "emu", tmp_path / "store") as emu:
        runs = []
        # the renderer's own camera passes; the same with fx 2 % off fails
        for camera in (truth, dict(truth, fx=truth["fx"] * 1.02)):
            with Session(emu.port) as s:
                info = s.hello()
                stored = flash_and_verify(
                    s,
                    calibration_record(camera, info["serial"], info["calib_sequence"] + 1),
                )
            before = utc_now()
            args = ["verify", "--port", emu.port, "--target", TARGET, "--views", "2"]
            res = CliRunner().invoke(main, [*args, "--station", "line-9", "--db", str(db), "--json"])
            assert res.exit_code in (0, 1), res.output
            runs.append((res.exit_code, json.loads(_stdout(res)), stored, before, utc_now()))
    rows = _history(db, "--kind", "verify")
    assert len(rows) == 2
    for row, (code, out, stored, before, after) in zip(rows, runs, strict=True):
        assert row["kind"] == "verify" and row["serial"] == "EMU-TEST-42" == out["camera_serial"]
        assert row["station"] == "line-9" and before <= row["time_utc"] <= after
        assert datetime.fromisoformat(row["time_utc"]).utcoffset().total_seconds() == 0
        # the calibration it checked is the one the camera stores
        assert row["calib_sequence"] == stored["sequence"]
        assert row["calib_crc"] == f"{stored['crc']:08x}"
        assert row["fx"] == pytest.approx(stored["fx"]) and row["dist"] == pytest.approx(stored["dist"])
        assert row["result"] == ("PASS" if code == 0 else "FAIL")
        assert row["thresholds"] == "verify_rms<0.15" == out["acceptance"]["thresholds"]
        assert row["failures"] == out["acceptance"]["failures"]
        for key in (
            "verify_rms_px",
            "verify_max_px",
            "verify_mean_mm",
            "verify_max_mm",
        ):
            assert row[key] == pytest.approx(out[key])
        assert row["views"] == 2 and row["target"] == TARGET
        assert out["station_log"] == {"station": "line-9", "record": row["id"]}
    good, bad = rows
    assert good["result"] == "PASS" and good["fx"] == pytest.approx(truth["fx"], abs=1e-6)
    assert good["verify_rms_px"] < 0.05 and good["verify_mean_mm"] < 0.02
    assert bad["result"] == "FAIL" and bad["fx"] == pytest.approx(truth["fx"] * 1.02, abs=1e-6)
    assert bad["verify_rms_px"] > 5 * good["verify_rms_px"]
    assert "verify_rms<0.15" in bad["failures"][0]
    assert bad["calib_sequence"] == good["calib_sequence"] + 1
    # no calibration was run: the calibrate filter lists nothing
    assert _history(db, "--kind", "calibrate") == []


def _tables(path: Path) -> set[str]:
    with sqlite3.connect(path) as c:
        return {r[0] for r in c.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}


def _user_version(path: Path) -> int:
    with sqlite3.connect(path) as c:
        return int(c.execute("PRAGMA user_version").fetchone()[0])


def _run_keys(path: Path) -> list[str]:
    with sqlite3.connect(path) as c:
        return [r[0] for r in c.execute("SELECT run_uuid FROM calibrations ORDER BY id")]


def test_each_migration_step_stamps_its_own_version(tmp_path: Path) -> None:
    # a schema-1 file in which step 3 cannot run (a table of that name is in its way): the
    # file must be left at schema 2 (step 2 done and stamped 2), with nothing of step 3 in it
    path = _old_db(tmp_path / "old.db")
    with sqlite3.connect(path) as c:
        c.execute("CREATE TABLE flashes (x INTEGER)")
    with pytest.raises(StationError, match="flashes already exists"):
        open_db(path)
    assert _user_version(path) == 2
    tables = _tables(path)
    assert "verifications" in tables and not tables & {"journal", "station_settings", "calibrations_v3"}
    with sqlite3.connect(path) as c:  # the rebuild of calibrations was rolled back with the rest
        assert "run_uuid" not in [r[1] for r in c.execute("PRAGMA table_info(calibrations)")]
        c.execute("DROP TABLE flashes")
    # once nothing is in the way, opening takes the file on from 2, its rows kept
    with station_db(path) as db:
        assert db.connection.execute("PRAGMA user_version").fetchone()[0] == 3
        assert [r["serial"] for r in db.records()] == ["CAM-0001", "CAM-0002"]
    assert {"journal", "station_settings", "flashes"} <= _tables(path)


def test_a_migration_another_dotcal_finished_first_is_not_run_again(tmp_path: Path) -> None:
    # two dotcal processes open the same schema-1 file: both read version 1,
    # one migrates; the other, once it has the lock, must see that and not run
    # the steps again (a step need not be idempotent: step 3 gives every old row a new key)
    from dotcal.storage.sqlite_engine import migrate

    path = _old_db(tmp_path / "old.db")
    late = sqlite3.connect(path, timeout=10.0)
    assert late.execute("PRAGMA user_version").fetchone()[0] == 1  # what it read
    with station_db(path):  # the other process migrates
        pass
    assert _user_version(path) == 3
    keys = _run_keys(path)
    assert len(keys) == 2 and all(keys)
    migrate(late, 1)  # the late one, with its stale version
    late.close()
    assert _user_version(path) == 3
    assert _run_keys(path) == keys
    with station_db(path) as db:
        assert [r["serial"] for r in db.records()] == ["CAM-0001", "CAM-0002"]


def test_a_file_a_newer_dotcal_migrated_meanwhile_is_refused_not_downgraded(
    tmp_path: Path,
) -> None:
    path = _old_db(tmp_path / "old.db")
    with sqlite3.connect(path) as c:  # a newer dotcal got the lock first
        c.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    from dotcal.storage.sqlite_engine import migrate

    late = sqlite3.connect(path, timeout=10.0)
    with pytest.raises(StationError, match="newer dotcal"):
        migrate(late, 1)  # it had read version 1 before
    assert _user_version(path) == SCHEMA_VERSION + 1
    assert "verifications" not in _tables(path)
