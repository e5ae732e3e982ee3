"""The durable store of the GCS service: missions, plans, assignments, vehicles, events,
captures and findings (docs/CONTRACTS.md section 1).

Every public method is one short transaction and returns plain JSON-able dicts (datetimes as
ISO-8601 UTC strings ending in ``Z``). A Store is thread-safe: each call takes its own session
from the Store's sessionmaker (SQLite connections are shared across threads by the pool).

Errors: bad arguments (an unknown field, a status not in the contract) raise ``ValueError``; a
missing mission for a write raises :class:`gcs.errors.NotFoundError`; a database failure raises
:class:`gcs.errors.StoreError` with the driver's message.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from sqlalchemy import delete, func, select
from sqlalchemy.exc import IntegrityError, SQLAlchemyError, StatementError
from sqlalchemy.orm import Session, sessionmaker

from gcs.errors import GCSError, NotFoundError, StoreError
from gcs.store import engine as engine_mod
from gcs.store.models import (
    ACTIVE_STATUSES,
    ASSIGNMENT_STATES,
    CAPTURE_STATES,
    MISSION_STATUSES,
    WRITABLE,
    Assignment,
    Capture,
    Event,
    Finding,
    Mission,
    Plan,
    Vehicle,
    utcnow,
)
from gcs.store.rows import check_choice, check_fields, parse_time, to_dict

T = TypeVar("T")
DB_FILE = "gcs.sqlite"


def default_progress() -> dict[str, Any]:
    """Progress of an assignment before its vehicle reports: nothing flown."""
    return {"fraction": 0.0, "distance_m": 0.0, "cross_track_m": None, "status": None}


class Store:
    """The store on the database at ``url`` (any SQLAlchemy URL; migrated to head at open)."""

    def __init__(self, url: str, *, busy_timeout_ms: int = engine_mod.DEFAULT_BUSY_TIMEOUT_MS):
        self.engine = engine_mod.make_engine(url, busy_timeout_ms)
        try:
            self._revision = engine_mod.migrate(self.engine)
        except BaseException:
            self.engine.dispose()
            raise
        self._sessions = sessionmaker(self.engine, expire_on_commit=False)

    @classmethod
    def open(cls, data_dir: str | Path, **kwargs: Any) -> Store:
        """The SQLite store ``data_dir/gcs.sqlite``; creates ``data_dir`` when missing."""
        path = Path(data_dir).expanduser().resolve()
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise StoreError(f"cannot create data directory {path}: {exc.strerror}") from None
        return cls(f"sqlite:///{path / DB_FILE}", **kwargs)

    @property
    def url(self) -> str:
        return self.engine.url.render_as_string(hide_password=True)

    def close(self) -> None:
        """Close the pooled connections (the Store must not be used afterwards)."""
        self.engine.dispose()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    # -- transactions ----------------------------------------------------------------------

    def _run(self, fn: Callable[[Session], T], write: bool = False, retry: bool = False) -> T:
        """``fn(session)`` in one transaction (``BEGIN IMMEDIATE`` on SQLite when ``write``).

        ``retry``: run once more after a unique-key clash (two upserts of the same key at once
        on PostgreSQL; SQLite writers are serialised and never clash).
        """
        for attempt in (0, 1):
            try:
                with self._sessions.begin() as session:
                    if write:
                        session.connection(execution_options={"sqlite_immediate": True})
                    return fn(session)
            except (GCSError, ValueError):
                raise
            except IntegrityError as exc:
                if retry and attempt == 0:
                    continue
                raise StoreError(f"database constraint failed: {exc.orig}") from None
            except StatementError as exc:
                if isinstance(exc.orig, TypeError | ValueError):
                    msg = f"value cannot be stored (not JSON-able?): {exc.orig}"
                    raise ValueError(msg) from None
                raise StoreError(f"database error: {exc.orig}") from None
            except SQLAlchemyError as exc:
                raise StoreError(f"database error: {getattr(exc, 'orig', None) or exc}") from None
        raise AssertionError("unreachable")

    @staticmethod
    def _mission(session: Session, mission_id: int) -> Mission:
        mission = session.get(Mission, mission_id)
        if mission is None:
            raise NotFoundError(f"mission {mission_id} not found")
        return mission

    # -- missions --------------------------------------------------------------------------

    def create_mission(
        self, name: str, scenario: Any = None, options: Any = None, status: str = "planning"
    ) -> dict[str, Any]:
        """A new mission (status ``planning`` unless given); its id, times and fields."""
        check_choice("status", status, MISSION_STATUSES)

        def tx(s: Session) -> dict[str, Any]:
            now = utcnow()
            mission = Mission(
                name=name,
                status=status,
                scenario=scenario,
                options=options,
                created_at=now,
                updated_at=now,
            )
            s.add(mission)
            s.flush()
            return to_dict(mission)

        return self._run(tx, write=True)

    def get_mission(self, mission_id: int) -> dict[str, Any] | None:
        def tx(s: Session) -> dict[str, Any] | None:
            mission = s.get(Mission, mission_id)
            return None if mission is None else to_dict(mission)

        return self._run(tx)

    def list_missions(self, brief: bool = False) -> list[dict[str, Any]]:
        """All missions, oldest first; ``brief`` leaves out ``scenario`` (it can be large)."""
        exclude = ("scenario",) if brief else ()

        def tx(s: Session) -> list[dict[str, Any]]:
            rows = s.scalars(select(Mission).order_by(Mission.id))
            return [to_dict(m, exclude) for m in rows]

        return self._run(tx)

    def update_mission(self, mission_id: int, **fields: Any) -> dict[str, Any]:
        """Set ``fields`` (name, status, scenario, options, error, started_at, ended_at; times
        as aware datetimes or ISO strings) and bump ``updated_at``; the updated mission."""
        check_fields("missions", fields, WRITABLE["missions"])
        if "status" in fields:
            check_choice("status", fields["status"], MISSION_STATUSES)
        for key in ("started_at", "ended_at"):
            if key in fields:
                fields[key] = parse_time(fields[key], key)

        def tx(s: Session) -> dict[str, Any]:
            mission = self._mission(s, mission_id)
            for key, value in fields.items():
                setattr(mission, key, value)
            mission.updated_at = utcnow()
            s.flush()
            return to_dict(mission)

        return self._run(tx, write=True)

    def delete_mission(self, mission_id: int) -> bool:
        """Delete a mission with its plan, assignments, captures and findings (its events stay,
        with their ``mission_id``); False when there was no such mission."""

        def tx(s: Session) -> bool:
            result = s.execute(delete(Mission).where(Mission.id == mission_id))
            return bool(result.rowcount)

        return self._run(tx, write=True)

    # -- plans -----------------------------------------------------------------------------

    def save_plan(self, mission_id: int, plan: Any, geojson: Any) -> dict[str, Any]:
        """Store (or replace) the plan of a mission."""

        def tx(s: Session) -> dict[str, Any]:
            self._mission(s, mission_id)
            row = s.get(Plan, mission_id)
            if row is None:
                row = Plan(mission_id=mission_id)
                s.add(row)
            row.plan, row.geojson, row.created_at = plan, geojson, utcnow()
            s.flush()
            return to_dict(row)

        return self._run(tx, write=True)

    def get_plan(self, mission_id: int) -> dict[str, Any] | None:
        def tx(s: Session) -> dict[str, Any] | None:
            row = s.get(Plan, mission_id)
            return None if row is None else to_dict(row)

        return self._run(tx)

    # -- assignments -----------------------------------------------------------------------

    def set_assignment(self, mission_id: int, uav: str, **fields: Any) -> dict[str, Any]:
        """Create or update the assignment of ``uav`` in a mission. New ones start ``queued``
        with sent = total = 0 and :func:`default_progress`; ``fields`` are system, flavour,
        state, sent, total, error, progress."""
        check_fields("assignments", fields, WRITABLE["assignments"])
        if "state" in fields:
            check_choice("state", fields["state"], ASSIGNMENT_STATES)

        def tx(s: Session) -> dict[str, Any]:
            self._mission(s, mission_id)
            row = s.scalars(
                select(Assignment).where(Assignment.mission_id == mission_id, Assignment.uav == uav)
            ).one_or_none()
            if row is None:
                row = Assignment(
                    mission_id=mission_id,
                    uav=uav,
                    state="queued",
                    sent=0,
                    total=0,
                    progress=default_progress(),
                )
                s.add(row)
            for key, value in fields.items():
                setattr(row, key, value)
            row.updated_at = utcnow()
            s.flush()
            return to_dict(row)

        return self._run(tx, write=True, retry=True)

    def list_assignments(self, mission_id: int) -> list[dict[str, Any]]:
        """The assignments of a mission in the order they were created."""

        def tx(s: Session) -> list[dict[str, Any]]:
            query = select(Assignment).where(Assignment.mission_id == mission_id)
            rows = s.scalars(query.order_by(Assignment.id))
            return [to_dict(a) for a in rows]

        return self._run(tx)

    def active_assignment(self, system: int) -> dict[str, Any] | None:
        """The assignment of vehicle ``system`` in a mission that is uploading, uploaded,
        flying or paused (the most recently updated such mission), with ``mission_status``."""

        def tx(s: Session) -> dict[str, Any] | None:
            found = s.execute(
                select(Assignment, Mission.status)
                .join(Mission, Mission.id == Assignment.mission_id)
                .where(Assignment.system == system, Mission.status.in_(ACTIVE_STATUSES))
                .order_by(Mission.updated_at.desc(), Mission.id.desc())
                .limit(1)
            ).first()
            if found is None:
                return None
            return to_dict(found[0]) | {"mission_status": found[1]}

        return self._run(tx)

    # -- vehicles --------------------------------------------------------------------------

    def touch_vehicle(
        self, system: int, flavour: str | None = None, state: Any = None
    ) -> dict[str, Any]:
        """Record that vehicle ``system`` was seen now; ``flavour`` and ``state`` (JSON) replace
        the stored ones unless None."""

        def tx(s: Session) -> dict[str, Any]:
            now = utcnow()
            row = s.get(Vehicle, system)
            if row is None:
                row = Vehicle(system=system, first_seen=now)
                s.add(row)
            row.last_seen = now
            if flavour is not None:
                row.flavour = flavour
            if state is not None:
                row.last_state = state
            s.flush()
            return to_dict(row)

        return self._run(tx, write=True, retry=True)

    def get_vehicle(self, system: int) -> dict[str, Any] | None:
        def tx(s: Session) -> dict[str, Any] | None:
            row = s.get(Vehicle, system)
            return None if row is None else to_dict(row)

        return self._run(tx)

    def list_vehicles(self) -> list[dict[str, Any]]:
        """Every vehicle ever seen, by system id."""

        def tx(s: Session) -> list[dict[str, Any]]:
            return [to_dict(v) for v in s.scalars(select(Vehicle).order_by(Vehicle.system))]

        return self._run(tx)

    # -- events ----------------------------------------------------------------------------

    def add_event(
        self,
        kind: str,
        system: int | None = None,
        mission_id: int | None = None,
        detail: Any = None,
    ) -> dict[str, Any]:
        """Append an event; ``mission_id`` is not checked (events may name deleted missions)."""

        def tx(s: Session) -> dict[str, Any]:
            row = Event(time=utcnow(), kind=kind, system=system, mission_id=mission_id)
            row.detail = detail
            s.add(row)
            s.flush()
            return to_dict(row)

        return self._run(tx, write=True)

    def list_events(
        self,
        since: int = 0,
        limit: int = 500,
        mission_id: int | None = None,
        kind: str | None = None,
    ) -> list[dict[str, Any]]:
        """Events with id > ``since``, oldest first, at most ``limit``; optionally of one
        mission and/or one kind."""
        if limit < 0:
            raise ValueError(f"limit: must be >= 0, got {limit}")

        def tx(s: Session) -> list[dict[str, Any]]:
            query = select(Event).where(Event.id > since)
            if mission_id is not None:
                query = query.where(Event.mission_id == mission_id)
            if kind is not None:
                query = query.where(Event.kind == kind)
            rows = s.scalars(query.order_by(Event.id).limit(limit))
            return [to_dict(e) for e in rows]

        return self._run(tx)

    def last_event_id(self) -> int:
        """The id of the newest event (0 when there is none): ``since`` for "from now on"."""
        return self._run(lambda s: s.scalar(select(func.max(Event.id))) or 0)

    # -- captures --------------------------------------------------------------------------

    def upsert_capture(
        self, mission_id: int, system: int, image_index: int, **fields: Any
    ) -> dict[str, Any]:
        """Create or update the capture (system, mission, image_index); new ones start
        ``reported``. ``fields``: uav, time_boot_ms, time_utc (µs), lat, lon (deg), alt (m AMSL),
        relative_alt (m), q, file_url, file_path, region, mission_item, state, error,
        footprint, analysis."""
        check_fields("captures", fields, WRITABLE["captures"])
        if "state" in fields:
            check_choice("state", fields["state"], CAPTURE_STATES)

        def tx(s: Session) -> dict[str, Any]:
            self._mission(s, mission_id)
            row = s.scalars(
                select(Capture).where(
                    Capture.system == system,
                    Capture.mission_id == mission_id,
                    Capture.image_index == image_index,
                )
            ).one_or_none()
            if row is None:
                row = Capture(
                    mission_id=mission_id, system=system, image_index=image_index, state="reported"
                )
                s.add(row)
            for key, value in fields.items():
                setattr(row, key, value)
            row.updated_at = utcnow()
            s.flush()
            return to_dict(row)

        return self._run(tx, write=True, retry=True)

    def get_capture(self, capture_id: int) -> dict[str, Any] | None:
        def tx(s: Session) -> dict[str, Any] | None:
            row = s.get(Capture, capture_id)
            return None if row is None else to_dict(row)

        return self._run(tx)

    def list_captures(self, mission_id: int, system: int | None = None) -> list[dict[str, Any]]:
        """The captures of a mission (optionally of one vehicle) by system, then image index."""

        def tx(s: Session) -> list[dict[str, Any]]:
            query = select(Capture).where(Capture.mission_id == mission_id)
            if system is not None:
                query = query.where(Capture.system == system)
            rows = s.scalars(query.order_by(Capture.system, Capture.image_index))
            return [to_dict(c) for c in rows]

        return self._run(tx)

    # -- findings --------------------------------------------------------------------------

    def replace_findings(
        self, mission_id: int, findings: list[dict[str, Any]]
    ) -> list[dict[str, Any]]:
        """Replace all findings of a mission; each finding a dict of kind (required), lat, lon,
        delta_t_k, area_m2, region, captures (ids), detail. The stored findings with ids."""
        for i, finding in enumerate(findings):
            check_fields(f"findings[{i}]", finding, WRITABLE["findings"])
            if not finding.get("kind"):
                raise ValueError(f"findings[{i}]: 'kind' is required")

        def tx(s: Session) -> list[dict[str, Any]]:
            self._mission(s, mission_id)
            s.execute(delete(Finding).where(Finding.mission_id == mission_id))
            rows = [Finding(mission_id=mission_id, **f) for f in findings]
            s.add_all(rows)
            s.flush()
            return [to_dict(f) for f in rows]

        return self._run(tx, write=True)

    def list_findings(self, mission_id: int) -> list[dict[str, Any]]:
        def tx(s: Session) -> list[dict[str, Any]]:
            rows = s.scalars(
                select(Finding).where(Finding.mission_id == mission_id).order_by(Finding.id)
            )
            return [to_dict(f) for f in rows]

        return self._run(tx)

    # -- schema ----------------------------------------------------------------------------

    def schema_version(self) -> str:
        """The database's Alembic revision (the head of this code after open: ``"0002"``)."""
        return self._run(
            lambda s: engine_mod.current_revision(s.connection()) or "",
        )
