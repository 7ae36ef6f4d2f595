"""The storage interface, the same tests on a SQLite file and on a PostgreSQL
database (`store_location` is parametrised over both engines): what a
calibration leaves behind, flashes and what a camera carries, history filters
and export, append-only enforcement, idempotent run keys."""

from __future__ import annotations

import csv
import io
import json
import sqlite3
from typing import Any

import pytest

import result_synth as rs
from dotcal.calibration.accept import Verdict, evaluate, parse_accept
from dotcal.device import protocol
from dotcal.storage import StorageError, new_run_uuid, open_store
from dotcal.storage.export import export_history
from pg_server import PgServer
from record_synth import calib_record as record


@pytest.fixture(scope="module")
def results() -> tuple[dict[str, Any], dict[str, Any]]:
    good = rs.make_result(n_views=3, noise_px=0.03, noisy_view=None, seed=1)
    bad = rs.make_result(n_views=3, noise_px=0.3, noisy_view=None, seed=2)
    return good, bad


def verification(serial: str, sequence: int, crc: str) -> dict[str, Any]:
    return {
        "camera_serial": serial,
        "firmware": "dotcamd 0.3.0",
        "target": "dots:9x7:20:d10",
        "calibration": {
            "sequence": sequence,
            "crc": crc,
            "model": "opencv5",
            "width": 800,
            "height": 600,
            "fx": 701.25,
            "fy": 704.5,
            "cx": 405.0,
            "cy": 297.5,
            "skew": 0.0,
            "dist": [-0.22, 0.08, 0.0005, -0.0003, -0.01],
        },
        "views": [{"frame_id": 3}, {"frame_id": 9}],
        "verify_rms_px": 0.031,
        "verify_max_px": 0.09,
        "verify_mean_mm": 0.004,
        "verify_max_mm": 0.011,
    }


def _calibrate(store: Any, result: dict[str, Any], serial: str, station: str, when: str, **kw: Any) -> str:
    thresholds = store.resolve_thresholds(station, kw.pop("accept", None))
    verdict = evaluate(parse_accept(thresholds), result)
    key = new_run_uuid()
    store.add_calibration(
        result, serial=serial, station=station, verdict=verdict, thresholds=thresholds, time_utc=when,
        run_uuid=key, **kw,
    )  # fmt: skip
    return key


def test_a_calibration_keeps_everything_it_left_behind(store_location: str, results: Any) -> None:
    good, bad = results
    with open_store(store_location) as store:
        store.set_station_thresholds("line1-st3", "rms<0.1, fx_std<0.5", operator="kim")
        k1 = _calibrate(store, good, "CAM-7", "line1-st3", "2025-02-03T08:00:00Z", operator="ana")
        k2 = _calibrate(store, bad, "CAM-7", "line1-st3", "2025-02-03T09:00:00Z", operator="ana")
        rec = record("CAM-7", 1)
        store.add_flash(
            rec,
            station="line1-st3",
            calibration_uuid=k1,
            operator="ana",
            time_utc="2025-02-03T08:01:00Z",
        )
        crc = f"{protocol.crc32c(rec[:-4]):08x}"
        store.add_verification(
            verification("CAM-7", 1, crc),
            station="line2-st1",
            verdict=Verdict(True, []),
            thresholds="verify_rms<0.2",
            operator="lee",
            time_utc="2025-02-04T10:00:00Z",
        )
        recs = store.records("CAM-7")
    assert [(r["kind"], r["result"], r["operator"]) for r in recs] == [
        ("calibrate", "PASS", "ana"),
        ("calibrate", "FAIL", "ana"),
        ("verify", "PASS", "lee"),
    ]
    first, second, check = recs
    assert first["run_uuid"] == k1 and second["run_uuid"] == k2
    assert first["thresholds"] == "rms<0.1,fx_std<0.5" and first["station"] == "line1-st3"
    assert first["fx"] == good["camera"]["fx"] and first["dist"] == good["camera"]["dist"]
    assert first["std"]["fx"] == good["std"]["fx"] and first["rms_px"] == good["rms_px"]
    # the flashed record names the calibration it carried; the failed one was never flashed
    assert (first["calib_sequence"], first["calib_crc"]) == (1, crc)
    assert (second["calib_sequence"], second["calib_crc"]) == (None, None)
    assert second["failures"] and second["failures"][0].startswith("rms<0.1")
    assert check["calib_crc"] == crc and check["verify_rms_px"] == 0.031 and check["views"] == 2
    with open_store(store_location) as store:  # reopening: the same, and the whole result is kept
        again = store.records("CAM-7")
        flashes = store.flashes("CAM-7", with_record=True)
        [raw] = store.rows("calibrate", [k1])
        history_of = store.station_history("line1-st3")
    assert again == recs
    assert json.loads(raw.values["result_json"]) == json.loads(json.dumps(good))
    assert [(f["action"], f["sequence"], f["crc"], f["operator"], f["passed"]) for f in flashes] == [
        ("calibrate", 1, crc, "ana", 1)
    ]
    assert flashes[0]["record"] == rec and flashes[0]["calibration_uuid"] == k1
    assert [(h["thresholds"], h["operator"]) for h in history_of] == [("rms<0.1,fx_std<0.5", "kim")]


def test_a_calibration_flashed_twice_is_one_record_with_its_last_flash(
    store_location: str, results: Any
) -> None:
    """A camera flashed again with the same calibration (a second --flash of one run): the
    history lists the calibration once, as the record it was flashed as last."""
    good, _ = results
    with open_store(store_location) as store:
        key = _calibrate(store, good, "CAM-8", "line1-st3", "2025-02-03T08:00:00Z")
        other = _calibrate(store, good, "CAM-9", "line1-st3", "2025-02-03T08:00:30Z")
        store.add_flash(record("CAM-9", 4), station="line1-st3", calibration_uuid=other)
        for sequence in (1, 2):
            store.add_flash(record("CAM-8", sequence), station="line1-st3", calibration_uuid=key)
        recs = store.records("CAM-8")
        everyone = store.records()
    assert [(r["run_uuid"], r["calib_sequence"]) for r in recs] == [(key, 2)]
    assert recs[0]["calib_crc"] == f"{protocol.crc32c(record('CAM-8', 2)[:-4]):08x}"
    assert [(r["serial"], r["calib_sequence"]) for r in everyone] == [("CAM-8", 2), ("CAM-9", 4)]


def test_thresholds_are_a_history_and_the_latest_is_in_force(
    store_location: str,
) -> None:
    with open_store(store_location) as store:
        assert store.station_thresholds("A") is None
        store.set_station_thresholds("A", "rms<0.2")
        store.set_station_thresholds("A", "rms<0.15,views>=10")
        store.set_station_thresholds("B", "rms<1")
        assert store.station_thresholds("A") == "rms<0.15,views>=10"
        assert store.stations() == {"A": "rms<0.15,views>=10", "B": "rms<1"}
        assert [h["thresholds"] for h in store.station_history("A")] == [
            "rms<0.2",
            "rms<0.15,views>=10",
        ]
        assert store.resolve_thresholds("A", "rms<1") == "rms<1"
        with pytest.raises(ValueError, match="unknown metric"):
            store.set_station_thresholds("A", "rmss<0.1")


def test_last_accepted_and_the_restore_kind(store_location: str, results: Any) -> None:
    good, bad = results
    with open_store(store_location) as store:
        k1 = _calibrate(store, good, "CAM-9", "st", "2025-03-01T08:00:00Z", accept="rms<0.1")
        k2 = _calibrate(store, bad, "CAM-9", "st", "2025-03-02T08:00:00Z", accept="rms<0.1")
        store.add_flash(
            record("CAM-9", 1),
            station="st",
            calibration_uuid=k1,
            time_utc="2025-03-01T08:01:00Z",
        )
        forced = record("CAM-9", 2, fx=690.0)  # a FAIL flashed anyway (--force)
        store.add_flash(forced, station="st", calibration_uuid=k2, time_utc="2025-03-02T08:01:00Z")
        store.add_flash(
            record("CAM-1", 5),
            station="st",
            calibration_uuid=k1,
            time_utc="2025-03-03T08:00:00Z",
        )
        chosen = store.last_accepted("CAM-9")
        assert chosen is not None and chosen["sequence"] == 1 and chosen["record"] == record("CAM-9", 1)
        assert store.last_accepted("CAM-9", sequence=2) is None  # its calibration FAILED
        assert store.last_accepted("CAM-404") is None
        store.add_flash(
            chosen["record"], station="st2", action="restore", calibration_uuid=k1,
            restored_from=chosen["run_uuid"], operator="ops", time_utc="2025-03-04T08:00:00Z",
        )  # fmt: skip
        recs = store.records("CAM-9")
        carried = store.flashes("CAM-9")
    assert [(r["kind"], r["result"], r["calib_sequence"]) for r in recs] == [
        ("calibrate", "PASS", 1),
        ("calibrate", "FAIL", 2),
        ("restore", "PASS", 1),
    ]
    restored = recs[2]
    assert restored["fx"] == good["camera"]["fx"] and restored["station"] == "st2"
    assert restored["operator"] == "ops" and restored["thresholds"] == "rms<0.1"
    # what the camera carries now, and before
    assert [(f["action"], f["sequence"], f["passed"]) for f in carried] == [
        ("calibrate", 1, 1),
        ("calibrate", 2, 0),
        ("restore", 1, 1),
    ]
    assert carried[-1]["restored_from"] == chosen["run_uuid"]


def test_a_run_key_is_stored_once(store_location: str, results: Any) -> None:
    good, _ = results
    with open_store(store_location) as store:
        key = _calibrate(store, good, "CAM-1", "st", "2025-01-01T00:00:00Z")
        with pytest.raises(StorageError, match="run_uuid|UNIQUE|unique"):
            _again = store.add_calibration(
                good,
                serial="CAM-1",
                station="st",
                verdict=Verdict(True, []),
                run_uuid=key,
            )
        from dotcal.storage.common import calibration_row

        row = calibration_row(good, serial="CAM-1", station="st", verdict=Verdict(True, []), run_uuid=key)
        assert store.append([row], skip_existing=True) == [0]
        assert len(store.records()) == 1 and store.has_run(key) and not store.has_run(new_run_uuid())


def test_a_flash_must_be_a_valid_record(store_location: str) -> None:
    with open_store(store_location) as store:
        bad = bytearray(record("CAM-1", 1))
        bad[-1] ^= 0xFF
        with pytest.raises(StorageError, match="not a valid calibration record"):
            store.add_flash(bytes(bad), station="st", calibration_uuid=None)
        assert store.flashes("CAM-1") == []


def _raw_writes(location: str, pg_server: PgServer | None) -> list[str]:
    """Tries to rewrite and erase history behind the store's back; returns each error."""
    statements = [
        "UPDATE calibrations SET passed = 1",
        "DELETE FROM calibrations",
        "UPDATE flashes SET record = record",
        "DELETE FROM station_settings",
        "DELETE FROM verifications",
    ]
    errors = []
    if pg_server is None:
        con = sqlite3.connect(location)
        for sql in statements:
            with pytest.raises(sqlite3.DatabaseError) as exc:
                con.execute(sql)
            errors.append(str(exc.value))
        con.close()
        return errors
    import psycopg

    dbname = location.split("/")[3].split("?")[0]
    for sql in [*statements, "TRUNCATE calibrations"]:
        with pytest.raises(psycopg.Error) as exc:
            pg_server.admin(sql, dbname)  # the administrator, who owns everything, is refused too
        errors.append(str(exc.value))
    return errors


def test_history_cannot_be_rewritten(
    store_location: str, results: Any, request: pytest.FixtureRequest
) -> None:
    _, bad = results
    with open_store(store_location) as store:
        key = _calibrate(store, bad, "CAM-1", "st", "2025-01-01T00:00:00Z", accept="rms<0.1")
        store.add_flash(record("CAM-1", 1), station="st", calibration_uuid=key)
        store.set_station_thresholds("st", "rms<0.1")
        store.add_verification(
            verification("CAM-1", 1, "00000000"),
            station="st",
            verdict=Verdict(True, []),
        )
        before = store.records()
    server = request.getfixturevalue("pg_server") if store_location.startswith("postgresql") else None
    errors = _raw_writes(store_location, server)
    assert len(errors) >= 5 and all("append-only" in e for e in errors), errors
    with open_store(store_location) as store:
        assert store.records() == before and before[0]["result"] == "FAIL"
        assert store.stations() == {"st": "rms<0.1"}


def _three_cameras(store: Any, results: Any) -> None:
    good, bad = results
    _calibrate(store, good, "CAM-1", "line1", "2025-01-06T07:00:00Z")
    _calibrate(store, bad, "CAM-2", "line1", "2025-01-06T23:59:59Z", accept="rms<0.1")
    _calibrate(store, good, "CAM-1", "line2", "2025-01-07T00:00:00Z", accept="rms<0.01")
    _calibrate(store, good, "CAM-3", "line2", "2025-01-08T12:30:00Z")
    store.add_verification(
        verification("CAM-1", 1, "0badcafe"), station="line2", verdict=Verdict(True, []),
        time_utc="2025-01-07T09:00:00Z",
    )  # fmt: skip


def test_history_filters(store_location: str, results: Any) -> None:
    with open_store(store_location) as store:
        _three_cameras(store, results)

        def pick(**filters: Any) -> list[tuple[str, str, str]]:
            return [(r["serial"], r["station"], r["kind"]) for r in store.records(**filters)]

        assert pick(serial="CAM-1") == [
            ("CAM-1", "line1", "calibrate"),
            ("CAM-1", "line2", "calibrate"),
            ("CAM-1", "line2", "verify"),
        ]
        assert pick(station="line1") == [
            ("CAM-1", "line1", "calibrate"),
            ("CAM-2", "line1", "calibrate"),
        ]
        # a date is its whole day, both ends included
        assert pick(since="2025-01-06", until="2025-01-06") == [
            ("CAM-1", "line1", "calibrate"),
            ("CAM-2", "line1", "calibrate"),
        ]
        assert pick(since="2025-01-07T00:00:00Z", until="2025-01-07T12:00:00+03:00") == [
            ("CAM-1", "line2", "calibrate"),
            ("CAM-1", "line2", "verify"),
        ]
        assert pick(verdict="fail") == [
            ("CAM-2", "line1", "calibrate"),
            ("CAM-1", "line2", "calibrate"),
        ]
        assert pick(verdict="PASS", kind="calibrate", station="line2") == [("CAM-3", "line2", "calibrate")]
        assert pick(serial="CAM-1", kind="verify", since="2025-01-08") == []
        with pytest.raises(StorageError, match="no time zone"):
            store.records(since="2025-01-07T00:00:00")
        with pytest.raises(StorageError, match="unknown verdict"):
            store.records(verdict="maybe")


def test_export_csv_and_json(store_location: str, results: Any) -> None:
    good, bad = results
    with open_store(store_location) as store:
        _three_cameras(store, results)
        text = export_history(store, "csv", serial="CAM-1", kind="calibrate")
        data = json.loads(export_history(store, "json", station="line1"))
        with pytest.raises(StorageError, match="unknown export format"):
            export_history(store, "xml")
    rows = list(csv.DictReader(io.StringIO(text)))
    assert [(r["station"], r["result"]) for r in rows] == [
        ("line1", "PASS"),
        ("line2", "FAIL"),
    ]
    assert float(rows[0]["fx"]) == good["camera"]["fx"]
    assert json.loads(rows[0]["dist"]) == good["camera"]["dist"] and rows[0]["run_uuid"]
    assert [(r["serial"], r["result"]) for r in data] == [
        ("CAM-1", "PASS"),
        ("CAM-2", "FAIL"),
    ]
    assert data[1]["rms_px"] == pytest.approx(bad["rms_px"]) and data[1]["thresholds"] == "rms<0.1"
