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

The spool also keeps the station thresholds the server last gave, so that an
offline station judges its cameras by its own thresholds, not by none.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dotcal.storage.base import SQLStore
from dotcal.storage.common import Row, UnreachableError, default_db_path
from dotcal.storage.pg_engine import PostgresStore, open_postgres
from dotcal.storage.sqlite_engine import SQLiteStore, open_sqlite
from dotcal.storage.url import DatabaseURL

Notify = Callable[[str], None]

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


def push(source: SQLiteStore, dest: SQLStore, target: str, batch: int = 200) -> tuple[int, int]:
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


class PlantStore(SQLStore):
    """The plant's PostgreSQL log as one station uses it: rows go to the server, or to
    the spool while it cannot be reached; reads come from the server, or while
    offline from the spool (this station's rows and the thresholds last seen)."""

    engine = "postgresql"

    def __init__(self, url: DatabaseURL, spool: Path, notify: Notify) -> None:
        self.url = url
        self.path = url.redacted
        self.spool_path = spool
        self.notify = notify
        self.server: PostgresStore | None = None
        self._spool: SQLiteStore | None = None
        self.last_sync: SyncResult | None = None

    @classmethod
    def open(cls, url: DatabaseURL, spool: Path | None = None, notify: Notify | None = None) -> PlantStore:
        store = cls(url, spool or spool_path(url), notify or say_on_stderr)
        try:
            store.server = open_postgres(url)
        except UnreachableError as exc:
            store._offline(exc)
            return store
        if store.spool_path.exists():
            try:
                store.push_spool()
            except UnreachableError as exc:
                store._offline(exc)
        return store

    @property
    def online(self) -> bool:
        return self.server is not None

    def spool(self) -> SQLiteStore:
        if self._spool is None:
            self._spool = open_sqlite(self.spool_path)
        return self._spool

    def _offline(self, exc: UnreachableError) -> None:
        if self.server is not None:
            with contextlib.suppress(Exception):  # the connection is already gone
                self.server.close()
            self.server = None
        if self.url.identity not in _said_offline:
            _said_offline.add(self.url.identity)
            self.notify(
                f"{exc}; carrying on into the local spool {self.spool_path} "
                "(`dotcal sync` pushes it once the server is back, and so does the next run that reaches it)"
            )

    def push_spool(self) -> SyncResult:
        """Pushes what the spool holds for this server (UnreachableError if it is offline)."""
        if self.server is None:
            raise UnreachableError(f"{self.path}: not connected")
        new, already = push(self.spool(), self.server, self.url.identity)
        self.last_sync = SyncResult(new, already, self.spool_path, self.path)
        if new:
            self.notify(f"pushed {new} spooled record(s) from {self.spool_path} to {self.path}")
        return self.last_sync

    # -- SQLStore over the server or the spool ------------------------------------------------------

    def _sql(self, text: str) -> str:
        return text  # the store that runs it converts

    def _transaction(self) -> Any:  # pragma: no cover - append and _rows choose the store
        raise NotImplementedError

    def _rows(self, sql: str, args: Sequence[Any] = ()) -> list[dict[str, Any]]:
        if self.server is not None:
            try:
                return self.server._rows(self.server._sql(sql), args)
            except UnreachableError as exc:
                self._offline(exc)
        spool = self.spool()
        return spool._rows(sql, args)

    def append(self, rows: Sequence[Row], *, skip_existing: bool = False, journal: bool = True) -> list[int]:
        if self.server is not None:
            try:
                return self.server.append(rows, skip_existing=skip_existing)
            except UnreachableError as exc:
                # The server may have committed before it went: the spool keeps the rows with
                # their keys, and the push stores each run once.
                self._offline(exc)
        return self.spool().append(rows, skip_existing=skip_existing, journal=journal)

    def station_thresholds(self, station: str) -> str | None:
        if self.server is not None:
            try:
                row = self.server.latest_thresholds_row(station)
            except UnreachableError as exc:
                self._offline(exc)
            else:
                if row is not None:  # kept for the days the server is away; never pushed back
                    self.spool().append([row], skip_existing=True, journal=False)
                return None if row is None else str(row.values["thresholds"])
        return self.spool().station_thresholds(station)

    def close(self) -> None:
        for store in (self.server, self._spool):
            if store is not None:
                store.close()
        self.server = self._spool = None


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
