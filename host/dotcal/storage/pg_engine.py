"""The station log in a PostgreSQL database: the plant's one log of every line,
station and camera (psycopg 3).

The schema is versioned in `dotcal_schema` (one row per step applied). The
first dotcal to connect applies what is missing inside a transaction that
holds an advisory lock, so stations that start at once take turns and each
step runs once. PostgreSQL starts at schema 3, the first version that has it;
the numbers are the SQLite file's, so "schema 3" means the same tables in both.

Every table refuses UPDATE, DELETE and TRUNCATE with a trigger, for every
role, the owner included: history is append-only.

A store holds a pool of connections for its life (psycopg_pool): a command's run
needs one, the station's server a few (its cameras and its pages at once), and none
of them connects again per call. The migrations are checked once, when it opens.
"""

from __future__ import annotations

import logging
import re
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from dotcal.storage.base import SQLStore
from dotcal.storage.common import StorageError, UnreachableError, utc_now
from dotcal.storage.schema import (
    CALIBRATIONS,
    FLASHES,
    SCHEMA_VERSION,
    STATION_SETTINGS,
    VERIFICATIONS,
    create_indexes,
    create_table,
)
from dotcal.storage.url import CONNECT_TIMEOUT_S, DatabaseURL

#: Any fixed number: the key of the advisory lock that serialises migrations of one database.
_MIGRATION_LOCK = 0x64_6F_74_63_61_6C  # "dotcal"

_TABLES = ("calibrations", "verifications", "flashes", "station_settings", "dotcal_schema")

STEP_3 = [
    """CREATE FUNCTION dotcal_append_only() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
    RAISE EXCEPTION 'dotcal: % is append-only (% refused)', TG_TABLE_NAME, TG_OP;
END $$""",
    *(
        stmt
        for table in (CALIBRATIONS, VERIFICATIONS, FLASHES, STATION_SETTINGS)
        for stmt in (create_table(table, "postgresql", 3), *create_indexes(table, 3))
    ),
    *(
        stmt
        for table in _TABLES
        for stmt in (
            f"CREATE TRIGGER {table}_append_only BEFORE UPDATE OR DELETE ON {table}"
            " FOR EACH ROW EXECUTE FUNCTION dotcal_append_only()",
            f"CREATE TRIGGER {table}_no_truncate BEFORE TRUNCATE ON {table}"
            " FOR EACH STATEMENT EXECUTE FUNCTION dotcal_append_only()",
        )
    ),
]

#: The statements that take a database to each version; a fresh one gets them all, in order.
MIGRATIONS: dict[int, list[str]] = {3: STEP_3}


def _psycopg() -> Any:
    try:
        import psycopg
    except ImportError:  # pragma: no cover - a dependency of the package
        raise StorageError("PostgreSQL needs the psycopg package (pip install 'psycopg[binary]')") from None
    return psycopg


def _one_line(exc: BaseException, url: DatabaseURL) -> str:
    """libpq's message, on one line, with nothing secret in it."""
    text = " ".join(str(exc).split())
    text = re.sub(r"^connection failed: ", "", text)
    return url.scrub(text) or type(exc).__name__


#: Seconds a call waits for one of the pool's connections while the others are busy.
POOL_WAIT_S = 60.0

# A server that goes away is said once, by the store (a plant store: with the spool it
# carries on into), not again in the pool's own words on stderr.
logging.getLogger("psycopg.pool").addHandler(logging.NullHandler())


class PostgresStore(SQLStore):
    """A station log in a PostgreSQL database; `path` is the URL without its password.
    Each call borrows a connection of the pool; a transaction keeps its one throughout
    (the thread's own, in `_held`)."""

    engine = "postgresql"

    def __init__(self, url: DatabaseURL, pool: Any) -> None:
        self.url = url
        self.path = url.redacted
        self.pool = pool
        self._psycopg = _psycopg()
        self._held = threading.local()

    def _sql(self, text: str) -> str:
        return text.replace("?", "%s")

    def _failed(self, exc: Exception) -> StorageError:
        """A psycopg error as one line: UnreachableError when the server is away. The pool's
        time-out is an OperationalError too, whether the server went away (the pool cannot
        connect) or every connection was busy; only the first may send the station offline
        to its spool, so a plain connection tells which."""
        from psycopg_pool import PoolTimeout

        away = isinstance(exc, self._psycopg.OperationalError)
        if isinstance(exc, PoolTimeout):
            away = not self._server_answers()
        kind = UnreachableError if away else StorageError
        return kind(f"{self.path}: {_one_line(exc, self.url)}")

    def _server_answers(self) -> bool:
        settings = {"autocommit": True, **self.url.defaults()}
        try:
            with self._psycopg.connect(self.url.conninfo, **settings):
                return True
        except self._psycopg.Error:
            return False

    @contextmanager
    def _connection(self) -> Iterator[Any]:
        held = getattr(self._held, "connection", None)
        if held is not None:
            yield held
            return
        # getconn/putconn, not pool.connection(): each statement commits itself (autocommit), and
        # a transaction is the connection's own, so there is nothing for the pool to end here
        connection = self.pool.getconn()
        try:
            yield connection
        finally:
            self.pool.putconn(connection)

    @contextmanager
    def _transaction(self) -> Iterator[None]:
        before = getattr(self._held, "connection", None)
        try:
            with self._connection() as connection, connection.transaction():
                self._held.connection = connection
                try:
                    yield
                finally:
                    self._held.connection = before
        except self._psycopg.Error as exc:
            raise self._failed(exc) from None

    def _rows(self, sql: str, args: Sequence[Any] = ()) -> list[dict[str, Any]]:
        try:
            with self._connection() as connection:
                cur = connection.execute(sql, list(args) if args else None)
                return list(cur.fetchall()) if cur.description is not None else []
        except self._psycopg.Error as exc:
            raise self._failed(exc) from None

    def close(self) -> None:
        self.pool.close()


def _version(connection: Any) -> int:
    # A scan of the catalog, not to_regclass: right after waiting for the lock, the name
    # lookup cache may not yet know the table another station has just created.
    exists = connection.execute(
        "SELECT EXISTS (SELECT 1 FROM pg_catalog.pg_class c JOIN pg_catalog.pg_namespace n"
        " ON n.oid = c.relnamespace WHERE c.relname = 'dotcal_schema' AND n.nspname = current_schema()) AS t"
    ).fetchone()["t"]
    if not exists:
        return 0
    got = connection.execute("SELECT MAX(version) AS v FROM dotcal_schema").fetchone()["v"]
    return int(got or 0)


def migrate(connection: Any, url: DatabaseURL) -> None:
    """Applies the steps the database lacks, under the migration lock; a database that
    is already current is not locked at all."""
    if _version(connection) == SCHEMA_VERSION:
        return
    with connection.transaction():
        connection.execute("SELECT pg_advisory_xact_lock(%s)", [_MIGRATION_LOCK])
        now = _version(connection)  # another station may have migrated while this one waited
        if now > SCHEMA_VERSION:
            raise StorageError(
                f"{url.redacted}: written by a newer dotcal (schema {now}, this one knows {SCHEMA_VERSION});"
                " upgrade dotcal"
            )
        if now == 0:
            connection.execute(
                "CREATE TABLE dotcal_schema (version INTEGER PRIMARY KEY, applied_utc TEXT NOT NULL)"
            )
        for version in sorted(v for v in MIGRATIONS if v > now):
            for statement in MIGRATIONS[version]:
                connection.execute(statement)
            connection.execute(
                "INSERT INTO dotcal_schema (version, applied_utc) VALUES (%s, %s)", [version, utc_now()]
            )


def open_postgres(url: DatabaseURL, connections: int = 1) -> PostgresStore:
    """Connects, migrates, and opens a pool of up to `connections` for the store's calls;
    UnreachableError (one line, no secret in it) when the server cannot be reached or
    refuses the login. The first connection is a plain one, for libpq's own reason when
    it fails (a pool would only time out), and is closed before the pool opens."""
    psycopg = _psycopg()
    from psycopg.rows import dict_row
    from psycopg_pool import ConnectionPool

    settings = {"autocommit": True, "row_factory": dict_row, **url.defaults()}
    try:
        with psycopg.connect(url.conninfo, **settings) as connection:
            migrate(connection, url)
    except psycopg.OperationalError as exc:
        raise UnreachableError(f"{url.redacted}: {_one_line(exc, url)}") from None
    except psycopg.ProgrammingError as exc:  # a malformed URL or an unknown parameter
        raise StorageError(f"{url.redacted}: {_one_line(exc, url)}") from None
    except psycopg.Error as exc:
        raise StorageError(f"{url.redacted}: cannot migrate the station log: {_one_line(exc, url)}") from None
    pool = ConnectionPool(
        url.conninfo,
        kwargs=settings,
        min_size=1,
        max_size=max(1, connections),
        open=False,
        timeout=POOL_WAIT_S,
        num_workers=1,
        name=f"dotcal {url.identity}",
    )
    try:
        pool.open(wait=True, timeout=float(url.defaults().get("connect_timeout", CONNECT_TIMEOUT_S)))
    except psycopg.OperationalError as exc:  # gone between the check and the pool
        pool.close()
        raise UnreachableError(f"{url.redacted}: {_one_line(exc, url)}") from None
    return PostgresStore(url, pool)
