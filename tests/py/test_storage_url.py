"""Where the log lives: file paths and sqlite:/// URLs, postgresql:// URLs with
their parameters passed through, and the password kept out of every message."""

from __future__ import annotations

from pathlib import Path

import pytest

from dotcal.storage import StorageError, open_store, redacted
from dotcal.storage.url import parse_postgres, sqlite_path


def test_sqlite_locations(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert sqlite_path("station.db") == Path("station.db")
    assert sqlite_path("sqlite:///rel/station.db") == Path("rel/station.db")
    assert sqlite_path(f"sqlite:///{tmp_path}/a.db") == tmp_path / "a.db"
    with pytest.raises(StorageError, match="sqlite:///"):
        sqlite_path("sqlite://host/x.db")
    with pytest.raises(StorageError, match="unknown database scheme 'mysql'") as exc:
        open_store("mysql://root:Secret9@db/plant")
    assert "Secret9" not in str(exc.value)
    # DOTCAL_DB names the log when no location is given
    monkeypatch.setenv("DOTCAL_DB", f"sqlite:///{tmp_path}/env.db")
    with open_store() as store:
        assert store.engine == "sqlite" and store.path == tmp_path / "env.db"
    assert (tmp_path / "env.db").exists()


def test_the_password_never_shows() -> None:
    url = (
        "postgresql://qa:p%40ss:w0rd@db.plant.example:6543/plant?sslmode=verify-full&sslrootcert=/etc/ca.pem"
    )
    parsed = parse_postgres(url)
    assert parsed.redacted == (
        "postgresql://qa:***@db.plant.example:6543/plant?sslmode=verify-full&sslrootcert=/etc/ca.pem"
    )
    assert parsed.params["sslmode"] == "verify-full" and parsed.params["sslrootcert"] == "/etc/ca.pem"
    assert parsed.params["host"] == "db.plant.example" and parsed.params["port"] == "6543"
    assert parsed.conninfo == url  # handed to libpq as written
    assert parsed.scrub("login p@ss:w0rd refused, p%40ss:w0rd") == "login *** refused, ***"
    in_query = parse_postgres("postgresql:///plant?host=/run/pg&password=Hidden7&user=qa")
    assert "Hidden7" not in in_query.redacted and "password=***" in in_query.redacted
    assert redacted(url) == parsed.redacted and redacted("a/b.db") == "a/b.db"
    assert parse_postgres("postgresql://qa@h/plant").redacted == "postgresql://qa@h/plant"


def test_a_spool_is_per_server_not_per_login() -> None:
    a = parse_postgres("postgresql://qa:one@db:5432/plant")
    b = parse_postgres("postgresql://ops:two@db/plant?sslmode=require")
    c = parse_postgres("postgresql://qa:one@db:5432/other")
    assert a.spool_name == b.spool_name != c.spool_name
    assert "one" not in a.spool_name and a.spool_name.startswith("spool-plant-")
