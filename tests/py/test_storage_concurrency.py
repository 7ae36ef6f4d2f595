"""Eight stations log at once into one log, on each engine: 8 processes x 50
calibrations, each with the record it flashed. Every run arrives once, none is
lost, and every record's bytes and CRC are intact. The processes also open
(and so migrate) the fresh log at the same time."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from dotcal.device import protocol
from dotcal.storage import open_store
from pg_server import PgServer
from storage_worker import Stations, station_record

N_STATIONS, PER_STATION = 8, 50


def _envs(tmp_path: Path) -> list[dict[str, str]]:
    return [dict(os.environ, XDG_DATA_HOME=str(tmp_path / f"xdg{k}")) for k in range(N_STATIONS)]


def _run_together(location: str, tmp_path: Path) -> list[dict[str, Any]]:
    stations = Stations(location, N_STATIONS, PER_STATION, _envs(tmp_path))
    try:
        stations.expect("ready")
        stations.go()
        out = stations.finish()
    finally:
        stations.kill()
    for line, stderr in out:
        assert line["online"] and "spool" not in stderr, stderr
    return [line for line, _ in out]


def _check_log(location: str, made: list[dict[str, Any]]) -> None:
    keys = {k for line in made for k in line["keys"]}
    assert len(keys) == N_STATIONS * PER_STATION
    with open_store(location) as store:
        recs = store.records(kind="calibrate")
        assert len(recs) == N_STATIONS * PER_STATION  # none lost, no duplicate
        assert {r["run_uuid"] for r in recs} == keys
        assert store.count("flash") == N_STATIONS * PER_STATION
        for name in (f"st{k}" for k in range(N_STATIONS)):
            for cam in range(5):
                flashes = store.flashes(f"{name}-CAM-{cam}", with_record=True)
                assert [f["sequence"] for f in flashes] == list(range(cam + 1, PER_STATION + 1, 5))
                for f in flashes:
                    expected = station_record(name, f["sequence"] - 1)
                    assert f["record"] == expected
                    assert f["crc"] == f"{protocol.crc32c(expected[:-4]):08x}" == expected[-4:][::-1].hex()
                    assert f["passed"] == 1 and f["calibration_uuid"] in keys
        by_station = {r["station"]: r for r in recs}
        assert sorted(by_station) == [f"st{k}" for k in range(N_STATIONS)]
        assert all(r["calib_sequence"] is not None for r in recs)


def test_eight_stations_into_one_postgresql_database(pg_server: PgServer, tmp_path: Path) -> None:
    url = pg_server.url(pg_server.create_database())
    made = _run_together(url, tmp_path)
    _check_log(url, made)


def test_eight_stations_into_one_sqlite_file(tmp_path: Path) -> None:
    path = str(tmp_path / "shared" / "station.db")
    made = _run_together(path, tmp_path)
    _check_log(path, made)
