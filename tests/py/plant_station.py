"""A line station for the plant-database tests: the real `dotcal` command line in
a process of its own (so "once per run" means once per process, as on a
station), with a data folder of its own (its own default log and spool), its
station id and its operator.

A station either names its log and operator on every command (`--db`,
`--operator`) or through the environment (DOTCAL_DB, DOTCAL_OPERATOR), so the
tests cover both. Every output of every run is kept, for the tests that look
for a secret in it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

from emu_util import EVENT_TIMEOUT_S

#: A run of the CLI must end long before this; it only bounds a hang.
RUN_TIMEOUT_S = 10 * EVENT_TIMEOUT_S


class Station:
    def __init__(
        self,
        root: Path,
        name: str,
        operator: str,
        db: str,
        *,
        by_environment: bool = False,
        env: dict[str, str] | None = None,
    ) -> None:
        self.root = root
        self.name = name
        self.operator = operator
        self.db = db
        self.by_environment = by_environment
        self.data = root / "xdg-data"
        root.mkdir(parents=True, exist_ok=True)
        self.env = {k: v for k, v in os.environ.items() if not k.startswith(("PG", "DOTCAL_"))}
        self.env["XDG_DATA_HOME"] = str(self.data)
        if by_environment:
            self.env.update(DOTCAL_DB=db, DOTCAL_OPERATOR=operator)
        self.env.update(env or {})
        self.outputs: list[str] = []  # stdout and stderr of every run

    def run(self, *args: str, ok: bool = True, db: str | None = None) -> subprocess.CompletedProcess[str]:
        """`dotcal ARGS` at this station (with its --db, unless given by the environment;
        `db` overrides). With ok, the run must exit 0."""
        extra: list[str] = []
        if db is not None:
            extra = ["--db", db]
        elif not self.by_environment:
            extra = ["--db", self.db]
        if args[0] in ("calibrate", "verify", "restore", "station") and not self.by_environment:
            extra += ["--operator", self.operator]
        if args[0] in ("calibrate", "verify", "restore"):
            extra += ["--station", self.name]
        res = subprocess.run(
            [sys.executable, "-c", "from dotcal.cli import main; main()", *args, *extra],
            capture_output=True,
            text=True,
            env=self.env,
            cwd=self.root,
            timeout=RUN_TIMEOUT_S,
            check=False,
        )
        self.outputs += [res.stdout, res.stderr]
        if ok:
            assert res.returncode == 0, f"dotcal {' '.join(args)} failed ({res.returncode}): {res.stderr}"
        return res

    def json(self, *args: str, db: str | None = None) -> Any:
        return json.loads(self.run(*args, db=db).stdout)

    def history(self, *args: str, db: str | None = None) -> list[dict[str, Any]]:
        return list(self.json("history", "--format", "json", *args, db=db))


def notices(stderr: str) -> list[str]:
    """The lines of a run's stderr that say the plant database is unreachable."""
    return [line for line in stderr.splitlines() if "spool" in line]


def files_holding(root: Path, secret: str) -> list[Path]:
    """Every file under root whose bytes hold `secret`."""
    needle = secret.encode()
    return [p for p in root.rglob("*") if p.is_file() and needle in p.read_bytes()]
