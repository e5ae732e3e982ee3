"""Rows to plain JSON-able dicts and caller values to column values.

Datetimes leave the store as ISO-8601 UTC strings with millisecond precision and a ``Z``
(``2026-12-13T15:04:05.123Z``), which JavaScript's ``Date`` parses; they enter it as aware
datetimes or such strings.
"""

from __future__ import annotations

from collections.abc import Iterable
from datetime import UTC, datetime
from typing import Any

from gcs.store.models import Base


def iso(value: datetime | None) -> str | None:
    """``2026-12-13T15:04:05.123Z`` for an aware datetime (UTC), None for None."""
    if value is None:
        return None
    return value.astimezone(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


def parse_time(value: Any, field: str) -> datetime | None:
    """An aware UTC datetime from a datetime, an ISO-8601 string or None."""
    if value is None:
        return None
    if isinstance(value, str):
        try:
            value = datetime.fromisoformat(value)
        except ValueError:
            raise ValueError(f"{field}: not an ISO-8601 time: {value!r}") from None
    if not isinstance(value, datetime):
        raise ValueError(f"{field}: expected a datetime or ISO-8601 string, got {value!r}")
    if value.tzinfo is None:
        raise ValueError(f"{field}: time {value.isoformat()} has no timezone (give UTC)")
    return value.astimezone(UTC)


def to_dict(row: Base, exclude: Iterable[str] = ()) -> dict[str, Any]:
    """All columns of ``row``; datetimes as ISO strings."""
    skip = set(exclude)
    out: dict[str, Any] = {}
    for column in row.__table__.columns:
        if column.key in skip:
            continue
        value = getattr(row, column.key)
        out[column.key] = iso(value) if isinstance(value, datetime) else value
    return out


def check_fields(table: str, fields: dict[str, Any], allowed: Iterable[str]) -> None:
    """ValueError naming the first field of ``fields`` that ``table`` has no writable column
    for."""
    allowed = tuple(allowed)
    unknown = sorted(set(fields) - set(allowed))
    if unknown:
        raise ValueError(f"{table}: unknown field {unknown[0]!r} (writable: {', '.join(allowed)})")


def check_choice(field: str, value: Any, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ValueError(f"{field}: {value!r} is not one of {', '.join(choices)}")
