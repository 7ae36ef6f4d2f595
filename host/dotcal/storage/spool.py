"""A station's view of the plant database, with the local spool that keeps it
working when the server cannot be reached.

While the server answers, rows go to it. When it cannot be reached (down,
unknown host, wrong password, TLS refused) or stops answering mid-run, the
station says so once per run and appends into a SQLite file of its own (the
spool, next to the default station log), which holds rows as the station
made them, with their run keys. `sync`, and every later run that reaches the
server, pushes the spool's rows in the order they were made; the server
keeps one row per run key, so a row pushed twice (a push cut short, two runs
pushing at once) is stored once. The spool keeps its rows (append-only, like
every log) and notes in `pushed` what reached which server.

A push is a write, so only what writes pushes: `sync`, a run logged while the
server answers (the spool first, so the server keeps the order the runs were
made in), and the station's server when it starts (`push_pending`). Opening a
store and reading from it never do. A store that lost its server tries it again
once RETRY_S have passed (the station's server lives for a shift).

The spool also keeps the station thresholds the server last gave when a run
is judged, so that an offline station judges its cameras by its own
thresholds, not by none.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from dotcal.storage.common import Row, UnreachableError, default_db_path
from dotcal.storage.pg_engine import PostgresStore, open_postgres
from dotcal.storage.sqlite_engine import SQLiteStore, open_sqlite
from dotcal.storage.store import RecordQuery, Store
from dotcal.storage.url import DatabaseURL

Notify = Callable[[str], None]
T = TypeVar("T")

#: Seconds a store that lost its server answers from the spool before it tries the server again.
RETRY_S = 30.0

#: Servers this process has already said are unreachable (one line per run, not per record).
_said_offline: set[str] = set()


def say_on_stderr(text: str) -> None:
    print(f"dotcal: {text}", file=sys.stderr, flush=True)


def spool_path(url: DatabaseURL) -> Path:
    """The spool of this station for this server: under the user's data folder."""
    return default_db_path().parent / url.spool_name


@dataclass(frozen=True)
class SyncResult:
    pushed: int  # rows the server did not have
    already: int  # rows it had (a push repeated): stored once all the same
    spool: Path
    server: str

    @property
    def total(self) -> int:
        return self.pushed + self.already


def push(source: SQLiteStore, dest: Store, target: str, batch: int = 200) -> tuple[int, int]:
    """Copies every row of `source` not yet pushed to `target` into `dest`, oldest first,
    one transaction per batch; returns (rows new to dest, rows it already had)."""
    new = already = 0
    while True:
        todo = source.pending(target, limit=batch)
        if not todo:
            return new, already
        rows: list[Row] = []
        for kind, key in todo:
            rows.extend(source.rows(kind, [key]))
        ids = dest.append(rows, skip_existing=True)
        source.mark_pushed(target, [key for _, key in todo])
        added = sum(1 for i in ids if i)
        new += added
        already += len(todo) - added


class PlantStore(Store):
    """The plant's PostgreSQL log as one station uses it: rows go to the server, or to
    the spool while it cannot be reached; reads come from the server, or while
    offline from the spool (this station's rows and the thresholds last seen). Each
    call is the same call of one of the two stores."""

    engine = "postgresql"

    def __init__(self, url: DatabaseURL, spool: Path, notify: Notify, connections: int = 1) -> None:
        self.url = url
        self.path = url.redacted
        self.spool_path = spool
        self.notify = notify
        self.connections = connections
        self.server: PostgresStore | None = None
        self._spool: SQLiteStore | None = None
        self._no_spool: SQLiteStore | None = None  # read in place of a spool not made yet
        self.last_sync: SyncResult | None = None
        self._retry_at = 0.0
        #: Whether the spool may hold rows the server lacks (None: not looked at yet).
        self._pending: bool | None = None
        self._lock = threading.RLock()  # the server's coming and going, the spool's opening

    @classmethod
    def open(
        cls, url: DatabaseURL, spool: Path | None = None, notify: Notify | None = None, connections: int = 1
    ) -> PlantStore:
        store = cls(url, spool or spool_path(url), notify or say_on_stderr, connections)
        store._reachable()
        return store

    @property
    def online(self) -> bool:
        return self.server is not None

    def spool(self) -> SQLiteStore:
        with self._lock:
            if self._spool is None:
                self._spool = open_sqlite(self.spool_path)
            return self._spool

    def _reachable(self) -> PostgresStore | None:
        """The server; None while it cannot be reached (tried again after RETRY_S)."""
        with self._lock:
            if self.server is None and time.monotonic() >= self._retry_at:
                try:
                    self.server = open_postgres(self.url, self.connections)
                except UnreachableError as exc:
                    self._offline(exc)
            return self.server

    def _offline(self, exc: UnreachableError) -> None:
        with self._lock:
            self._retry_at = time.monotonic() + RETRY_S
            if self.server is not None:
                with contextlib.suppress(Exception):  # the connections are already gone
                    self.server.close()
                self.server = None
        if self.url.identity not in _said_offline:
            _said_offline.add(self.url.identity)
            self.notify(
                f"{exc}; carrying on into the local spool {self.spool_path} "
                "(`dotcal sync` pushes it once the server is back, and so does the next run that reaches it)"
            )

    def _either(self, call: Callable[[Store], T]) -> T:
        """`call` (a read) on the server, else (unreachable) on the spool; a spool that does
        not exist yet is read as an empty one, never made by a read."""
        server = self._reachable()
        if server is not None:
            try:
                return call(server)
            except UnreachableError as exc:
                self._offline(exc)
        with self._lock:
            if self._spool is None and not self.spool_path.exists():
                if self._no_spool is None:
                    self._no_spool = open_sqlite(":memory:")
                return call(self._no_spool)
        return call(self.spool())

    # -- writing: the spool's rows first --------------------------------------------------------

    def _push(self, server: PostgresStore) -> SyncResult:
        new, already = push(self.spool(), server, self.url.identity)
        self.last_sync = SyncResult(new, already, self.spool_path, self.path)
        self._pending = False
        if new:
            self.notify(f"pushed {new} spooled record(s) from {self.spool_path} to {self.path}")
        return self.last_sync

    def push_spool(self) -> SyncResult:
        """Pushes what the spool holds for this server (UnreachableError if it is offline)."""
        server = self._reachable()
        if server is None:
            raise UnreachableError(f"{self.path}: not connected")
        return self._push(server)

    def push_pending(self) -> None:
        if self._pending is None:
            self._pending = self.spool_path.exists()
        if not self._pending:
            return
        server = self._reachable()
        if server is not None:
            try:
                self._push(server)
            except UnreachableError as exc:
                self._offline(exc)

    def append(self, rows: Sequence[Row], *, skip_existing: bool = False, journal: bool = True) -> list[int]:
        self.push_pending()
        server = self._reachable()
        if server is not None:
            try:
                return server.append(rows, skip_existing=skip_existing)
            except UnreachableError as exc:
                # The server may have committed before it went: the spool keeps the rows with
                # their keys, and the push stores each run once.
                self._offline(exc)
        self._pending = self._pending or journal
        return self.spool().append(rows, skip_existing=skip_existing, journal=journal)

    def thresholds_to_judge_by(self, station: str) -> str | None:
        server = self._reachable()
        if server is not None:
            try:
                row = server.latest_thresholds_row(station)
            except UnreachableError as exc:
                self._offline(exc)
            else:
                if row is not None:  # kept for the days the server is away; never pushed back
                    self.spool().append([row], skip_existing=True, journal=False)
                return None if row is None else str(row.values["thresholds"])
        return self.spool().station_thresholds(station)

    # -- reading: the server's answer, else the spool's --------------------------------------------

    def select(self, query: RecordQuery) -> list[dict[str, Any]]:
        return self._either(lambda s: s.select(query))

    def recent(self, station: str, limit: int) -> list[dict[str, Any]]:
        return self._either(lambda s: s.recent(station, limit))

    def flashes(self, serial: str, *, with_record: bool = False) -> list[dict[str, Any]]:
        return self._either(lambda s: s.flashes(serial, with_record=with_record))

    def last_accepted(self, serial: str, sequence: int | None = None) -> dict[str, Any] | None:
        return self._either(lambda s: s.last_accepted(serial, sequence))

    def has_run(self, run_uuid: str) -> bool:
        return self._either(lambda s: s.has_run(run_uuid))

    def rows(self, kind: str, run_uuids: Sequence[str]) -> Iterator[Row]:
        return iter(self._either(lambda s: list(s.rows(kind, run_uuids))))

    def count(self, kind: str) -> int:
        return self._either(lambda s: s.count(kind))

    def latest_thresholds_row(self, station: str) -> Row | None:
        return self._either(lambda s: s.latest_thresholds_row(station))

    def stations(self) -> dict[str, str]:
        return self._either(lambda s: s.stations())

    def station_history(self, station: str) -> list[dict[str, Any]]:
        return self._either(lambda s: s.station_history(station))

    def close(self) -> None:
        with self._lock:
            for store in (self.server, self._spool, self._no_spool):
                if store is not None:
                    store.close()
            self.server = self._spool = self._no_spool = None


def sync(url: DatabaseURL, spool: Path | None = None, notify: Notify | None = None) -> SyncResult:
    """Pushes the station's spool into the plant database now; UnreachableError (one line)
    if the server still cannot be reached."""
    path = spool or spool_path(url)
    try:
        server = open_postgres(url)
    except UnreachableError as exc:
        kept = f"{path} keeps its runs for the next sync or run" if path.exists() else "there is no spool"
        raise UnreachableError(f"{exc}; nothing pushed ({kept})") from None
    try:
        if not path.exists():
            return SyncResult(0, 0, path, url.redacted)
        with open_sqlite(path) as source:
            new, already = push(source, server, url.identity)
    finally:
        server.close()
    result = SyncResult(new, already, path, url.redacted)
    if notify is not None:
        notify(f"pushed {new} spooled record(s) from {path} to {url.redacted}")
    return result
