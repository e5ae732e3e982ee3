"""Durable store of the GCS service (SQLite by default, PostgreSQL by URL), versioned with
Alembic migrations applied at open. See :class:`Store` and docs/CONTRACTS.md section 1."""

from gcs.errors import NotFoundError, SchemaVersionError, StoreError
from gcs.store.models import (
    ACTIVE_STATUSES,
    ASSIGNMENT_STATES,
    CAPTURE_STATES,
    MISSION_STATUSES,
)
from gcs.store.store import DB_FILE, Store

__all__ = [
    "ACTIVE_STATUSES",
    "ASSIGNMENT_STATES",
    "CAPTURE_STATES",
    "DB_FILE",
    "MISSION_STATUSES",
    "NotFoundError",
    "SchemaVersionError",
    "Store",
    "StoreError",
]
