"""The :class:`~gcs.service.sortie_run.SortieRun` of a stored mission, wired to the mission
service: its assignments from the stored rows, its status changes, events and writes through
the service's records; after a restart (``resume``) its queues as they were stored."""

from __future__ import annotations

from typing import Any

from gcs.errors import ConflictError
from gcs.planning.settings import FlightSettings
from gcs.planning.types import Plan
from gcs.service.flights import new_progress
from gcs.service.sortie_run import SortieRun


def sortie_run_for(
    service: Any, m: dict, plan: Plan, settings: FlightSettings, flavours: dict, hook: Any,
    rows: dict, systems: dict[str, int], resume: bool = False,
) -> SortieRun:  # fmt: skip
    """The run of mission ``m`` for ``service`` (the
    :class:`~gcs.service.missions.MissionService`): assignments from the stored ``rows`` on
    ``systems`` (uav -> system id), status changes and events through its records. With
    ``resume`` each UAV's queue is the one stored in its progress (a run that a restart
    interrupted goes on); without, the queues start from the plan's sorties."""
    mid = m["id"]
    assignments, saved = {}, {}
    for u in plan.uavs:
        if u.id not in systems or not u.waypoints:
            continue
        row = rows.get(u.id, {})
        progress = dict(row.get("progress") or new_progress())
        queue = progress.pop("queue", None)  # the run's own memory, not the clients'
        if resume and queue:
            saved[u.id] = queue
        assignments[u.id] = {
            "uav": u.id, "system": systems[u.id], "flavour": flavours[u.id],
            "state": row.get("state", "queued"), "sent": row.get("sent", 0),
            "total": row.get("total", 0), "error": row.get("error"), "progress": progress,
        }  # fmt: skip
    if resume and len(saved) < len(assignments):
        missing = ", ".join(u for u in assignments if u not in saved)
        raise ConflictError(f"mission {mid} cannot be followed again: no queue kept for {missing}")

    def on_status(status: str, reason: str | None) -> None:
        # not after an abort, and a pause stays a pause (resume sets flying again)
        if service.runs.get(mid) is run and service.records.row(mid)["status"] != "paused":
            event = "mission_waiting" if status == "waiting" else "mission_resumed"
            service.records.set_status(mid, status, event, error=reason)

    run = SortieRun(
        mid, plan, settings, {u: flavours[u] or "ardupilot" for u in systems}, hook,
        assignments, service.network, service.monitor,
        persist=lambda uav, later=False: service._persist(mid, uav, later=later),
        on_change=lambda now: service.records.notify(mid, force=now),
        on_status=on_status,
        record=lambda kind, detail: service.events.record(kind, mission_id=mid, detail=detail),
        lost_grace_s=service.lost_grace_s, saved=saved if resume else None,
        status=m.get("status", "flying"),
    )  # fmt: skip
    return run
