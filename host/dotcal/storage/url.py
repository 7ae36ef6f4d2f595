"""Where the station log lives: a file path or `sqlite:///path` (one station),
or `postgresql://[user[:password]@][host][:port]/dbname[?param=value&...]` (the
plant). Every libpq parameter in the query (`sslmode`, `sslrootcert`,
`sslcert`, `sslkey`, `host=/socket/dir`, `options`, ...) goes to the server as
written; the password may come from the URL, PGPASSWORD or ~/.pgpass, as
libpq finds it.

A password is never shown: messages name `redacted` (the URL with `***` for
the password), and `scrub` takes the password out of any text before it is
printed.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import parse_qsl, unquote, urlsplit, urlunsplit

from dotcal.storage.common import StorageError

#: Seconds to wait for a plant server that does not answer, unless the URL or PGCONNECT_TIMEOUT says.
CONNECT_TIMEOUT_S = 5

_SECRET_PARAMS = ("password", "sslpassword")


@dataclass(frozen=True)
class DatabaseURL:
    """A postgresql:// URL, parsed once."""

    conninfo: str  # as given: libpq reads it
    redacted: str
    params: dict[str, str]
    secrets: tuple[str, ...]

    def scrub(self, text: str) -> str:
        """text with every secret this URL or the environment holds replaced by ***."""
        for secret in (*self.secrets, os.environ.get("PGPASSWORD", "")):
            if len(secret) >= 1:
                text = text.replace(secret, "***")
        return text

    def defaults(self) -> dict[str, int]:
        """Connection settings dotcal adds when the URL and the environment leave them out."""
        if "connect_timeout" in self.params or os.environ.get("PGCONNECT_TIMEOUT"):
            return {}
        return {"connect_timeout": CONNECT_TIMEOUT_S}

    @property
    def identity(self) -> str:
        """The server and database, with no user and no secret: what a spool is pushed to."""
        host = self.params.get("host") or os.environ.get("PGHOST") or ""
        port = self.params.get("port") or os.environ.get("PGPORT") or "5432"
        name = self.params.get("dbname") or os.environ.get("PGDATABASE") or ""
        return f"{host}:{port}/{name}"

    @property
    def spool_name(self) -> str:
        """A file name for this server's spool, the same for every run of this station."""
        digest = hashlib.sha256(self.identity.encode()).hexdigest()[:12]
        name = "".join(c if c.isalnum() or c in "-_" else "_" for c in self.params.get("dbname", "db"))
        return f"spool-{name[:40]}-{digest}.db"


def is_postgres(location: str) -> bool:
    return location.startswith(("postgresql://", "postgres://"))


def parse_postgres(url: str) -> DatabaseURL:
    parts = urlsplit(url)
    secrets = []
    if parts.password:
        secrets += [parts.password, unquote(parts.password)]
    try:
        query = parse_qsl(parts.query, keep_blank_values=True, strict_parsing=bool(parts.query))
    except ValueError:
        raise StorageError(f"{_redact(url)}: the query part is not key=value&...") from None
    params = {k: v for k, v in query}
    for key in _SECRET_PARAMS:
        if params.get(key):
            secrets.append(params[key])
    netloc_host = parts.hostname or ""
    if netloc_host:
        params.setdefault("host", unquote(netloc_host))
    try:
        if parts.port:
            params.setdefault("port", str(parts.port))
    except ValueError:
        raise StorageError(f"{_redact(url)}: the port is not a number") from None
    if parts.path.strip("/"):
        params.setdefault("dbname", unquote(parts.path.lstrip("/")))
    return DatabaseURL(url, _redact(url), params, tuple(s for s in secrets if s))


def _redact(url: str) -> str:
    """The URL with its password (in the user part or the query) replaced by ***."""
    parts = urlsplit(url)
    netloc = parts.netloc
    if parts.password is not None:
        user_part, _, host_part = netloc.rpartition("@")
        user = user_part.split(":", 1)[0]
        netloc = f"{user}:***@{host_part}"
    query = parts.query
    if query:
        pieces = []
        for piece in query.split("&"):
            key, eq, _ = piece.partition("=")
            pieces.append(f"{key}=***" if eq and unquote(key) in _SECRET_PARAMS else piece)
        query = "&".join(pieces)
    return urlunsplit((parts.scheme, netloc, parts.path, query, parts.fragment))


def sqlite_path(location: str) -> Path:
    """The file of a path or sqlite:/// URL (sqlite:///relative, sqlite:////absolute)."""
    if location.startswith("sqlite://"):
        rest = location.removeprefix("sqlite://")
        if not rest.startswith("/") or len(rest) < 2:
            raise StorageError(f"{location}: write sqlite:///relative/file.db or sqlite:////absolute/file.db")
        return Path(unquote(rest[1:]))
    if "://" in location:
        scheme = location.split("://", 1)[0]
        raise StorageError(
            f"{location.split('@')[-1]}: unknown database scheme {scheme!r}; give a file path, "
            "sqlite:///FILE or postgresql://USER@HOST/DBNAME"
        )
    return Path(location)
