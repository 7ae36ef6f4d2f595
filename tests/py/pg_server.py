"""A throw-away PostgreSQL server for the storage tests and benchmarks: initdb and
pg_ctl (Debian's postgresql package, `make deps`) in a temporary folder, on a Unix
socket in that folder and on 127.0.0.1 at a free port.

The server refuses to run as root, so under root (CI, containers) it runs as the
unprivileged user `nobody`, through setpriv. Logins: `dotcal_admin` (trust, on the
socket only) sets up databases; `station` (a password, SCRAM) is what a station
logs in as, owner of the databases it logs into.

`pg_server` is a session fixture (one server for the run); `PgServer` starts more
(the server-loss tests stop and start their own). A missing program fails with a
message naming it, never a skip.
"""

from __future__ import annotations

import contextlib
import os
import pwd
import shutil
import socket
import subprocess
import tempfile
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any, Self
from urllib.parse import quote

import pytest

ADMIN = "dotcal_admin"
STATION = "station"
STATION_PASSWORD = "s3cret-Pw_for-tests"


def find_bindir() -> Path:
    """The folder of initdb and pg_ctl: on PATH, else pg_config --bindir, else the newest
    of Debian's versioned folders."""
    found = shutil.which("initdb")
    if found and shutil.which("pg_ctl"):
        return Path(found).resolve().parent
    pg_config = shutil.which("pg_config")
    if pg_config:
        out = subprocess.run([pg_config, "--bindir"], capture_output=True, text=True, check=False)
        bindir = Path(out.stdout.strip())
        if (bindir / "initdb").exists():
            return bindir
    debian = Path(os.sep, "usr", "lib", "postgresql")
    candidates = sorted(
        debian.glob(os.path.join("*", "bin", "initdb")),
        key=lambda p: int(p.parent.parent.name) if p.parent.parent.name.isdigit() else 0,
    )
    if candidates:
        return candidates[-1].parent
    raise RuntimeError(
        "PostgreSQL server programs not found (initdb and pg_ctl: not on PATH, not in "
        "`pg_config --bindir`, no postgresql/*/bin under /usr/lib): install Debian's postgresql "
        "package (`make deps` does)"
    )


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class PgServer:
    """One PostgreSQL cluster in its own temporary folder."""

    def __init__(self, durable: bool = False) -> None:
        self.durable = durable  # fsync on, as a real server runs (the benchmark)
        self.bindir = find_bindir()
        self.root = Path(tempfile.mkdtemp(prefix="dotcal-pg-"))
        self.data = self.root / "data"
        self.port = _free_port()
        self._as_user: list[str] = []
        if os.geteuid() == 0:
            setpriv = shutil.which("setpriv")
            if setpriv is None:
                raise RuntimeError("running as root needs setpriv (util-linux) to start PostgreSQL as nobody")
            user = pwd.getpwnam("nobody")
            os.chown(self.root, user.pw_uid, user.pw_gid)
            self._as_user = [
                setpriv,
                f"--reuid={user.pw_uid}",
                f"--regid={user.pw_gid}",
                "--clear-groups",
                "--",
            ]
        self.root.chmod(0o700)
        self._initdb()
        self.running = False

    def _run(self, *args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
        env = {k: v for k, v in os.environ.items() if not k.startswith("PG")}
        env["LC_ALL"] = "C"
        res = subprocess.run(
            [*self._as_user, *args],
            capture_output=True,
            text=True,
            env=env,
            cwd=self.root,
            check=False,
        )
        if check and res.returncode != 0:
            raise RuntimeError(f"{' '.join(args)} failed ({res.returncode}): {res.stdout}{res.stderr}")
        return res

    def _initdb(self) -> None:
        self._run(
            str(self.bindir / "initdb"),
            "-D",
            str(self.data),
            "-U",
            ADMIN,
            "--auth=trust",
            "--encoding=UTF8",
            "--locale=C",
            "--no-sync",
        )
        (self.data / "pg_hba.conf").write_text(
            f"local all {ADMIN} trust\nlocal all all scram-sha-256\nhost all all 127.0.0.1/32 scram-sha-256\n"
        )
        with (self.data / "postgresql.conf").open("a") as conf:
            conf.write(
                f"listen_addresses = '127.0.0.1'\nport = {self.port}\n"
                f"unix_socket_directories = '{self.root}'\n"
                # fsync off: a test server's files need not survive the machine, only the
                # server (a commit is written before it is acknowledged, so an immediate stop
                # loses nothing acknowledged; synchronous_commit stays on for that reason)
                + ("" if self.durable else "fsync = off\nfull_page_writes = off\n")
                + "max_connections = 60\nshared_buffers = 32MB\n"
            )

    def start(self) -> None:
        log = self.root / "server.log"
        self._run(
            str(self.bindir / "pg_ctl"),
            "-D",
            str(self.data),
            "-l",
            str(log),
            "-w",
            "-t",
            "60",
            "start",
        )
        self.running = True
        self._admin_sql(
            f"DO $$ BEGIN IF NOT EXISTS (SELECT FROM pg_roles WHERE rolname = '{STATION}') THEN "
            f"CREATE ROLE {STATION} LOGIN PASSWORD '{STATION_PASSWORD}'; END IF; END $$"
        )

    def stop(self, mode: str = "fast") -> None:
        if self.running:
            self._run(
                str(self.bindir / "pg_ctl"),
                "-D",
                str(self.data),
                "-m",
                mode,
                "-w",
                "stop",
                check=False,
            )
            self.running = False

    def remove(self) -> None:
        self.stop()
        shutil.rmtree(self.root, ignore_errors=True)

    def __enter__(self) -> Self:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.remove()

    # -- databases ------------------------------------------------------------------------------------

    def _admin_sql(self, sql: str, dbname: str = "postgres") -> list[Any]:
        import psycopg

        with psycopg.connect(
            host=str(self.root),
            port=self.port,
            user=ADMIN,
            dbname=dbname,
            autocommit=True,
        ) as c:
            cur = c.execute(sql)  # type: ignore[arg-type]
            return list(cur.fetchall()) if cur.description is not None else []

    def admin(self, sql: str, dbname: str) -> list[Any]:
        """Runs one statement as the administrator (not a station) in `dbname`."""
        return self._admin_sql(sql, dbname)

    def create_database(self, name: str | None = None) -> str:
        name = name or f"plant_{uuid.uuid4().hex[:12]}"
        self._admin_sql(f"CREATE DATABASE {name} OWNER {STATION}")
        return name

    def url(
        self,
        dbname: str,
        *,
        password: str | None = STATION_PASSWORD,
        tcp: bool = False,
        **params: str,
    ) -> str:
        """A station's URL for `dbname`: on the Unix socket, or on 127.0.0.1 with tcp."""
        auth = STATION if password is None else f"{STATION}:{quote(password, safe='')}"
        query = dict(params)
        if tcp:
            where = f"127.0.0.1:{self.port}"
        else:
            where = ""
            query = {"host": str(self.root), "port": str(self.port), **query}
        text = "&".join(f"{k}={quote(v, safe='/')}" for k, v in query.items())
        return f"postgresql://{auth}@{where}/{dbname}" + (f"?{text}" if text else "")


@pytest.fixture(scope="session")
def pg_server() -> Iterator[PgServer]:
    with PgServer() as server:
        yield server


@pytest.fixture()
def pg_url(pg_server: PgServer) -> str:
    """A fresh, empty plant database for one test."""
    return pg_server.url(pg_server.create_database())


@pytest.fixture(params=["sqlite", "postgresql"])
def store_location(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    """The same storage test against a SQLite file and a PostgreSQL database."""
    if request.param == "sqlite":
        return str(tmp_path / "station.db")
    return str(request.getfixturevalue("pg_url"))


@contextlib.contextmanager
def own_server() -> Iterator[PgServer]:
    """A server of one test's own, stopped and removed at its end."""
    with PgServer() as server:
        yield server
