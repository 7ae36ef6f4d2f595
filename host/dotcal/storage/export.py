"""History for the plant's systems: the records of a log as CSV or JSON, with
filters (camera serial, station, kind, date range, verdict). What
`dotcal history --serial S --format csv|json` writes."""

from __future__ import annotations

import csv
import io
import json
from typing import Any

from dotcal.storage.base import SQLStore
from dotcal.storage.common import RECORD_FIELDS, StorageError, time_bound

FORMATS = ("csv", "json")


def history(
    store: SQLStore,
    *,
    serial: str | None = None,
    station: str | None = None,
    kind: str | None = None,
    since: str | None = None,
    until: str | None = None,
    verdict: str | None = None,
) -> list[dict[str, Any]]:
    """The records that pass every filter given, oldest first. since/until: a date
    (its whole day) or an ISO time with a zone, both ends included; verdict: PASS or
    FAIL (either case)."""
    return store.records(
        serial,
        station,
        kind,
        since=None if since is None else time_bound(since, end=False),
        until=None if until is None else time_bound(until, end=True),
        verdict=None if verdict is None else verdict.upper(),
    )


def records_csv(records: list[dict[str, Any]]) -> str:
    """One row per record, RECORD_FIELDS as the header; list and dict fields as JSON in their cell."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=RECORD_FIELDS, lineterminator="\n")
    writer.writeheader()
    for rec in records:
        writer.writerow(
            {
                k: json.dumps(v) if isinstance(v, list | dict) else ("" if v is None else v)
                for k, v in rec.items()
            }
        )
    return buf.getvalue()


def export_history(store: SQLStore, fmt: str, **filters: Any) -> str:
    """history(store, **filters) as CSV or JSON text (a list of records)."""
    if fmt not in FORMATS:
        raise StorageError(f"unknown export format {fmt!r}; choose from {', '.join(FORMATS)}")
    records = history(store, **filters)
    if fmt == "csv":
        return records_csv(records)
    return json.dumps(records, indent=1) + "\n"
