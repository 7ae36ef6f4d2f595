"""A station log and its PostgreSQL pool at the ends of their lives: a log that was
closed opens no store again (a thread still logging would leave a pool nobody closes),
and a pool with no connection free in time is a busy server, not one that went away
(only the second sends the station offline to its spool); and a station offline reads
an empty history rather than make its spool before it has anything to keep."""

from __future__ import annotations

from pathlib import Path

import pytest

from dotcal.calibration.accept import Verdict
from dotcal.storage import StorageError, new_run_uuid, open_store, pg_engine
from dotcal.storage.common import UnreachableError
from dotcal.storage.pg_engine import open_postgres
from dotcal.storage.station import StationError, StationLog
from dotcal.storage.url import parse_postgres
from pg_server import own_server
from storage_worker import station_result


def test_a_closed_station_log_opens_no_store_again(tmp_path: Path) -> None:
    log = StationLog("st", None, tmp_path / "log.db")
    log.set_thresholds("rms<0.5")
    assert log.thresholds() == "rms<0.5"
    log.close()
    with pytest.raises(StationError, match="closed"):
        log.thresholds()


def test_a_busy_pool_is_not_a_server_gone(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(pg_engine, "POOL_WAIT_S", 0.5)
    with own_server() as server:
        store = open_postgres(parse_postgres(server.url(server.create_database())), connections=1)
        try:
            held = store.pool.getconn()  # the pool's only connection, busy elsewhere
            try:
                with pytest.raises(StorageError) as busy:
                    store.station_thresholds("st")
                assert not isinstance(busy.value, UnreachableError), busy.value
            finally:
                store.pool.putconn(held)
            assert store.station_thresholds("st") is None  # free again: answered
            server.stop()
            with pytest.raises(UnreachableError):
                store.station_thresholds("st")
        finally:
            store.close()


def test_a_read_while_the_server_is_away_makes_no_spool(tmp_path: Path) -> None:
    with own_server() as server:
        db = server.create_database()
        away = server.url(db, password="not-it")  # refused: the station carries on offline
        spool = tmp_path / "spool.db"
        with open_store(away, spool=spool, notify=lambda _: None) as store:
            assert not store.online
            assert store.recent("st", 10) == [] and store.count("calibrate") == 0 and not store.stations()
            assert not spool.exists(), "a read made the spool"
            store.add_calibration(
                station_result("st", 1),
                serial="CAM-1",
                station="st",
                verdict=Verdict(True, []),
                run_uuid=new_run_uuid(),
            )
            assert spool.exists()
            assert store.count("calibrate") == 1 and len(store.recent("st", 10)) == 1
