"""The tables both engines hold, described once: each column with its type, whether
it may be empty and the schema version it came in. Each engine writes its own
SQL from this (`create_table`, `create_indexes`): the SQLite file its schema 1
and 2 tables and the schema 3 rebuild, PostgreSQL its schema 3 tables, so the
two cannot drift apart.

A migration that has shipped must keep producing the tables it always did: a
column is only ever added here, with the version that adds it, and the steps of
the older versions leave it out.
"""

from __future__ import annotations

from dataclasses import dataclass

#: The version these tables are at, in both engines (the SQLite file's numbering:
#: PostgreSQL starts at 3, the first version that has it).
SCHEMA_VERSION = 3

#: Each type in each engine. A flag is 0 or 1 (checked from schema 3 on); a key is a
#: run's UUID, unique in every table that has one.
_TYPES: dict[str, dict[str, str]] = {
    "sqlite": {
        "id": "INTEGER PRIMARY KEY AUTOINCREMENT",
        "text": "TEXT",
        "int": "INTEGER",
        "bigint": "INTEGER",
        "real": "REAL",
        "flag": "INTEGER",
        "blob": "BLOB",
        "key": "TEXT",
    },
    "postgresql": {
        "id": "BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY",
        "text": "TEXT",
        "int": "INTEGER",
        "bigint": "BIGINT",
        "real": "DOUBLE PRECISION",
        "flag": "SMALLINT",
        "blob": "BYTEA",
        "key": "TEXT",
    },
}

#: The version from which every flag column is checked to be 0 or 1.
_FLAG_CHECKED_SINCE = 3


@dataclass(frozen=True)
class Column:
    name: str
    type: str  # a key of _TYPES[engine]
    nullable: bool = False
    since: int = 1
    check: str | None = None  # a CHECK expression beyond the type's own

    def sql(self, engine: str, version: int) -> str:
        text = f"{self.name} {_TYPES[engine][self.type]}"
        if self.type == "id":
            return text
        if not self.nullable:
            text += " NOT NULL"
        if self.type == "key":
            text += " UNIQUE"
        if self.type == "flag" and version >= _FLAG_CHECKED_SINCE:
            text += f" CHECK ({self.name} IN (0, 1))"
        if self.check:
            text += f" CHECK ({self.check})"
        return text


@dataclass(frozen=True)
class Table:
    name: str
    since: int
    columns: tuple[Column, ...]
    #: (index name suffix, columns, the version that adds it)
    indexes: tuple[tuple[str, str, int], ...]

    def at(self, version: int) -> tuple[Column, ...]:
        """The columns the table has at schema `version`."""
        return tuple(c for c in self.columns if c.since <= version)

    def names(self, version: int) -> tuple[str, ...]:
        return tuple(c.name for c in self.at(version))


def _many(type_: str, *names: str, nullable: bool = False) -> tuple[Column, ...]:
    return tuple(Column(n, type_, nullable) for n in names)


#: Who ran it, where and when, under which key: every run's first columns.
_RUN = (Column("serial", "text"), Column("time_utc", "text"), Column("station", "text"))
#: The camera model a run produced (calibrate) or checked (verify).
_CAMERA = (
    *_many("int", "width", "height"),
    *_many("real", "fx", "fy", "cx", "cy", "skew"),
    Column("dist", "text"),
)
#: The verdict, the thresholds it was judged by and where the run came from.
_JUDGED = (
    Column("passed", "flag"),
    Column("failures", "text"),
    Column("firmware", "text", nullable=True),
    Column("thresholds", "text"),
    Column("source", "text", nullable=True),
)
#: What schema 3 adds to every run: its key, who ran it and the whole result.
_SINCE_3 = (
    Column("run_uuid", "key", since=3),
    Column("operator", "text", nullable=True, since=3),
    Column("result_json", "text", nullable=True, since=3),
)

CALIBRATIONS = Table(
    "calibrations",
    1,
    (
        Column("id", "id"),
        *_RUN,
        Column("model", "text"),
        *_CAMERA,
        Column("std", "text"),
        *_many("real", "rms_px", "rms_raw_px", "physical_error_mean_mm", nullable=True),
        Column("views", "int", nullable=True),
        *_JUDGED,
        *_SINCE_3,
    ),
    (("serial", "serial, time_utc", 1), ("station", "station, time_utc", 3)),
)

VERIFICATIONS = Table(
    "verifications",
    2,
    (
        Column("id", "id"),
        *_RUN,
        Column("target", "text"),
        Column("calib_sequence", "bigint"),
        Column("calib_crc", "text"),
        Column("model", "text", nullable=True),
        *_CAMERA,
        Column("views", "int"),
        *_many("real", "verify_rms_px", "verify_max_px", "verify_mean_mm", "verify_max_mm"),
        *_JUDGED,
        *_SINCE_3,
    ),
    (("serial", "serial, time_utc", 2), ("station", "station, time_utc", 3)),
)

FLASH_ACTIONS = ("calibrate", "restore")

FLASHES = Table(
    "flashes",
    3,
    (
        Column("id", "id"),
        Column("run_uuid", "key"),
        *_RUN,
        Column("operator", "text", nullable=True),
        Column("action", "text", check="action IN ({})".format(", ".join(f"'{a}'" for a in FLASH_ACTIONS))),
        *_many("text", "calibration_uuid", "restored_from", nullable=True),
        Column("sequence", "bigint"),
        Column("crc", "text"),
        Column("record", "blob"),
        *_many("text", "firmware", "source", nullable=True),
    ),
    (("serial", "serial, time_utc", 3), ("calibration", "calibration_uuid", 3)),
)

STATION_SETTINGS = Table(
    "station_settings",
    3,
    (
        Column("id", "id"),
        Column("run_uuid", "key"),
        *_many("text", "station", "thresholds", "time_utc"),
        Column("operator", "text", nullable=True),
    ),
    (("station", "station, time_utc", 3),),
)

#: The tables a run is logged in, by the kind of row (names in SQL come from here only).
BY_KIND = {
    "calibrate": CALIBRATIONS,
    "verify": VERIFICATIONS,
    "flash": FLASHES,
    "thresholds": STATION_SETTINGS,
}


def create_table(table: Table, engine: str, version: int, *, name: str | None = None) -> str:
    """The CREATE TABLE of `table` as it is at schema `version` (under another name
    while a table is rebuilt). The SQLite steps of schemas 1 and 2 said IF NOT EXISTS,
    and say it still."""
    guard = " IF NOT EXISTS" if version < 3 else ""
    body = ",\n".join(f"    {c.sql(engine, version)}" for c in table.at(version))
    return f"CREATE TABLE{guard} {name or table.name} (\n{body}\n)"


def create_indexes(table: Table, version: int) -> list[str]:
    """The indexes `table` has at schema `version`."""
    guard = " IF NOT EXISTS" if version < 3 else ""
    return [
        f"CREATE INDEX{guard} {table.name}_{suffix} ON {table.name} ({columns})"
        for suffix, columns, since in table.indexes
        if since <= version
    ]
