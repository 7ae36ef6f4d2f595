"""The browser station holds one station log for its life and only reads it to answer
a GET: on PostgreSQL, 200 history requests and 50 runs logged at once keep to the
connections of its pool (counted by the server: pg_stat_activity while it runs, and
every connection the server's own log saw); a read-only role serves every GET, and
a GET leaves the local spool as it was. A station's history is its last runs and
flashes, newest first, on either engine."""

from __future__ import annotations

import asyncio
import contextlib
import http.client
import json
import re
import threading
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pytest

from dotcal.calibration.accept import Verdict
from dotcal.storage import StorageError, new_run_uuid, open_store, spool_of
from dotcal.storage.station import StationLog
from dotcal.ui.camera import StationJob
from dotcal.ui.server import HISTORY_ROWS, LOG_CONNECTIONS, Station, serve
from emu_util import TEST_SCENARIO
from pg_server import STATION, STATION_PASSWORD, PgServer, own_server
from station_browser import StationServer
from storage_worker import station_record, station_result

STATION_ID = "line2-st4"
READER, READER_PASSWORD = "plant_reader", "Read-0nly-pw"


@contextlib.contextmanager
def served(station: Station) -> Iterator[tuple[str, int]]:
    """The station's server on a free port of the loopback, its event loop in a thread."""
    loop = asyncio.new_event_loop()
    runner: list[Any] = []
    started = threading.Event()

    def run() -> None:
        asyncio.set_event_loop(loop)
        runner.append(loop.run_until_complete(serve(station, 0)))
        started.set()
        loop.run_forever()

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    assert started.wait(60), "the station's server did not start"
    try:
        yield "127.0.0.1", station.port
    finally:
        asyncio.run_coroutine_threadsafe(runner[0].cleanup(), loop).result(60)
        loop.call_soon_threadsafe(loop.stop)
        thread.join(30)
        loop.close()


def get(address: tuple[str, int], path: str) -> tuple[int, Any]:
    conn = http.client.HTTPConnection(*address, timeout=60)
    try:
        conn.request("GET", path)
        answer = conn.getresponse()
        body = answer.read()
    finally:
        conn.close()
    kind = answer.getheader("Content-Type") or ""
    return answer.status, json.loads(body) if kind.startswith("application/json") else body


def sessions(server: PgServer, db: str) -> int:
    """The station's connections to `db` open now, as the server counts them."""
    rows = server.admin(
        f"SELECT COUNT(*) AS n FROM pg_stat_activity WHERE datname = '{db}' AND usename = '{STATION}'",
        "postgres",
    )
    return int(rows[0][0])


def connections_logged(server: PgServer, db: str) -> int:
    """Every connection the server has authorised into `db` (log_connections), closed ones too."""
    text = (server.root / "server.log").read_text(errors="replace")
    return len(re.findall(rf"connection authorized: user=\S+ database={db}\b", text))


def log_run(log: StationLog, i: int) -> tuple[str, int]:
    """One calibration judged and logged, then its flash, as a camera's thread does: (serial, sequence)."""
    serial = f"{STATION_ID}-CAM-{i % 5}"
    result = station_result(STATION_ID, i)
    log.judge(result, serial, "dotcamd 0.4.0")
    record = station_record(STATION_ID, i)
    result["flash"] = {"sequence": i + 1, "crc": f"{int.from_bytes(record[-4:], 'little'):08x}"}
    log.flashed(result, record)
    return serial, i + 1


def test_a_station_on_postgresql_holds_only_its_pool(tmp_path: Path) -> None:
    with own_server() as server:
        server.admin("ALTER SYSTEM SET log_connections = on", "postgres")
        server.admin("SELECT pg_reload_conf()", "postgres")
        db = server.create_database()
        log = StationLog(STATION_ID, "rms<0.1", server.url(db), "ana", connections=LOG_CONNECTIONS)
        job = StationJob(TEST_SCENARIO["target"], 12, log, tmp_path / "reports")
        seen: list[int] = []
        with log.open(), served(Station([str(tmp_path / "no-camera")], job)) as address:
            with ThreadPoolExecutor(8) as pages, ThreadPoolExecutor(4) as cameras:
                runs = cameras.map(lambda i: log_run(log, i), range(50))
                for _ in range(20):  # 200 histories, 8 at a time, while the cameras log
                    answers = list(pages.map(lambda _: get(address, "/api/history"), range(10)))
                    assert all(status == 200 for status, _ in answers), answers[0]
                    seen.append(sessions(server, db))
                flashed = sorted(runs, key=lambda run: run[1])
            status, last = get(address, "/api/history")
            seen.append(sessions(server, db))
        assert sessions(server, db) == 0  # the pool is closed with the station
        total = connections_logged(server, db)
    print(f"connections to the station's database: at most {max(seen)} at once, {total} in all")
    assert max(seen) <= LOG_CONNECTIONS, seen
    assert total <= LOG_CONNECTIONS + 1, total  # the pool's, and the one that checked the migrations
    # the history after the 50 runs: 50 of the 100 rows, newest first, each flash one of those logged
    assert status == 200 and len(last["rows"]) == HISTORY_ROWS
    rows = last["rows"]
    assert [r["time_utc"] for r in rows] == sorted((r["time_utc"] for r in rows), reverse=True)
    assert {r["kind"] for r in rows} <= {"calibrate", "flash"}  # 50 runs in a second or two: the
    flashes = [(r["serial"], r["sequence"]) for r in rows if r["kind"] == "flash"]  # flashes go first
    assert len(flashes) >= HISTORY_ROWS // 2 and len(set(flashes)) == len(flashes)
    assert set(flashes) <= set(flashed)
    assert all(r["result"].startswith("read back identical, CRC ") for r in rows if r["kind"] == "flash")
    assert all(r["result"] == "PASS" and r["operator"] == "ana" for r in rows if r["kind"] == "calibrate")


def _reader(server: Any, db: str) -> str:
    """A role that may only read the station's tables, every transaction of it read-only."""
    server.admin(
        f"DO $$ BEGIN IF NOT EXISTS (SELECT FROM pg_roles WHERE rolname = '{READER}') THEN "
        f"CREATE ROLE {READER} LOGIN PASSWORD '{READER_PASSWORD}'; END IF; END $$",
        "postgres",
    )
    server.admin(f"ALTER ROLE {READER} SET default_transaction_read_only = on", "postgres")
    server.admin(f"GRANT CONNECT ON DATABASE {db} TO {READER}", "postgres")
    server.admin(f"GRANT USAGE ON SCHEMA public TO {READER}", db)
    server.admin(f"GRANT SELECT ON ALL TABLES IN SCHEMA public TO {READER}", db)
    return server.url(db).replace(f"{STATION}:{STATION_PASSWORD}@", f"{READER}:{READER_PASSWORD}@")


def test_a_read_only_role_serves_every_get(pg_server: PgServer, tmp_path: Path) -> None:
    db = pg_server.create_database()
    with StationLog(STATION_ID, None, pg_server.url(db), "ana") as log:
        log.set_thresholds("rms<0.08,views>=12")
        made = [log_run(log, i) for i in range(3)]
    reader = _reader(pg_server, db)
    with open_store(reader) as store:  # the role cannot write: the test would prove nothing else
        assert store.online and store.station_thresholds(STATION_ID) == "rms<0.08,views>=12"
        with pytest.raises(StorageError, match="read-only transaction"):
            store.set_station_thresholds(STATION_ID, "rms<9")
    spool = spool_of(reader)  # the station's (it holds the thresholds it judged by)
    station = StationServer(
        ["--port", str(tmp_path / "no-camera"), "--target", TEST_SCENARIO["target"], "--db", reader]
        + ["--station", STATION_ID]
    )
    try:
        host, port = station.base.removeprefix("http://").rsplit(":", 1)
        # another run of this station spools a run meanwhile (its server was away): a GET that
        # pushed it would write, which the role refuses
        with open_store(pg_server.url(db, password="not-it"), spool=spool, notify=lambda _: None) as away:
            away.add_calibration(
                station_result(STATION_ID, 9),
                serial="CAM-AWAY",
                station=STATION_ID,
                verdict=Verdict(True, []),
                run_uuid=new_run_uuid(),
            )
        spooled = spool.read_bytes()
        for _ in range(20):
            for path in ("/", "/static/station.js", "/api/station", "/api/history"):
                status, body = get((host, int(port)), path)
                assert status == 200, (path, status, body)
        assert body["station"] == STATION_ID
        rows = body["rows"]
        assert [r["time_utc"] for r in rows] == sorted((r["time_utc"] for r in rows), reverse=True)
        assert sorted((r["kind"], r["serial"], r["sequence"]) for r in rows) == sorted(
            (kind, serial, sequence) for serial, sequence in made for kind in ("flash", "calibrate")
        )
        assert get((host, int(port)), "/api/station")[1]["thresholds"] == "rms<0.08,views>=12"
    finally:
        assert station.stop() == 0, station.stderr
    assert spool.read_bytes() == spooled  # nothing cached, nothing marked pushed
    with open_store(pg_server.url(db)) as store:
        assert store.count("calibrate") == 3 and store.station_history(STATION_ID)[-1]["operator"] == "ana"


def test_a_stations_history_is_its_last_runs_newest_first(store_location: str) -> None:
    verdicts = [Verdict(True, []), Verdict(False, ["rms<0.01: measured 0.05"])]
    with open_store(store_location) as store:
        keys = []
        for i in range(6):
            keys.append(new_run_uuid())
            store.add_calibration(
                station_result(STATION_ID, i), serial=f"{STATION_ID}-CAM-{i % 5}", station=STATION_ID,
                verdict=verdicts[i % 2], run_uuid=keys[-1], time_utc=f"2025-03-0{i + 1}T08:00:00Z",
            )  # fmt: skip
        store.add_calibration(  # another station's run is not this one's history
            station_result("other", 0), serial="CAM-X", station="other", verdict=verdicts[0],
            time_utc="2025-03-09T08:00:00Z",
        )  # fmt: skip
        for i in (0, 2, 4):  # the ones that passed were flashed, an hour after each
            store.add_flash(
                station_record(STATION_ID, i), station=STATION_ID,
                calibration_uuid=keys[i], time_utc=f"2025-03-0{i + 1}T09:00:00Z",
            )  # fmt: skip
        recent = store.recent(STATION_ID, 5)
        everything = store.recent(STATION_ID, 100)
    assert [(r["time_utc"][:13], r["kind"]) for r in recent] == [
        ("2025-03-06T08", "calibrate"),
        ("2025-03-05T09", "flash"),
        ("2025-03-05T08", "calibrate"),
        ("2025-03-04T08", "calibrate"),
        ("2025-03-03T09", "flash"),
    ]
    assert [r["result"] for r in recent[:4:2]] == ["FAIL", "PASS"]
    assert recent[3]["failures"] == ["rms<0.01: measured 0.05"]
    assert len(everything) == 9 and all(r["serial"] != "CAM-X" for r in everything)
    # a flashed calibration carries the sequence its flash wrote; the flash its CRC
    flashed = {r["time_utc"][:10]: r for r in everything if r["kind"] == "calibrate" and r["sequence"]}
    assert sorted(flashed) == ["2025-03-01", "2025-03-03", "2025-03-05"]
    assert all(r["sequence"] == int(r["time_utc"][9]) for r in flashed.values())
    assert (
        recent[1]["result"] == f"read back identical, CRC {recent[1]['crc']}" and recent[1]["sequence"] == 5
    )
