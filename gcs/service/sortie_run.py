"""A mission of sorties on its vehicles (issue 11): per UAV upload (verified), set the current
item, start, follow, land, wait for the battery swap, next sortie; early returns queued again;
a lost vehicle's remaining work re-split among the others.

The decisions are the sans-IO queues' (:mod:`gcs.service.sortie_queue`); this driver feeds
them the monitor's state every ``TICK_S`` and does the I/O. Every mission flies this way
(:class:`gcs.service.missions.MissionService`): a plan without a vehicle profile is one sortie
per UAV with the default limits, so early returns, ``waiting`` and the re-split of a lost
vehicle's work hold for it too. Each queue is kept in its assignment's stored progress
(``progress.queue``, not shown to clients), written at every change of a sortie's state, so a
service started again goes on where it was (``resume``).

Per-UAV ``progress`` adds ``sortie`` (k, 1-based), ``sorties`` (n), ``state`` (the queue's:
ready, uploading, flying, waiting, done, lost), ``eta_s`` (s until it lands from its last
sortie, swaps included), ``reason`` (why it waits or was lost) and ``needs_swap`` (it waits
on the ground with more to fly: ``POST .../uavs/{uav}/swapped`` acts).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import time
from collections.abc import Callable
from typing import Any

from gcs.comms.dialect import mavlink
from gcs.errors import GCSError, PlanningError
from gcs.flight import ops
from gcs.flight.follow import Flight, Follower, track
from gcs.mission.fence_items import fence_items, rally_items
from gcs.mission.items import CameraHook, VehicleMission, keepout_of, mission_for_route
from gcs.planning.items import ItemModel
from gcs.planning.resplit import resplit
from gcs.planning.settings import FlightSettings
from gcs.planning.types import Plan
from gcs.planning.vehicle import VehicleProfile
from gcs.service.flights import CROSS_TRACK_ALERT_M, MissionRun
from gcs.service.sortie_queue import (
    Telemetry,
    UAVQueue,
    mission_status,
    polyline_m,
    remaining_s,
)

log = logging.getLogger(__name__)

TICK_S = 0.2
STORED = ("system", "flavour", "state", "sent", "total", "error", "progress")
# the figures of a flight kept in the store this often (each write carries the UAV's queue,
# tens of kB on a large plant); every change of a sortie's state is written at once
KEEP_S = 5.0


class SortieRun(MissionRun):
    """The run of a plan with sorties. ``on_status(status, reason)`` is told when the mission
    goes between ``flying`` and ``waiting``; ``record(kind, detail)`` logs an event. After
    :meth:`fly`, ``note`` says which vehicle was lost and who flew its work (None: none).
    ``saved`` (uav -> :meth:`stored` progress' ``queue``) restores the queues of a run that a
    restart interrupted; ``status`` is the mission's status then."""

    def __init__(
        self,
        mission_id: int,
        plan: Plan,
        settings: FlightSettings,
        flavours: dict[str, str],
        camera: CameraHook | None,
        assignments: dict[str, dict[str, Any]],
        network: Any,
        monitor: Any,
        persist: Callable[..., None],
        on_change: Callable[[bool], None],
        on_status: Callable[[str, str | None], None],
        record: Callable[[str, dict[str, Any]], None],
        lost_grace_s: float = 30.0,
        saved: dict[str, dict[str, Any]] | None = None,
        status: str = "flying",
    ):
        self.plan, self.settings, self.flavours, self.camera = plan, settings, flavours, camera
        self.profile = plan.vehicle or VehicleProfile(speed=settings.speed)
        self.model = ItemModel(camera=plan.camera is not None)
        self.layer = {u.id: k for k, u in enumerate(plan.uavs)}
        self.on_status, self.record = on_status, record
        self.queues: dict[str, UAVQueue] = {}
        saved = saved or {}
        for u in plan.uavs:
            if u.id not in assignments:
                continue
            if u.id in saved:
                self.queues[u.id] = UAVQueue.from_dict(saved[u.id], lost_grace_s)
                continue
            sorties = [s.waypoints for s in u.sorties] or [u.waypoints]
            q = UAVQueue(u.id, (float(u.start[0]), float(u.start[1])), sorties, lost_grace_s)
            q.begin()  # the first sortie is the one upload() sends
            self.queues[u.id] = q
        super().__init__(
            mission_id, plan, [], assignments, network, monitor, persist, on_change,
            lost_grace_s,
        )  # fmt: skip
        self.flown = {u: float(saved.get(u, {}).get("flown_m", 0.0)) for u in self.queues}
        self.note: str | None = None
        self._uploaded: set[str] = set()
        self._status = status if status in ("flying", "waiting") else "flying"
        self.missions = {u: self._mission(u, q.current) for u, q in self.queues.items()
                         if q.current is not None}  # fmt: skip
        self.follower = Follower(monitor, self.frame, self.flights, self.policy)
        for u, q in self.queues.items():
            if q.state == "flying":  # followed again: its vehicle attaches once heard
                self._follow(u, self.network.vehicles.get(self.system(u)))
                self.flights[u].distance_m = float(saved[u].get("flight_m", 0.0))
            if u in self.missions and not saved:
                assignments[u]["total"] = len(self.missions[u].items)
            self._show(u)

    def _mission(self, uav: str, waypoints: Any) -> VehicleMission:
        """The items of one sortie: home at the UAV's start, the camera hook, RTL at the end."""
        q = self.queues[uav]
        altitude = self.settings.altitude_of(uav, self.layer[uav])
        flavour = self.flavours.get(uav) or "ardupilot"
        m = mission_for_route(
            uav, waypoints, self.frame, flavour, altitude, self.settings, self.camera, q.home,
            keepout_of(self.plan),  # the legs to and from home go around keep-out zones
        )  # fmt: skip
        m.fence = fence_items(self.plan, self.frame)  # the geofence and rally point go too
        m.rally = rally_items(q.home, self.frame, altitude)
        return m

    def _follow(self, uav: str, vehicle: Any) -> Flight:
        """A flight of the UAV's current sortie, followed at every position report."""
        f = Flight(uav, vehicle, self.missions[uav], system=self.system(uav))
        f.start()
        self.flights[uav] = f
        self.follower.attach(f)  # type: ignore[union-attr]
        return f

    def stored(self, uav: str) -> dict[str, Any]:
        """The assignment's fields to store: its progress carries the queue (``queue``), the
        distance flown in the sorties before (``flown_m``) and in this one (``flight_m``)."""
        a, q, f = self.assignments[uav], self.queues[uav], self.flights.get(uav)
        queue = q.to_dict() | {"flown_m": round(self.flown[uav], 1),
                               "flight_m": round(f.distance_m if f else 0.0, 1)}  # fmt: skip
        return {k: a[k] for k in STORED} | {"progress": dict(a["progress"]) | {"queue": queue}}

    # -- what the queues see -------------------------------------------------------------------
    def _telemetry(self, uav: str) -> Telemetry:
        system = self.system(uav)
        st = self.monitor.states.get(system)
        alive = self.network.is_alive(system)
        if st is None:
            return Telemetry(alive, False, None, None, 0, "UNKNOWN", False)
        dist = None
        if st.lat is not None and st.lon is not None:
            q = self.queues[uav]
            dist = math.dist(self._where(uav) or q.home, q.launch or q.home)
        pct = None if st.battery_pct is None or st.battery_pct < 0 else float(st.battery_pct)
        known = bool(getattr(st, "mission_seen", True))  # a MISSION_CURRENT since we started
        return Telemetry(alive, bool(st.armed), dist, pct, int(st.current_item or 0),
                         str(st.mission_state), known)  # fmt: skip

    def _where(self, uav: str) -> tuple[float, float] | None:
        """The vehicle's reported position (local m), or None before it has one."""
        st = self.monitor.states.get(self.system(uav))
        if st is None or st.lat is None or st.lon is None:
            return None
        x, y = self.frame.to_local(st.lon, st.lat)
        return float(x), float(y)

    def _eta(self, uav: str) -> float:
        """Seconds until the UAV lands from its last sortie (the current one's rest, then the
        queue with a swap before each). At cruise speed: the speed of the moment (near zero in
        a turn) would make the ETA jump, and the re-split's makespans with it."""
        q, f, p = self.queues[uav], self.flights.get(uav), self.profile
        current = 0.0
        if q.state == "flying" and f is not None:
            rest, out = f.remaining_route, 0.0
            if not rest and f.fraction < 1.0 and q.current:  # not tracked yet: all of it
                rest, out = q.current, math.dist(q.launch or q.home, q.current[0])
            home = math.dist(rest[-1], q.launch or q.home) if rest else 0.0
            current = (out + polyline_m(rest) + home) / p.speed + p.land_s
        return remaining_s(q, p.speed, p.overhead_s, p.swap_s, current)

    def _show(self, uav: str) -> None:
        """The queue's figures into the UAV's assignment."""
        q, a = self.queues[uav], self.assignments[uav]
        f = self.flights.get(uav)
        flying = f is not None and q.state == "flying"
        # sorties ended, and how far into the one flown (or lost) now
        if q.state in ("uploading", "flying", "lost"):
            done = max(q.k - 1, 0) + (f.fraction if f is not None and q.state != "uploading"
                                      else 0.0)  # fmt: skip
        else:
            done = q.k
        p = dict(a.get("progress") or {})
        p.update(
            fraction=round(min(1.0, done / q.n) if q.n else 1.0, 4),
            distance_m=round(self.flown[uav] + (f.distance_m if flying else 0.0), 1),
            cross_track_m=round(f.max_cross_track_m, 2) if f else p.get("cross_track_m", 0.0),
            status="complete" if q.finished() else ("failed" if q.state == "lost" else
                                                     ("flying" if f else "pending")),
            sortie=max(q.k, 1), sorties=q.n, state="done" if q.finished() else q.state,
            reason=q.reason,
            needs_swap=q.needs_swap(),
            eta_s=round(self._eta(uav), 1),
        )  # fmt: skip
        a["progress"] = p

    # -- flight ---------------------------------------------------------------------------------
    async def upload(self) -> dict[str, str]:
        """Upload and verify every UAV's first sortie; uav -> error of those that failed."""
        failed = await super().upload()
        self._uploaded = {u for u in self.queues if u not in failed}
        return failed

    async def fly(self, start: bool = True) -> str | None:
        """Fly every UAV's queue to its end; None when every part was flown, else why not.
        ``start`` False: a run restored after a restart goes on from its queues' states
        (nothing was just uploaded: a sortie about to start is uploaded again)."""
        self._uploaded = set(self.queues) if start else set()  # start() follows an upload
        tasks = [asyncio.create_task(self._uav(u), name=f"sorties-{u}") for u in self.queues]
        last_persist = 0.0
        try:
            while True:
                await asyncio.sleep(TICK_S)
                for t in tasks:
                    if t.done() and t.exception() is not None:
                        raise t.exception()  # type: ignore[misc]
                status, reason = mission_status(self.queues.values())
                for u in self.queues:
                    self._show(u)
                now = time.monotonic()
                if now - last_persist >= KEEP_S:
                    last_persist = now
                    for u in self.queues:
                        self.persist(u, later=True)  # off the loop (write_behind)
                self.on_change(False)
                if status in ("flying", "waiting"):
                    if status != self._status:
                        self._status = status
                        self.on_status(status, reason)
                    continue
                for u in self.queues:
                    self.persist(u)
                return self._failure() if status == "failed" else None
        finally:
            for t in tasks:
                t.cancel()
            for t in tasks:
                with contextlib.suppress(asyncio.CancelledError, Exception):
                    await t
            self.detach()

    def _failure(self) -> str:
        """Why the mission failed: the vehicles lost with work that nobody could take."""
        lost = [f"{u} (vehicle {self.system(u)}) was lost: {q.reason}"
                for u, q in self.queues.items() if q.state == "lost" and q.lost_work]  # fmt: skip
        return "; ".join(lost) + "; no vehicle left to fly its remaining work"

    async def _uav(self, uav: str) -> None:
        """One UAV's chain of sorties, until the run ends (it may receive work while done)."""
        q = self.queues[uav]
        while q.state != "lost":
            if q.state == "flying":
                ev = q.observe(self._telemetry(uav), time.monotonic())
                f = self.flights[uav]
                if f.vehicle is None and f.system in self.network.vehicles:  # heard again
                    f.vehicle = self.network.vehicles[f.system]
                    self.follower.attach(f)  # type: ignore[union-attr]
                if f.status == "flying":
                    track(f, self.monitor, self.frame, CROSS_TRACK_ALERT_M)
                if ev is not None:
                    self._landed(uav, ev)
            elif q.state == "waiting" and q.pending:
                if q.swap_seen(self._telemetry(uav)):
                    self.record("uav_swap_seen", {"uav": uav, "sortie": q.k + 1, "of": q.n})
                    self.persist(uav)
            elif q.state == "ready":
                q.begin()
            if q.state == "uploading":
                await self._launch_sortie(uav)
                continue
            await asyncio.sleep(TICK_S)

    async def _launch_sortie(self, uav: str) -> None:
        """Upload (unless upload() sent it), set the current item, start; a refusal makes the
        UAV wait for the operator."""
        q, a = self.queues[uav], self.assignments[uav]
        vehicle = await self._heard(uav)
        try:
            if vehicle is None:
                raise GCSError(f"vehicle {self.system(uav)} is not connected")
            if uav in self._uploaded:
                self._uploaded.discard(uav)
            else:
                self.missions[uav] = self._mission(uav, q.current)
                await self._upload_one(uav)
                if a["state"] != "verified":
                    raise GCSError(f"upload: {a.get('error')}")
            mission = self.missions[uav]
            # the autopilot keeps the current item of the last mission (ArduPilot does):
            # start this one from its first item, explicitly
            first = 1 if vehicle.flavour == "ardupilot" else 0
            await ops.command(vehicle, mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, first, 1)
            launch = self._where(uav)  # it returns to where it arms
            await ops.start_mission(vehicle)
        except GCSError as exc:
            q.refused(f"sortie {q.k} could not start: {exc}")
            a["error"] = q.reason
            self.record("uav_sortie_refused", {"uav": uav, "reason": q.reason})
            self.persist(uav)
            return
        q.launch = launch or q.launch
        self._follow(uav, vehicle)
        q.started(mission.waypoint_seqs)
        self.record("uav_sortie_started", {"uav": uav, "sortie": q.k, "of": q.n})
        self.persist(uav)  # a restart from here on follows this sortie

    async def _heard(self, uav: str) -> Any:
        """The UAV's vehicle, waited for up to the grace period while it is not heard (a
        service just started again, a vehicle rebooting); None if it stays silent."""
        system, end = self.system(uav), time.monotonic() + self.policy.lost_grace_s
        while not self.network.is_alive(system) and time.monotonic() < end:
            await asyncio.sleep(TICK_S)
        return self.network.vehicles.get(system)

    def _landed(self, uav: str, ev: str) -> None:
        q = self.queues[uav]
        f = self.flights.get(uav)
        if f is not None:
            self.flown[uav] += f.distance_m
            f.end("complete" if ev == "complete" else "failed", time.monotonic(), q.reason)
        if ev == "lost":
            self._lost(uav)
            for u in self.queues:  # the lost one's work now sits in the others' queues
                self.persist(u)
            return
        kind = "uav_sortie_completed" if ev == "complete" else "uav_returned_early"
        self.record(kind, {"uav": uav, "sortie": q.k, "of": q.n, "reason": q.reason})
        self.persist(uav)

    def _lost(self, uav: str) -> None:
        """Re-split the lost UAV's remaining work among the UAVs still working."""
        lost = self.queues[uav]
        work = lost.lost_work
        self.record("uav_lost", {"uav": uav, "system": self.system(uav), "reason": lost.reason})
        if not work:
            self.note = f"{uav} (vehicle {self.system(uav)}) was lost: {lost.reason}"
            return
        p = self.profile
        others = {u: q for u, q in self.queues.items() if q.state != "lost"}
        busy, before = {}, 0.0
        for u, q in others.items():
            own = self._eta(u)
            busy[u] = own + (p.swap_s if q.k else 0.0)  # a fresh pack before the new work
            before = max(before, own)
        lost.pending = work  # as if it flew on: the makespan the loss broke
        before = max(before, remaining_s(lost, p.speed, p.overhead_s, 0.0))
        lost.pending = []
        t0 = time.perf_counter()
        try:
            homes = {u: q.launch or q.home for u, q in others.items()}
            r = resplit(work, homes, busy, p, self.model)
        except PlanningError as exc:
            self.note = f"{uav} was lost ({lost.reason}); its work could not be re-split: {exc}"
            self.record("mission_replan_failed", {"lost": uav, "error": str(exc)})
            return
        ms = (time.perf_counter() - t0) * 1000.0
        moved = {}
        for u, sorties in r.parts.items():
            n = self.queues[u].add([s.waypoints for s in sorties])
            moved[u] = {"sorties": n, "length_m": round(sum(s.length for s in sorties), 1)}
        lost.lost_work = []
        self.note = (
            f"{uav} (vehicle {self.system(uav)}) was lost ({lost.reason}); its remaining work "
            f"was flown by {', '.join(moved) or 'nobody'}"
        )
        self.record(
            "mission_replanned",
            {"lost": uav, "system": self.system(uav), "reason": lost.reason, "moved": moved,
             "length_m": round(r.length_m, 1), "makespan_before_s": round(before, 1),
             "makespan_after_s": round(r.makespan_s, 1), "replan_ms": round(ms, 1)},
        )  # fmt: skip

    # -- the operator -----------------------------------------------------------------------------
    def swapped(self, uav: str) -> None:
        """The operator confirms the battery swap of ``uav`` (or asks to try a refused start
        again); ValueError when it is not waiting on the ground with more to fly."""
        q = self.queues.get(uav)
        if q is None:
            raise KeyError(uav)
        if not q.needs_swap():
            raise ValueError(f"{uav} is {q.state}; a swap is confirmed while it waits to fly on")
        q.swapped()
        self.record("uav_swap_confirmed", {"uav": uav, "sortie": q.k + 1, "of": q.n})
        self.persist(uav)
