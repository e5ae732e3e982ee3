"""Missions as records: create (validated, planned in a worker thread), list, detail,
delete, export, and the notifications of their changes. The fleet side of the life cycle is
:class:`gcs.service.missions.MissionService`, which holds one of these: it reads and changes
missions only through it.

A change is committed to the store before the call returns (so before the API answers),
logged as an event and pushed to WebSocket clients as ``{"type": "mission", "mission": {id,
status, error, progress, assignments}}`` (progress changes at most every NOTIFY_S seconds)."""

from __future__ import annotations

import asyncio
import contextlib
import io
import time
import zipfile
from typing import Any

from gcs.errors import ConflictError
from gcs.mission import export
from gcs.mission.request import load_request, stored_options, summary
from gcs.mission.scenario_io import plant_name
from gcs.planning.planner import plan as make_plan
from gcs.planning.settings import FlightSettings
from gcs.planning.types import Plan, Scenario
from gcs.service.common import NotFound, jsonable
from gcs.service.events import EventService
from gcs.service.fleet import FleetService
from gcs.service.flights import MissionRun, new_progress
from gcs.service.hooks import MissionHooks
from gcs.service.hub import Hub

GEOJSON = "application/geo+json"
KML = "application/vnd.google-earth.kml+xml"
NOTIFY_S = 0.5  # mission messages for progress, at most


class MissionRecords:
    """The missions as records: what the API reads and creates, and every status change
    (committed, logged as an event, pushed to clients, told to the hooks). ``runs`` are the
    missions being uploaded or flown, kept by :class:`~gcs.service.missions.MissionService`;
    their assignments are shown live."""

    def __init__(
        self,
        store: Any,
        fleet: FleetService,
        events: EventService,
        hub: Hub,
        hooks: MissionHooks | None = None,
    ):
        self.store, self.fleet, self.events, self.hub = store, fleet, events, hub
        self.hooks = hooks or MissionHooks()
        self.network, self.monitor = fleet.network, fleet.monitor
        self.runs: dict[int, MissionRun] = {}  # missions being uploaded or flown
        self._notified: dict[int, float] = {}
        self._pending: set[int] = set()
        self._summaries: dict[int, dict[str, Any] | None] = {}  # plans do not change
        self._owners: dict[int, tuple[int, str] | None] = {}  # until the next status change
        # (status, error) of each mission as set_status committed it: the brief pushed with
        # every progress message reads no row (set_status is the only writer of a status)
        self._statuses: dict[int, tuple[str, str | None]] = {}
        fleet.mission_of = self.mission_of

    # -- reading ----------------------------------------------------------------------------
    def row(self, mission_id: int) -> dict[str, Any]:
        """The mission's stored row (NotFound, HTTP 404, for an unknown id)."""
        m = self.store.get_mission(mission_id)
        if m is None:
            raise NotFound(f"no mission {mission_id}")
        return m

    def assignments(self, mission_id: int) -> list[dict[str, Any]]:
        """The mission's per-UAV assignments: live from its run while one uploads or flies
        it, else as stored."""
        run = self.runs.get(mission_id)
        rows = list(run.assignments.values()) if run else self.store.list_assignments(mission_id)
        keys = ("uav", "system", "flavour", "state", "sent", "total", "error", "progress")
        out = []
        for a in rows:
            p = a.get("progress") or new_progress()
            p = {k: v for k, v in p.items() if k != "queue"}  # the run's memory (restarts)
            # sortie k of n (issue 11): kept in the progress; one sortie without limits
            sortie = {"sortie": p.get("sortie", 1), "sorties": p.get("sorties", 1)}
            out.append({k: a.get(k) for k in keys} | {"progress": p} | sortie)
        return out

    @staticmethod
    def _progress(status: str, assignments: list[dict[str, Any]]) -> float:
        if status == "completed":
            return 1.0
        values = [a["progress"].get("fraction", 0.0) for a in assignments]
        return round(sum(values) / len(values), 4) if values else 0.0

    def get(self, mission_id: int) -> dict[str, Any]:
        """The mission's detail: its row, plan, GeoJSON, assignments and progress."""
        m = self.row(mission_id)
        plan = self.store.get_plan(mission_id) or {}
        assignments = self.assignments(mission_id)
        keys = (
            "id",
            "name",
            "status",
            "error",
            "created_at",
            "updated_at",
            "started_at",
            "ended_at",
            "options",
            "scenario",
        )
        return {k: m.get(k) for k in keys} | {
            "plan": plan.get("plan"),
            "geojson": plan.get("geojson"),
            "assignments": assignments,
            "progress": self._progress(m["status"], assignments),
        }

    def list(self) -> list[dict[str, Any]]:
        """Every mission, briefly: id, name, status, times, progress and plan summary."""
        out = []
        for m in self.store.list_missions(brief=True):
            if m["id"] not in self._summaries:
                plan = self.store.get_plan(m["id"]) or {}
                self._summaries[m["id"]] = summary(plan.get("plan"))
            assignments = self.assignments(m["id"])
            out.append(
                {k: m.get(k) for k in ("id", "name", "status", "created_at", "updated_at")}
                | {
                    "progress": self._progress(m["status"], assignments),
                    "summary": self._summaries[m["id"]],
                }
            )
        return out

    def uploads(self, mission_id: int) -> list[dict[str, Any]]:
        """Per UAV: the vehicle, upload state and items sent of total."""
        self.row(mission_id)
        keys = ("uav", "system", "state", "sent", "total", "error")
        return [{k: a[k] for k in keys} for a in self.assignments(mission_id)]

    def brief(self, mission_id: int) -> dict[str, Any]:
        """The WebSocket form: id, status, progress, assignments."""
        if mission_id not in self._statuses:
            m = self.store.mission_status(mission_id)  # not the whole row: it holds the scenario
            if m is None:
                raise NotFound(f"no mission {mission_id}")
            self._statuses[mission_id] = (m["status"], m.get("error"))
        status, error = self._statuses[mission_id]
        assignments = self.assignments(mission_id)
        return {
            "id": mission_id,
            "status": status,
            "error": error,
            "progress": self._progress(status, assignments),
            "assignments": assignments,
        }

    def mission_of(self, system: int) -> tuple[int, str] | None:
        """(mission id, uav) of the active mission that ``system`` flies, if any."""
        for mid, run in self.runs.items():
            for uav, a in run.assignments.items():
                if a.get("system") == system:
                    return mid, uav
        if system not in self._owners:  # asked per vehicle per telemetry batch: cached
            a = self.store.active_assignment(system)
            self._owners[system] = (a["mission_id"], a["uav"]) if a else None
        return self._owners[system]

    # -- notifications ------------------------------------------------------------------------
    def notify(self, mission_id: int, force: bool = True) -> None:
        """Push the mission's brief now (``force``), or at most every NOTIFY_S seconds."""
        now = time.monotonic()
        if not force and now - self._notified.get(mission_id, 0.0) < NOTIFY_S:
            if mission_id not in self._pending:  # the latest figures follow shortly
                self._pending.add(mission_id)
                asyncio.get_running_loop().call_later(NOTIFY_S, self._flush, mission_id)
            return
        self._notified[mission_id] = now
        with contextlib.suppress(NotFound):
            self.hub.publish({"type": "mission", "mission": self.brief(mission_id)})

    def _flush(self, mission_id: int) -> None:
        self._pending.discard(mission_id)
        self.notify(mission_id)

    def set_status(self, mission_id: int, status: str, event: str, **fields: Any) -> dict:
        """Commit the new status (and ``fields``), log ``event``, tell the clients and the
        hooks; returns the stored row."""
        self._statuses.pop(mission_id, None)  # (a failed write must not leave it cached)
        m = self.store.update_mission(mission_id, status=status, **fields)
        self._statuses[mission_id] = (m["status"], m.get("error"))
        # only this mission's vehicles may change owner: the others stay cached (clearing
        # all cost one store query per vehicle at the next telemetry batch, on the loop)
        systems = {a["system"] for a in self.store.list_assignments(mission_id)}
        for system, owner in list(self._owners.items()):
            if system in systems or (owner is not None and owner[0] == mission_id):
                del self._owners[system]
        detail = {"status": status} | {k: v for k, v in fields.items() if k == "error" and v}
        self.events.record(event, mission_id=mission_id, detail=detail)
        self.notify(mission_id)
        self.hooks.status_changed(mission_id, status)
        return m

    # -- create, delete, export ----------------------------------------------------------------
    async def create(self, name: str | None = None, **request: Any) -> dict[str, Any]:
        """Validate, plan (in a worker thread) and store a mission; returns its detail."""

        def work() -> tuple[Any, ...]:
            sc, settings = load_request(**request)
            plan = make_plan(sc)
            geojson = export.to_geojson(plan, sc, settings=settings)
            return sc, settings, plan, geojson

        sc, settings, plan, geojson = await asyncio.to_thread(work)
        if not name:
            file, plant = request.get("file"), request.get("plant")
            name = (file[0] if file else None) or (plant_name(plant) if plant else "mission")
        options = stored_options(sc, settings, request.get("options"))
        m = self.store.create_mission(str(name)[:200], sc.to_dict(), jsonable(options))
        self.store.save_plan(m["id"], jsonable(plan.to_dict()), jsonable(geojson))
        self.set_status(m["id"], "planned", "mission_created")
        return self.get(m["id"])

    def delete(self, mission_id: int) -> None:
        """Delete a mission that is not being uploaded or flown (ConflictError otherwise)."""
        m = self.row(mission_id)
        if m["status"] in ("uploading", "flying", "paused", "waiting"):
            raise ConflictError(f"mission {mission_id} is {m['status']}; abort it first")
        self.store.delete_mission(mission_id)
        self._statuses.pop(mission_id, None)
        self._summaries.pop(mission_id, None)  # SQLite may give the id to the next mission
        self._owners.clear()
        self.events.record(
            "mission_deleted", mission_id=None, detail={"mission": mission_id, "name": m["name"]}
        )

    def export(self, mission_id: int, fmt: str, uav: str | None = None) -> tuple[bytes, str, str]:
        """(content, media type, file name) of the mission's plan in ``fmt``."""
        m = self.row(mission_id)
        stored = self.store.get_plan(mission_id)
        if stored is None:
            raise ConflictError(f"mission {mission_id} has no plan")
        plan, sc = Plan.from_dict(stored["plan"]), Scenario.from_dict(m["scenario"])
        settings = FlightSettings.from_dict(m.get("options"))
        extra: dict[str, Any] = {}
        if fmt in export.PER_UAV:  # the items the upload sends: camera hook, vehicle flavours
            rows = self.store.list_assignments(mission_id)
            firmware = {a["uav"]: a["flavour"] for a in rows if a.get("flavour")}
            extra = {"camera": self.hooks.camera_items(mission_id, plan), "firmware": firmware}
        content = export.export(plan, fmt, sc, settings=settings, **extra)
        base = f"mission-{mission_id}"
        if isinstance(content, str):
            media = (
                "application/vnd.google-earth.kml+xml" if fmt == "kml" else "application/geo+json"
            )
            return content.encode(), media, f"{base}.{fmt}"
        if uav is not None:
            name = f"{uav}{export.PER_UAV[fmt]}"
            if name not in content:
                raise NotFound(f"mission {mission_id} has no UAV {uav!r} with waypoints")
            media = "application/json" if fmt == "plan" else "text/plain"
            return content[name].encode(), media, name
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
            for name, text in content.items():
                z.writestr(name, text)
        return buf.getvalue(), "application/zip", f"{base}-{fmt}.zip"
