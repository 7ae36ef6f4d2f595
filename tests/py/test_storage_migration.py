"""A station log written by the schema before the storage package (schema 2,
tests/data/station-schema2.db, made by that dotcal's own code) is migrated in
place to the current schema with nothing lost, and can then be pushed into a
plant database like any station's log."""

from __future__ import annotations

import json
import shutil
import sqlite3
from pathlib import Path
from typing import Any

import pytest

from dotcal.storage import SCHEMA_VERSION, open_store, sync
from dotcal.storage.common import COLUMNS
from pg_server import PgServer

FIXTURE = Path(__file__).resolve().parents[1] / "data" / "station-schema2.db"


def _raw(path: Path) -> dict[str, list[dict[str, Any]]]:
    con = sqlite3.connect(path)
    con.row_factory = sqlite3.Row
    try:
        tables = [r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")]
        return {t: [dict(r) for r in con.execute(f"SELECT * FROM {t} ORDER BY rowid")] for t in tables}
    finally:
        con.close()


@pytest.fixture()
def old_file(tmp_path: Path) -> Path:
    assert FIXTURE.exists(), f"{FIXTURE} is missing (it is committed with the tests)"
    path = tmp_path / "station.db"
    shutil.copyfile(FIXTURE, path)
    return path


def test_the_fixture_is_a_schema_2_file(old_file: Path) -> None:
    with sqlite3.connect(old_file) as con:
        assert con.execute("PRAGMA user_version").fetchone()[0] == 2
    before = _raw(old_file)
    assert {t: len(rows) for t, rows in before.items() if t != "sqlite_sequence"} == {
        "calibrations": 4,
        "verifications": 2,
        "stations": 2,
    }


def test_every_value_of_every_row_survives(old_file: Path) -> None:
    before = _raw(old_file)
    with open_store(old_file) as store:
        assert store.connection.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION == 3
        recs = store.records()
        stations = store.stations()
        history = store.station_history("line1-st3")
    after = _raw(old_file)
    for table in ("calibrations", "verifications"):
        assert len(after[table]) == len(before[table])
        for old, new in zip(before[table], after[table], strict=True):
            assert {k: new[k] for k in old} == old  # ids and values as they were
            assert new["run_uuid"] and new["operator"] is None and new["result_json"] is None
    keys = [r["run_uuid"] for t in ("calibrations", "verifications") for r in after[t]]
    assert len(set(keys)) == 6
    assert stations == {r["station"]: r["thresholds"] for r in before["stations"]}
    assert stations["line1-st3"] == "rms<0.1,fx_std<0.5"
    assert [h["time_utc"] for h in history] == [before["stations"][0]["updated_utc"]]
    # what the records say, as before
    assert [(r["kind"], r["serial"], r["time_utc"], r["result"]) for r in recs] == [
        ("calibrate", "CAM-0001", "2025-01-06T07:58:12Z", "PASS"),
        ("calibrate", "CAM-0002", "2025-01-06T08:14:40Z", "FAIL"),
        ("calibrate", "CAM-0003", "2025-01-07T13:02:05Z", "FAIL"),
        ("calibrate", "CAM-0001", "2025-01-08T09:30:00Z", "PASS"),
        ("verify", "CAM-0001", "2025-01-09T10:00:00Z", "PASS"),
        ("verify", "CAM-0002", "2025-01-09T10:05:31Z", "FAIL"),
    ]
    assert recs[2]["model"] == "rational8" and len(recs[2]["dist"]) == 8
    assert recs[1]["source"] == "views/cam2.json" and recs[1]["failures"][0].startswith("rms<0.1")
    assert recs[5]["calib_crc"] == "00c0ffee" and recs[5]["model"] is None
    assert recs[0]["dist"] == json.loads(before["calibrations"][0]["dist"])
    # the journal lists every old row, oldest first, for a push
    runs = [r["run_uuid"] for r in after["journal"] if r["kind"] != "thresholds"]
    assert runs == [r["run_uuid"] for r in recs]
    assert [r["kind"] for r in after["journal"]].count("thresholds") == 2


def test_a_migrated_file_goes_on_and_opens_again_unchanged(old_file: Path) -> None:
    from dotcal.calibration.accept import Verdict

    with open_store(old_file) as store:
        first = store.records()
    with open_store(old_file) as store:
        assert store.records() == first  # a second open migrates nothing
        new_id = store.add_calibration(
            json.loads(json.dumps({"camera": {"model": "opencv5", "width": 8, "height": 6, "fx": 5.0,
                                   "fy": 5.0, "cx": 4.0, "cy": 3.0, "dist": [0.0] * 5}})),
            serial="CAM-0009", station="line1-st3", verdict=Verdict(True, []),
        )  # fmt: skip
        assert new_id == 5  # ids go on after the old ones


def test_a_migrated_station_log_pushes_into_the_plant_database(old_file: Path, pg_server: PgServer) -> None:
    url = pg_server.url(pg_server.create_database())
    with open_store(old_file) as store:
        local = store.records()
    result = sync(url, spool=old_file)
    assert result.pushed == 8  # 4 calibrations, 2 verifications, 2 station settings
    with open_store(url) as store:
        remote = store.records()
        assert store.stations() == {
            "line1-st3": "rms<0.1,fx_std<0.5",
            "line2-st1": "rms<0.05,views>=3,verify_rms<0.2",
        }
    drop = {"id"}
    assert [{k: v for k, v in r.items() if k not in drop} for r in remote] == [
        {k: v for k, v in r.items() if k not in drop} for r in local
    ]
    assert set(COLUMNS["calibrate"]) >= {"run_uuid", "operator", "result_json"}


def _shape(con: sqlite3.Connection) -> dict[str, Any]:
    """Every table's columns (name, type, NOT NULL, default, key) and indexes, and every
    table's SQL without its layout: what a migration step made, however it is written."""
    tables = [
        r[0]
        for r in con.execute(
            "SELECT name FROM sqlite_master WHERE type = 'table' AND name != 'sqlite_sequence'"
        )
    ]
    shape: dict[str, Any] = {}
    for t in sorted(tables):
        indexes = {
            r[1]: [c[2] for c in con.execute(f"PRAGMA index_info({r[1]})")]
            for r in con.execute(f"PRAGMA index_list({t})")
        }
        shape[t] = ([tuple(r[1:]) for r in con.execute(f"PRAGMA table_info({t})")], indexes)
    return shape


def test_the_old_steps_still_make_the_tables_the_old_dotcal_made(old_file: Path) -> None:
    """Schemas 1 and 2 are now written from the one table description (schema.py): a
    new file at schema 2 has the very tables of the fixture, which that dotcal wrote."""
    from dotcal.storage.sqlite_engine import SCHEMA_1, STEP_2

    fresh = sqlite3.connect(":memory:")
    fresh.executescript(SCHEMA_1 + STEP_2)
    with sqlite3.connect(old_file) as old:
        assert _shape(fresh) == _shape(old)
        assert set(_shape(old)) == {"calibrations", "verifications", "stations"}


def test_a_migrated_file_has_the_tables_of_a_new_one(old_file: Path, tmp_path: Path) -> None:
    with open_store(old_file), open_store(tmp_path / "new.db"):
        pass
    with sqlite3.connect(old_file) as old, sqlite3.connect(tmp_path / "new.db") as new:
        assert _shape(old) == _shape(new)
        triggers = "SELECT name FROM sqlite_master WHERE type = 'trigger' ORDER BY name"
        assert old.execute(triggers).fetchall() == new.execute(triggers).fetchall() != []
