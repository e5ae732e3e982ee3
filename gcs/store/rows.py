"""Rows to plain JSON-able dicts and caller values to column values.

Datetimes leave the store as ISO-8601 UTC strings with millisecond precision and a ``Z``
(``2026-12-13T15:04:05.123Z``), which JavaScript's ``Date`` parses; they enter it as aware
datetimes or such strings.
"""

from __future__ import annotations

import json
import math
import numbers
from collections.abc import Iterable
from datetime import UTC, datetime
from typing import Any

from sqlalchemy import JSON, Column, Float, Integer, String

from gcs.store.models import Base, UTCDateTime


def one_line(error: object) -> str:
    """A driver's message on one line (PostgreSQL adds DETAIL/HINT lines)."""
    return " ".join(str(error).split())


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


def clean_fields(
    model: type[Base], where: str, fields: dict[str, Any], allowed: Iterable[str] | None = None
) -> dict[str, Any]:
    """``fields`` checked against the writable columns ``allowed`` (default: all) of ``model``
    and coerced to their column types; ValueError naming the field otherwise."""
    columns = model.__table__.columns
    check_fields(where, fields, columns.keys() if allowed is None else allowed)

    def label(key: str) -> str:
        return key if where == model.__tablename__ else f"{where}.{key}"

    return {key: coerce(columns[key], value, label(key)) for key, value in fields.items()}


def coerce(column: Column[Any], value: Any, field: str) -> Any:
    """``value`` for ``column``: ints and floats from any integral/real number (numpy too),
    strings within the column's length, aware datetimes; None only where nullable."""
    if value is None:
        if not column.nullable:
            raise ValueError(f"{field}: must not be null")
        return None
    kind = column.type
    if isinstance(kind, JSON):
        return value
    if isinstance(kind, Integer):  # BigInteger too
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise ValueError(f"{field}: expected an integer, got {value!r}")
        return int(value)
    if isinstance(kind, Float):
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ValueError(f"{field}: expected a number, got {value!r}")
        return float(value)
    if isinstance(kind, String):  # Text too
        if not isinstance(value, str):
            raise ValueError(f"{field}: expected a string, got {value!r}")
        if kind.length is not None and len(value) > kind.length:
            raise ValueError(f"{field}: longer than {kind.length} characters")
        return value
    if isinstance(kind, UTCDateTime):
        return parse_time(value, field)
    return value


def check_choice(field: str, value: Any, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ValueError(f"{field}: {value!r} is not one of {', '.join(choices)}")


class NotJSONError(ValueError):
    """A value of a JSON column cannot be written as JSON."""


def _json_default(value: Any) -> Any:
    """numpy scalars and arrays, datetimes, sets and tuples-in-disguise to JSON values."""
    if hasattr(value, "tolist") and callable(value.tolist):  # numpy array or scalar
        return value.tolist()
    if isinstance(value, datetime):
        return iso(parse_time(value, "value"))
    if isinstance(value, set | frozenset):
        return sorted(value)
    raise NotJSONError(f"{type(value).__name__} is not JSON serialisable: {value!r:.80}")


def _finite(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    if hasattr(value, "tolist") and callable(value.tolist):
        return _finite(value.tolist())
    return value


def dumps_json(value: Any) -> str:
    """The JSON text the store keeps for a JSON column.

    numpy values become lists and numbers, datetimes ISO strings; non-finite floats (NaN,
    ±inf) become null, as JSON has no such numbers (PostgreSQL refuses them, browsers cannot
    parse them). Anything else that is not JSON raises :class:`NotJSONError` (a ValueError).
    """
    try:
        return json.dumps(value, allow_nan=False, default=_json_default)
    except ValueError:  # a non-finite float somewhere
        return json.dumps(_finite(value), allow_nan=False, default=_json_default)
