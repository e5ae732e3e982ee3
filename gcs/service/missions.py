"""Missions on the fleet: upload (automatic or mapped assignment), start, pause, resume,
abort, and the follow-up of flying missions (also after a restart).

Status: planning -> planned -> uploading -> uploaded | failed -> flying <-> paused, flying
<-> waiting (for a battery swap or the operator) -> completed | aborted | failed (see
:mod:`gcs.service.records` for how changes are kept and told). Every mission flies its
sorties (:class:`SortieRun`; a plan without a vehicle profile has one per UAV)."""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from typing import Any

from gcs.errors import ConflictError, GCSError, PlanningError, StoreError
from gcs.flight import ops
from gcs.planning.settings import FlightSettings
from gcs.planning.types import Plan
from gcs.service.common import NotFound, iso
from gcs.service.flights import new_progress
from gcs.service.records import MissionRecords
from gcs.service.sortie_build import sortie_run_for
from gcs.service.sortie_run import SortieRun
from gcs.service.start_checks import start_distances
from gcs.service.storage import write_when_space
from gcs.service.write_behind import WriteBehind

log = logging.getLogger(__name__)

UPLOADABLE = ("planned", "uploaded", "failed", "aborted", "completed")
ABORTABLE = ("uploaded", "flying", "paused", "waiting", "failed")


class MissionService:
    """Missions on the fleet: assign vehicles, upload, start, pause, resume, abort, and the
    follow-up of flying missions. It reads and changes the missions through ``records`` (a
    :class:`~gcs.service.records.MissionRecords`) and keeps the live runs in its ``runs``."""

    def __init__(
        self,
        records: MissionRecords,
        lost_grace_s: float = 30.0,
        start_max_distance_m: float = 2000.0,
    ):
        self.records = records
        self.store, self.events, self.hooks = records.store, records.events, records.hooks
        self.network, self.monitor = records.network, records.monitor
        self.runs = records.runs  # one registry: records shows the live assignments of these
        self.lost_grace_s = lost_grace_s  # silence after which a flying vehicle fails
        self.start_max_distance_m = start_max_distance_m  # farther: start refused unless forced
        # a flight's periodic progress writes, off the event loop (gcs.service.write_behind)
        self._writer = WriteBehind(self._store_assignment)

    # -- the fleet ----------------------------------------------------------------------------
    def _busy(self, system: int, mission_id: int) -> int | None:
        owner = self.records.mission_of(system)
        return owner[0] if owner and owner[0] != mission_id else None

    def _assign(self, mission_id: int, uav_ids: list[str], mapping: dict[str, int]) -> dict:
        for uav, system in mapping.items():
            if uav not in uav_ids:
                raise PlanningError(
                    f"{uav!r} is not a UAV of this mission (it has {', '.join(uav_ids)})",
                    f"assignments.{uav}",
                )
            if system not in self.network.vehicles:
                seen = ", ".join(map(str, sorted(self.network.vehicles))) or "none"
                raise ConflictError(f"{uav}: vehicle {system} is not connected (seen: {seen})")
            if (other := self._busy(system, mission_id)) is not None:
                raise ConflictError(f"{uav}: vehicle {system} is busy with mission {other}")
        if len(set(mapping.values())) != len(mapping):
            raise PlanningError("one vehicle is mapped to two UAVs", "assignments")
        out = {u: s for u, s in mapping.items() if u in uav_ids}
        free = [
            s
            for s in sorted(self.network.vehicles)
            if s not in out.values()
            and self.network.is_alive(s)
            and self._busy(s, mission_id) is None
        ]
        missing = [u for u in uav_ids if u not in out]
        if len(free) < len(missing):
            busy = {s: self._busy(s, mission_id) for s in self.network.vehicles}
            busy_text = ", ".join(f"{s} (mission {m})" for s, m in busy.items() if m) or "none"
            raise ConflictError(
                f"mission {mission_id} needs {len(missing)} more free vehicle(s) for "
                f"{', '.join(missing)}; free: {len(free)}, busy: {busy_text}"
            )
        out.update(zip(missing, free, strict=False))
        return out

    def _run(
        self, m: dict[str, Any], systems: dict[str, int] | None = None, resume: bool = False
    ) -> SortieRun:
        """A run of mission ``m`` on ``systems`` (uav -> system; default: the stored ones);
        ``resume``: its queues as stored (after a restart), else from the plan."""
        stored = self.store.get_plan(m["id"])
        if stored is None:
            raise ConflictError(f"mission {m['id']} has no plan")
        rows = {a["uav"]: a for a in self.store.list_assignments(m["id"])}
        if systems is None:
            systems = {u: a["system"] for u, a in rows.items()}
        flavours = {}
        for uav, system in systems.items():
            vehicle = self.network.vehicles.get(system)
            flavours[uav] = vehicle.flavour if vehicle else rows.get(uav, {}).get("flavour")
        plan = Plan.from_dict(stored["plan"])
        settings = FlightSettings.from_dict(m.get("options"))
        hook = self.hooks.camera_items(m["id"], plan)
        return sortie_run_for(self, m, plan, settings, flavours, hook, rows, systems, resume)

    def swapped(self, mission_id: int, uav: str) -> dict[str, Any]:
        """The operator confirms the battery swap of ``uav`` (a UAV waiting on the ground for
        its next sortie); the mission's detail. ConflictError when it is not waiting."""
        m = self.records.row(mission_id)
        run = self.runs.get(mission_id)
        if run is None or m["status"] not in ("flying", "waiting"):
            raise ConflictError(
                f"mission {mission_id} is {m['status']}; a swap is confirmed while a mission of "
                "sorties flies or waits"
            )
        try:
            run.swapped(uav)
        except KeyError:
            raise NotFound(f"mission {mission_id} has no UAV {uav!r}") from None
        except ValueError as exc:
            raise ConflictError(str(exc)) from None
        return self.records.get(mission_id)

    def _persist(self, mission_id: int, uav: str, later: bool = False) -> None:
        """Store the run's assignment of ``uav``: committed on return, or (``later``: the
        periodic progress of a flight) by the writer thread, off the event loop."""
        run = self.runs.get(mission_id)
        if run is None:
            return
        key, fields = (mission_id, uav), run.stored(uav)  # a snapshot: new dicts
        if later:
            self._writer.later(key, fields)
            return
        try:
            self._writer.now(key, fields)
        except StoreError as exc:  # a full disk: the run goes on, a later write catches up
            log.warning("mission %s %s: progress not stored: %s", mission_id, uav, exc)

    def _store_assignment(self, key: Any, fields: dict[str, Any]) -> None:
        self.store.set_assignment(key[0], key[1], **fields)  # the writer logs a failure

    def _launch(self, run: SortieRun, coro: Any) -> None:
        self.runs[run.mission_id] = run
        run.task = asyncio.create_task(coro, name=f"mission-{run.mission_id}")

    # -- life cycle ----------------------------------------------------------------------------
    def upload(self, mission_id: int, mapping: dict[str, int] | None = None) -> list[dict]:
        """Assign vehicles (``mapping`` uav -> system id, the others automatically), then upload and
        verify every UAV's items in the background; returns the per-UAV upload states
        (ConflictError when the mission cannot be uploaded now or vehicles are missing or busy)."""
        m = self.records.row(mission_id)
        if m["status"] not in UPLOADABLE:
            raise ConflictError(f"mission {mission_id} is {m['status']}; cannot upload it now")
        stored = self.store.get_plan(mission_id) or {}
        uav_ids = [
            str(u["id"]) for u in (stored.get("plan") or {}).get("uavs", []) if u.get("waypoints")
        ]
        systems = self._assign(mission_id, uav_ids, dict(mapping or {}))
        run = self._run(m, systems)
        for a in run.assignments.values():
            a.update(state="queued", sent=0, error=None, progress=new_progress())
        self.runs[mission_id] = run
        for uav in run.assignments:
            self._persist(mission_id, uav)
        # a completed mission keeps its end time: starting it again needs an explicit request
        ended = m.get("ended_at") if m["status"] == "completed" else None
        self.records.set_status(
            mission_id, "uploading", "mission_upload", error=None, started_at=None, ended_at=ended
        )
        self._launch(run, self._upload(run))
        return self.records.uploads(mission_id)

    async def _upload(self, run: SortieRun) -> None:
        mid = run.mission_id
        try:
            failed = await run.upload()
        except Exception as exc:  # a bug: the mission fails with its text
            log.exception("upload of mission %s", mid)
            failed = {"*": f"internal error: {type(exc).__name__}: {exc}"}
        self.runs.pop(mid, None)
        if failed:
            error = "; ".join(f"{u}: {e}" for u, e in failed.items())
            await write_when_space(
                self.store,
                lambda: self.records.set_status(
                    mid, "failed", "mission_upload_failed", error=error
                ),
            )
        else:
            await write_when_space(
                self.store, lambda: self.records.set_status(mid, "uploaded", "mission_uploaded")
            )

    def start(self, mission_id: int, force: bool = False) -> dict[str, Any]:
        """Start an uploaded mission on its vehicles and follow it; returns the mission's detail
        (ConflictError unless it is uploaded and its vehicles are connected; unless ``force``,
        also when a route begins more than ``start_max_distance_m`` from its vehicle or the
        mission was completed before)."""
        m = self.records.row(mission_id)
        if m["status"] != "uploaded":
            raise ConflictError(f"mission {mission_id} is {m['status']}; start needs it uploaded")
        if m.get("ended_at") and not force:
            raise ConflictError(
                f"mission {mission_id} was completed at {m['ended_at']}; to fly it again, "
                'start it with {"force": true}'
            )
        run = self._run(m)
        for uav, a in run.assignments.items():
            if a["system"] not in self.network.vehicles:
                raise ConflictError(f"{uav}: vehicle {a['system']} is not connected")
        far = start_distances(run, self.monitor, self.start_max_distance_m)
        if far and not force:
            raise ConflictError(
                "; ".join(far) + f" (more than {self.start_max_distance_m:g} m); check the "
                'vehicles and the plant, or start with {"force": true}'
            )
        preflight = getattr(self, "preflight", None)  # gcs.service.preflight, when plugged in
        failing = preflight.checklist(mission_id)["failing"] if preflight and not force else []
        if failing:
            raise ConflictError(
                "pre-flight checks fail: "
                + "; ".join(failing)
                + '; fix them, or start with {"force": true}'
            )
        self.runs[mission_id] = run
        self.records.set_status(
            mission_id,
            "flying",
            "mission_started",
            started_at=iso(time.time()),
            ended_at=None,
            error=None,
        )
        self._launch(run, self._fly(run, start=True))
        return self.records.get(mission_id)

    async def _fly(self, run: SortieRun, start: bool) -> None:
        mid = run.mission_id
        try:
            error = await run.fly(start=start)
        except asyncio.CancelledError:
            raise
        except Exception as exc:
            log.exception("mission %s", mid)
            error = f"internal error: {type(exc).__name__}: {exc}"
        if self.runs.get(mid) is not run:
            return  # aborted meanwhile
        self.runs.pop(mid, None)
        now = iso(time.time())
        if error is None:  # it says which vehicle it lost, if one
            note, status, kind = run.note, "completed", "mission_completed"
        else:
            note, status, kind = error, "failed", "mission_failed"
        # a full disk waits for space here: the end of the flight is not lost
        await write_when_space(
            self.store,
            lambda: self.records.set_status(mid, status, kind, ended_at=now, error=note),
        )

    async def _each(self, mission_id: int, op: Any, armed_only: bool) -> dict[int, str | None]:
        """``op`` on every connected vehicle of the mission (``armed_only``: those armed);
        raises the first error if all failed."""
        systems = [a["system"] for a in self.records.assignments(mission_id)]
        vehicles = [self.network.vehicles[s] for s in systems if s in self.network.vehicles]
        if armed_only:
            states = self.monitor.states
            vehicles = [v for v in vehicles if v.system in states and states[v.system].armed]
            if not vehicles:
                return {}  # nothing in the air to bring back
        if not vehicles:
            raise ConflictError(f"no vehicle of mission {mission_id} is connected")
        errors: list[GCSError] = []

        async def one(v: Any) -> str | None:
            try:
                await op(v)
            except GCSError as exc:
                errors.append(exc)
                return str(exc)
            return None

        results = await asyncio.gather(*[one(v) for v in vehicles])
        if len(errors) == len(vehicles):
            raise errors[0]
        return {v.system: r for v, r in zip(vehicles, results, strict=True)}

    async def _command(
        self,
        mission_id: int,
        verb: str,
        allowed: tuple[str, ...],
        status: str,
        op: Any,
        **fields: Any,
    ) -> dict[str, Any]:
        """``op`` on the mission's vehicles, then the mission's new ``status``."""
        m = self.records.row(mission_id)
        if m["status"] not in allowed:
            raise ConflictError(
                f"mission {mission_id} is {m['status']}; {verb} needs it {' or '.join(allowed)}"
            )
        event = f"mission_{status}" if status != "flying" else "mission_resumed"
        if verb == "abort":  # stop following (and starting) first, then bring them back
            run = self.runs.pop(mission_id, None)
            if run is not None and run.task is not None:
                run.task.cancel()
                run.detach()
        await asyncio.to_thread(self._writer.close)  # what the runs handed over is written
        # a started mission's vehicles all get the command (one may be arming right now);
        # before the start, or after a failure, only those armed
        armed_only = verb == "abort" and m["status"] not in ("flying", "paused")
        try:
            results = await self._each(mission_id, op, armed_only=armed_only)
        except GCSError as exc:
            if verb == "abort":  # no longer followed either way: say so, and why
                self.records.set_status(
                    mission_id, status, event, error=f"RTL failed: {exc}", **fields
                )
            raise
        if any(results.values()):
            self.events.record(
                f"{event}_partial",
                mission_id=mission_id,
                detail={str(s): e for s, e in results.items() if e},
            )
        if verb != "abort" and self.records.row(mission_id)["status"] != m["status"]:
            return self.records.get(mission_id)  # it ended while we commanded
        self.records.set_status(mission_id, status, event, **fields)
        return self.records.get(mission_id)

    async def pause(self, mission_id: int) -> dict[str, Any]:
        """Pause a flying mission on every vehicle (DO_PAUSE_CONTINUE 0)."""
        return await self._command(mission_id, "pause", ("flying",), "paused", ops.pause)

    async def resume(self, mission_id: int) -> dict[str, Any]:
        """Resume a paused mission on every vehicle (DO_PAUSE_CONTINUE 1)."""
        return await self._command(mission_id, "resume", ("paused",), "flying", ops.resume)

    async def abort(self, mission_id: int) -> dict[str, Any]:
        """RTL for the mission's armed vehicles (none armed: nothing to send); status aborted."""
        return await self._command(
            mission_id,
            "abort",
            ABORTABLE,
            "aborted",
            ops.return_to_launch,
            ended_at=iso(time.time()),
        )

    # -- restart -------------------------------------------------------------------------------
    def recover(self) -> None:
        """After a restart: interrupted plannings and uploads fail; flying and paused
        missions are followed again as their vehicles come back."""
        for m in self.store.list_missions():
            if m["status"] in ("planning", "uploading"):
                for a in self.store.list_assignments(m["id"]):
                    if a["state"] in ("queued", "uploading"):
                        self.store.set_assignment(
                            m["id"], a["uav"], state="failed", error="interrupted by a restart"
                        )
                self.records.set_status(
                    m["id"], "failed", "mission_failed", error="interrupted by a restart"
                )
            elif m["status"] in ("flying", "paused", "waiting"):
                try:
                    run = self._run(m, resume=True)
                except GCSError as exc:
                    self.records.set_status(m["id"], "failed", "mission_failed", error=str(exc))
                    continue
                self.events.record("mission_tracking_resumed", mission_id=m["id"])
                self._launch(run, self._fly(run, start=False))

    async def close(self) -> None:
        """Stop following and uploading (the vehicles keep flying what they have)."""
        for run in list(self.runs.values()):
            if run.task is not None:
                run.task.cancel()
        for run in list(self.runs.values()):
            if run.task is not None:
                with contextlib.suppress(asyncio.CancelledError, Exception):
                    await run.task
            run.detach()
