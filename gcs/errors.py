"""One hierarchy for every error the GCS reports to a user.

::

    GCSError
    ├── PlanningError        bad scenario or option: names the region/field and the fix (HTTP 422)
    │   └── ScenarioFileError    the scenario file cannot be read or parsed
    ├── ConfigError          a bad setting (CLI option or GCS_* variable): names it (exit 2)
    ├── ConflictError        the request clashes with the current state (HTTP 409)
    ├── LinkError            a link cannot be opened, or is down
    │   └── VehicleTimeout   a vehicle did not answer in time (HTTP 504)
    ├── ProtocolError        the vehicle refused: a NAK, with its MAV_MISSION_RESULT or
    │                        MAV_RESULT name
    └── StoreError           the database cannot be opened or used (gcs.store)
        ├── SchemaVersionError   the database was written by a newer GCS (unknown revision)
        └── NotFoundError        no such row (a mission id...) (HTTP 404)

The CLI prints ``str(error)`` on one line and exits with 2 for PlanningError and ConfigError, 1
otherwise; the API maps the classes to the HTTP codes above with the same text.
"""

from __future__ import annotations


class GCSError(Exception):
    """Base of every error the GCS reports to a user."""

    http_status = 500
    exit_code = 1


class PlanningError(GCSError, ValueError):
    """Invalid planning input. ``field`` names the offending input (e.g. ``regions[2].polygon``)."""

    http_status = 422
    exit_code = 2

    def __init__(self, message: str, field: str | None = None):
        super().__init__(message)
        self.field = field

    def __str__(self) -> str:
        msg = super().__str__()
        return f"{self.field}: {msg}" if self.field else msg


class ScenarioFileError(PlanningError):
    """A scenario file is missing, unreadable or not valid JSON/GeoJSON/KML."""


class ConfigError(GCSError, ValueError):
    """A setting is invalid; the message names it (``port``/``GCS_PORT``) and the accepted range."""

    exit_code = 2


class ConflictError(GCSError):
    http_status = 409


class LinkError(GCSError):
    http_status = 503


class VehicleTimeout(LinkError):
    http_status = 504


class ProtocolError(GCSError):
    """The peer answered with an error code; ``result`` is its enum name (MAV_MISSION_DENIED)."""

    http_status = 502

    def __init__(self, message: str, result: str | None = None):
        super().__init__(message)
        self.result = result


class StoreError(GCSError):
    """The store (database) cannot be opened, migrated or written."""


class SchemaVersionError(StoreError):
    """The database's schema revision is unknown to this code (written by a newer GCS)."""


class NotFoundError(StoreError, LookupError):
    """The row a store call refers to does not exist (a mission id...)."""

    http_status = 404
