"""Offline stations lose nothing, and credentials stay secret.

A plant database that cannot be reached (unknown host, wrong password, TLS
required by the station but not offered) is one clear line, once per run, and
the run carries on into the local spool; `sync` and every later run push the
spool, each run once and in order. A server stopped while eight stations are
logging loses no run."""

from __future__ import annotations

import os
import sqlite3
from pathlib import Path
from typing import Any

import pytest

from dotcal.calibration.accept import Verdict
from dotcal.storage import (
    StorageError,
    UnreachableError,
    new_run_uuid,
    open_store,
    spool_of,
    sync,
)
from dotcal.storage import spool as spool_module
from dotcal.storage.url import parse_postgres
from pg_server import STATION_PASSWORD, PgServer, own_server
from storage_worker import Stations, station_record, station_result


@pytest.fixture(autouse=True)
def _fresh_run(monkeypatch: pytest.MonkeyPatch) -> None:
    """Each test is a run of its own: the once-per-run notice is said again."""
    monkeypatch.setattr(spool_module, "_said_offline", set())


def _log(store: Any, station: str, i: int) -> str:
    key = new_run_uuid()
    store.add_calibration(
        station_result(station, i),
        serial=f"{station}-CAM-{i % 5}",
        station=station,
        verdict=Verdict(True, []),
        run_uuid=key,
    )
    store.add_flash(station_record(station, i), station=station, calibration_uuid=key)
    return key


def _no_secret_in(path: Path, *secrets: str) -> None:
    data = path.read_bytes()
    for s in secrets:
        assert s.encode() not in data, f"{s!r} written to {path}"


def test_an_unknown_host_is_one_line_and_the_run_goes_on_into_the_spool(
    tmp_path: Path,
) -> None:
    url = "postgresql://station:Top-Secret-1@nosuchhost.invalid:5432/plant?sslmode=require"
    said: list[str] = []
    with open_store(url, notify=said.append) as store:
        assert not store.online
        key = _log(store, "st1", 0)
        assert [r["run_uuid"] for r in store.records()] == [key]  # read back from the spool
        spool = store.spool_path
    with open_store(url, notify=said.append) as store:  # the same run: said once
        _log(store, "st1", 1)
    assert len(said) == 1 and "\n" not in said[0]
    line = said[0]
    assert "Top-Secret-1" not in line and "station:***@nosuchhost.invalid" in line
    assert "nosuchhost.invalid" in line and "spool" in line and "dotcal sync" in line
    assert spool == spool_of(url) and spool.parent == tmp_path / "xdg-data" / "dotcal"
    _no_secret_in(spool, "Top-Secret-1")
    with pytest.raises(UnreachableError) as exc:
        sync(url)
    assert "Top-Secret-1" not in str(exc.value) and "nosuchhost.invalid" in str(exc.value)


def test_a_wrong_password_is_one_line_without_the_password(
    pg_server: PgServer, monkeypatch: pytest.MonkeyPatch
) -> None:
    db = pg_server.create_database()
    said: list[str] = []
    url = pg_server.url(db, password="Wrong-Pass-42")
    with open_store(url, notify=said.append) as store:
        assert not store.online
        first = _log(store, "st1", 0)
        spool = store.spool_path
    assert len(said) == 1 and "password authentication failed" in said[0]
    assert "Wrong-Pass-42" not in said[0] and "***" in said[0]
    _no_secret_in(spool, "Wrong-Pass-42", STATION_PASSWORD)
    # the right password (here from PGPASSWORD) reaches the server; opening and reading it
    # push nothing, the next run it logs pushes the spool first
    monkeypatch.setenv("PGPASSWORD", STATION_PASSWORD)
    with open_store(pg_server.url(db, password=None), spool=spool) as store:
        assert store.online and store.records() == [] and store.last_sync is None
        later = _log(store, "st1", 1)
        assert store.last_sync is not None and store.last_sync.pushed == 2
        assert [r["run_uuid"] for r in store.records()] == [first, later]
        assert STATION_PASSWORD not in store.path


def test_pgpass_and_sslmode_pass_through(
    pg_server: PgServer, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    db = pg_server.create_database()
    pgpass = tmp_path / "pgpass"
    pgpass.write_text(f"127.0.0.1:{pg_server.port}:{db}:station:{STATION_PASSWORD}\n")
    pgpass.chmod(0o600)
    monkeypatch.setenv("PGPASSFILE", str(pgpass))
    said: list[str] = []
    # TLS settings reach libpq: this server offers no TLS, so requiring it fails ...
    required = pg_server.url(db, password=None, tcp=True, sslmode="require")
    with open_store(required, notify=said.append) as store:
        assert not store.online
    assert len(said) == 1 and "SSL" in said[0] and STATION_PASSWORD not in said[0]
    # ... and with TLS off the password comes from the password file
    plain = pg_server.url(db, password=None, tcp=True, sslmode="disable")
    with open_store(plain, notify=said.append) as store:
        assert store.online
        store.set_station_thresholds("st1", "rms<0.1")
    assert len(said) == 1


def test_offline_a_station_judges_by_the_thresholds_it_last_saw(
    tmp_path: Path,
) -> None:
    with own_server() as server:
        db = server.create_database()
        url = server.url(db)
        with open_store(url) as store:
            store.set_station_thresholds("st1", "rms<0.04")
            assert store.resolve_thresholds("st1", None) == "rms<0.04"  # seen, kept in the spool
        server.stop()
        said: list[str] = []
        with open_store(url, notify=said.append) as store:
            assert not store.online
            assert store.resolve_thresholds("st1", None) == "rms<0.04"
            store.set_station_thresholds("st2", "rms<0.5")  # set offline: pushed later
        assert len(said) == 1
        server.start()
        result = sync(url)
        assert result.pushed == 1  # only the offline setting: what came from the server stays local
        with open_store(url) as store:
            assert store.stations() == {"st1": "rms<0.04", "st2": "rms<0.5"}
            assert len(store.station_history("st1")) == 1


def test_sync_pushes_each_run_once_in_order(pg_server: PgServer, tmp_path: Path) -> None:
    db = pg_server.create_database()
    url = pg_server.url(db)
    offline = pg_server.url(db, password="not-it")
    spool = spool_of(url)
    assert spool == spool_of(offline)  # one spool per server, whatever the login
    with open_store(offline, notify=lambda _: None) as store:
        keys = [_log(store, "st1", i) for i in range(30)]
    copy = tmp_path / "copy.db"
    copy.write_bytes(spool.read_bytes())  # as if a push had been cut short before it noted anything
    first = sync(url)
    assert (first.pushed, first.already) == (60, 0)
    assert sync(url).total == 0  # nothing left
    again = sync(url, spool=copy)
    assert (again.pushed, again.already) == (0, 60)  # pushed twice, stored once
    with open_store(url) as store:
        recs = store.records(kind="calibrate")
        assert [r["run_uuid"] for r in recs] == keys
        assert [r["id"] for r in recs] == sorted(r["id"] for r in recs)  # in the order they were made
        assert store.count("flash") == 30
        flashes = store.flashes("st1-CAM-0", with_record=True)
        assert [f["record"] for f in flashes] == [station_record("st1", i) for i in range(0, 30, 5)]
    # the spool keeps its rows and notes where they went
    with sqlite3.connect(spool) as con:
        assert con.execute("SELECT COUNT(*) FROM calibrations").fetchone()[0] == 30
        targets = {r[0] for r in con.execute("SELECT target FROM pushed")}
    assert targets == {parse_postgres(url).identity}


def test_sync_needs_a_plant_database(tmp_path: Path) -> None:
    with pytest.raises(StorageError, match="this is a file"):
        sync(str(tmp_path / "station.db"))


def test_the_server_stops_while_eight_stations_log(tmp_path: Path) -> None:
    with own_server() as server:
        url = server.url(server.create_database())
        envs = [dict(os.environ, XDG_DATA_HOME=str(tmp_path / f"xdg{k}")) for k in range(8)]
        stations = Stations(url, 8, 50, envs, pause_at=25)
        try:
            stations.expect("ready")
            stations.go()
            stations.expect("paused")  # 25 each are in; every station holds its connection
            server.stop("immediate")
            stations.go()
            out = stations.finish()
        finally:
            stations.kill()
        for (line, stderr), env in zip(out, envs, strict=True):
            assert not line["online"]
            notices = [t for t in stderr.splitlines() if "spool" in t]
            assert len(notices) == 1, stderr  # said once per run
            assert STATION_PASSWORD not in stderr
            _no_secret_in(
                Path(env["XDG_DATA_HOME"]) / "dotcal" / parse_postgres(url).spool_name,
                STATION_PASSWORD,
            )
        server.start()
        spools = [Path(env["XDG_DATA_HOME"]) / "dotcal" / parse_postgres(url).spool_name for env in envs]
        for spool in spools[:4]:  # `dotcal sync`
            assert sync(url, spool=spool).pushed == 2 * 25
        for spool in spools[4:]:  # a station's server, as it starts
            with open_store(url, spool=spool) as store:
                store.push_pending()
                assert store.last_sync is not None and store.last_sync.pushed == 2 * 25
        assert all(sync(url, spool=s).total == 0 for s in spools)
        with open_store(url) as store:
            recs = store.records(kind="calibrate")
            assert store.count("flash") == 400
            keys = [k for line, _ in out for k in line["keys"]]
            assert len(recs) == 400 and sorted(r["run_uuid"] for r in recs) == sorted(keys)
            for name in (f"st{k}" for k in range(8)):
                mine = [r for r in recs if r["station"] == name]
                order = sorted(mine, key=lambda r: r["id"])
                assert [r["run_uuid"] for r in order] == out[int(name[2:])][0]["keys"]
                flashes = store.flashes(f"{name}-CAM-3", with_record=True)
                assert [f["record"] for f in flashes] == [station_record(name, i) for i in range(3, 50, 5)]
