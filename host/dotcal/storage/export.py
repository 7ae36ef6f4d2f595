"""History for the plant's systems: the records of a log as CSV or JSON, with
filters (camera serial, station, kind, date range, verdict; see Store.records).
What `dotcal history --format csv|json` writes."""

from __future__ import annotations

import csv
import io
import json
from typing import Any

from dotcal.storage.common import RECORD_FIELDS, StorageError
from dotcal.storage.store import Store

FORMATS = ("csv", "json")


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


def _check(fmt: str) -> None:
    if fmt not in FORMATS:
        raise StorageError(f"unknown export format {fmt!r}; choose from {', '.join(FORMATS)}")


def export_records(records: list[dict[str, Any]], fmt: str) -> str:
    """Records (as Store.records gives them) as CSV or JSON text (a list of records)."""
    _check(fmt)
    if fmt == "csv":
        return records_csv(records)
    return json.dumps(records, indent=1) + "\n"


def export_history(store: Store, fmt: str, **filters: Any) -> str:
    """store.records(**filters) as CSV or JSON text."""
    _check(fmt)  # before the query
    return export_records(store.records(**filters), fmt)
