"""Small pieces the services share: the not-found error, UTC time stamps, JSON-able values."""

from __future__ import annotations

import math
from datetime import UTC, datetime
from typing import Any

from gcs.errors import NotFoundError as NotFound  # an id that names nothing (HTTP 404)

__all__ = ["NotFound", "finite", "iso", "jsonable"]


def iso(t: float) -> str:
    """UNIX seconds as ISO-8601 UTC with ``Z``."""
    return datetime.fromtimestamp(t, UTC).isoformat().replace("+00:00", "Z")


def jsonable(value: Any) -> Any:
    """``value`` with tuples as lists, keys as strings and unknown objects as their text."""
    if value is None or isinstance(value, str | int | float | bool):
        return value
    if hasattr(value, "item") and hasattr(value, "dtype"):  # a numpy scalar
        return value.item()
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple | set):
        return [jsonable(v) for v in value]
    return str(value)


def finite(value: Any) -> Any:
    """``value`` with NaN and infinities replaced by None (JSON has neither)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite(v) for v in value]
    return value
