"""`make bench-db`: the station log on SQLite and on PostgreSQL.

For each engine: how many calibration runs a station logs per second (each
run is its calibration row and the record it flashed, in one transaction, as
`calibrate --flash` leaves them), and how long the history of one camera takes
(`records(serial)` and `flashes(serial)`) in a log of 100,000 rows (60,000
calibrations, 30,000 flashes, 10,000 verifications of 2,000 cameras at 21
stations), and the last 50 runs and flashes of one station (`recent`, what the
browser station shows). The
PostgreSQL server is a throw-away one (tests/py/pg_server.py) on a Unix socket
of this machine, with fsync on like SQLite's file: a plant server over a network
adds its round trip to every figure.
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py"))

from dotcal.calibration.accept import Verdict
from dotcal.storage import new_run_uuid, open_store
from dotcal.storage.common import Row, calibration_row, flash_row, verification_row
from pg_server import PgServer
from storage_worker import station_record, station_result

CAMERAS = 2000


def _verification(serial: str, i: int) -> dict[str, Any]:
    cam = station_result("bench", i % 1000)["camera"]
    return {
        "camera_serial": serial,
        "target": "dots:9x7:20:d10",
        "calibration": dict(cam, sequence=i + 1, crc="0badcafe"),
        "views": [{}] * 4,
        "verify_rms_px": 0.03,
        "verify_max_px": 0.08,
        "verify_mean_mm": 0.004,
        "verify_max_mm": 0.01,
    }


def _run(station: str, i: int, serial: str | None = None) -> list[Row]:
    key = new_run_uuid()
    serial = serial or f"{station}-CAM-{i % 5}"
    cal = calibration_row(
        station_result(station, i),
        serial=serial,
        station=station,
        verdict=Verdict(True, []),
        run_uuid=key,
    )
    return [
        cal,
        flash_row(station_record(station, i), station=station, calibration_uuid=key),
    ]


def log_rate(store: Any, runs: int) -> float:
    """Runs per second, one transaction per run."""
    start = time.perf_counter()
    for i in range(runs):
        store.append(_run("rate", i))
    return runs / (time.perf_counter() - start)


def fill(store: Any, total: int, batch: int = 1000) -> float:
    """Fills the log to `total` rows (60 % calibrations, 30 % flashes, 10 % verifications); seconds taken."""
    start = time.perf_counter()
    rows: list[Row] = []
    n = 0
    i = 0
    while n < total:
        serial = f"CAM-{i % CAMERAS:05d}"
        station = f"line{i % 7}-st{i % 3}"
        cal = calibration_row(
            station_result(station, i % 1000), serial=serial, station=station,
            verdict=Verdict(i % 10 != 0, []), run_uuid=new_run_uuid(),
        )  # fmt: skip
        rows.append(cal)
        n += 1
        if i % 2 == 0 and n < total:
            rec = station_record("fill", i % 5)
            # the record's own serial is the one a flash is filed under
            rows.append(
                flash_row(
                    _reserial(rec, serial),
                    station=station,
                    calibration_uuid=cal.run_uuid,
                )
            )
            n += 1
        if i % 6 == 0 and n < total:
            rows.append(
                verification_row(_verification(serial, i), station=station, verdict=Verdict(True, []))
            )
            n += 1
        i += 1
        if len(rows) >= batch:
            store.append(rows)
            rows = []
    if rows:
        store.append(rows)
    return time.perf_counter() - start


_RESERIALED: dict[tuple[bytes, str], bytes] = {}


def _reserial(record: bytes, serial: str) -> bytes:
    from dotcal.device import protocol

    key = (record, serial)
    if key not in _RESERIALED:
        _RESERIALED[key] = protocol.encode_calib(dict(protocol.decode_calib(record), serial=serial))
    return _RESERIALED[key]


def history_time(store: Any, repeats: int) -> tuple[float, float, float, int]:
    """Median ms of records(serial), of flashes(serial) and of recent(station, 50), and
    the records one camera has."""
    rng, stations = random.Random(5), random.Random(6)  # the same cameras as without `recent`
    rec_ms, flash_ms, recent_ms, sizes = [], [], [], []
    for _ in range(repeats):
        serial = f"CAM-{rng.randrange(CAMERAS):05d}"
        t0 = time.perf_counter()
        sizes.append(len(store.records(serial)))
        t1 = time.perf_counter()
        store.flashes(serial)
        t2 = time.perf_counter()
        store.recent(f"line{stations.randrange(7)}-st{stations.randrange(3)}", 50)
        t3 = time.perf_counter()
        rec_ms.append((t1 - t0) * 1e3)
        flash_ms.append((t2 - t1) * 1e3)
        recent_ms.append((t3 - t2) * 1e3)
    return (
        statistics.median(rec_ms),
        statistics.median(flash_ms),
        statistics.median(recent_ms),
        int(statistics.median(sizes)),
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--rows",
        type=int,
        default=100_000,
        help="rows in the log the history is read from",
    )
    ap.add_argument("--runs", type=int, default=500, help="runs logged for the rate")
    ap.add_argument("--repeats", type=int, default=25, help="history queries timed")
    args = ap.parse_args()
    console = Console(width=170)
    table = Table(title=f"station log: logging and history of one camera in {args.rows:,} rows")
    for name, justify in (
        ("engine", "left"),
        ("runs/s logged", "right"),
        ("rows/s logged", "right"),
        (f"fill {args.rows:,} rows", "right"),
        ("history(serial) ms", "right"),
        ("flashes(serial) ms", "right"),
        ("recent(station, 50) ms", "right"),
        ("records per camera", "right"),
    ):
        table.add_column(name, justify=justify)  # type: ignore[arg-type]
    with (
        tempfile.TemporaryDirectory(prefix="dotcal-bench-db-") as tmp,
        PgServer() as server,
    ):
        locations = {
            "sqlite (file)": str(Path(tmp) / "station.db"),
            "postgresql (local socket)": server.url(server.create_database()),
        }
        for engine, location in locations.items():
            console.print(f"[dim]{engine}: logging {args.runs} runs, filling {args.rows:,} rows ...[/dim]")
            with open_store(location, spool=Path(tmp) / "spool.db") as store:
                rate = log_rate(store, args.runs)
            with open_store(location, spool=Path(tmp) / "spool.db") as store:
                seconds = fill(store, args.rows - 2 * args.runs)
                rec_ms, flash_ms, recent_ms, size = history_time(store, args.repeats)
            table.add_row(
                engine, f"{rate:,.0f}", f"{2 * rate:,.0f}", f"{seconds:.1f} s",
                f"{rec_ms:.2f}", f"{flash_ms:.2f}", f"{recent_ms:.2f}", str(size),
            )  # fmt: skip
    console.print(table)
    console.print(
        "A run is a calibration row and its flash (record bytes) in one transaction; the fill appends 1,000 "
        "rows per transaction, as `sync` pushes a spool."
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
