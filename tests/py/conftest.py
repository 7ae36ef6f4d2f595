"""Shared pytest set-up."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest_plugins = ["pg_server"]  # the throw-away PostgreSQL server of the storage tests


@pytest.fixture(autouse=True)
def _private_station_db(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every calibration is logged in the station database: keep the tests'
    records out of the user's own (~/.local/share/dotcal)."""
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg-data"))
