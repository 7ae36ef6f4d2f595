"""A station log and its PostgreSQL pool at the ends of their lives: a log that was
closed opens no store again (a thread still logging would leave a pool nobody closes),
and a pool with no connection free in time is a busy server, not one that went away
(only the second sends the station offline to its spool)."""

from __future__ import annotations

from pathlib import Path

import pytest

from dotcal.storage import StorageError, pg_engine
from dotcal.storage.common import UnreachableError
from dotcal.storage.pg_engine import open_postgres
from dotcal.storage.station import StationError, StationLog
from dotcal.storage.url import parse_postgres
from pg_server import own_server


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
