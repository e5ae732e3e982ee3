"""One mission on its vehicles, the part every run shares: the per-vehicle upload with its
progress, and the follower of the flights. The flying itself (start, follow, land, swap, next
sortie) is :class:`gcs.service.sortie_run.SortieRun`'s, which every mission uses.

Per-UAV assignment dicts (the store's shape): ``state`` queued -> uploading (``sent`` of
``total`` items) -> verified | failed (``error``), and ``progress`` {``fraction`` of the route
flown 0..1, ``distance_m`` flown, ``cross_track_m`` the largest deviation from the planned
path so far, ``status`` pending | flying | complete | failed}. Progress follows every
GLOBAL_POSITION_INT through the one flight follower (:class:`gcs.flight.follow.Follower`);
the run persists it at most once a second and reports changes through ``on_change`` (the
service throttles those to clients)."""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Callable
from typing import Any

from gcs.comms import Network
from gcs.comms.fence import upload_fence_and_rally
from gcs.errors import GCSError
from gcs.flight.follow import Flight, Follower, FollowPolicy
from gcs.mission.items import VehicleMission, plan_frame
from gcs.monitor import Monitor
from gcs.planning.types import Plan

log = logging.getLogger(__name__)

PERSIST_S = 1.0  # progress writes to the store, at most
CROSS_TRACK_ALERT_M = 25.0


def new_progress(status: str = "pending") -> dict[str, Any]:
    """A fresh progress record of one UAV: nothing flown yet, in ``status``."""
    return {"fraction": 0.0, "distance_m": 0.0, "cross_track_m": 0.0, "status": status}


class MissionRun:
    """``missions``: the UAVs' VehicleMissions; ``assignments``: uav -> assignment dict (kept
    in step with the store); ``persist(uav, later=False)`` writes one assignment (``later``:
    periodic progress, which may be written in the background); ``on_change(now)`` tells the
    service that something changed (``now``: tell the clients at once, else throttled);
    ``lost_grace_s``: how long a vehicle may be silent before it counts as lost."""

    def __init__(
        self,
        mission_id: int,
        plan: Plan,
        missions: list[VehicleMission],
        assignments: dict[str, dict[str, Any]],
        network: Network,
        monitor: Monitor,
        persist: Callable[..., None],
        on_change: Callable[[bool], None],
        lost_grace_s: float = 30.0,
    ):
        self.mission_id = mission_id
        self.frame = plan_frame(plan)
        self.missions = {m.uav_id: m for m in missions}
        self.assignments = assignments
        self.network, self.monitor = network, monitor
        self.persist, self.on_change = persist, on_change
        self.policy = FollowPolicy(lost_grace_s, cross_track_alert_m=CROSS_TRACK_ALERT_M)
        self.flights: dict[str, Flight] = {}
        self.follower: Follower | None = None
        self.task: asyncio.Task | None = None

    def system(self, uav: str) -> int:
        """The system id assigned to UAV ``uav``."""
        return int(self.assignments[uav]["system"])

    # -- upload -----------------------------------------------------------------------------
    async def upload(self) -> dict[str, str]:
        """Upload and verify every UAV's mission; uav -> error of those that failed."""
        await asyncio.gather(*[self._upload_one(uav) for uav in self.missions])
        return {u: a["error"] for u, a in self.assignments.items() if a["state"] != "verified"}

    async def _upload_one(self, uav: str) -> None:
        a, items = self.assignments[uav], self.missions[uav].items
        a.update(state="uploading", sent=0, total=len(items), error=None)
        self.persist(uav)
        self.on_change(True)

        last_persist = [time.monotonic()]

        def progress(sent: int, total: int) -> None:
            a["sent"], a["total"] = sent, total
            self.on_change(sent == 1)  # the first item always shows, the rest throttled
            if time.monotonic() - last_persist[0] >= PERSIST_S:  # long uploads: kept as they go
                last_persist[0] = time.monotonic()
                self.persist(uav, later=True)

        try:
            vehicle = self.network.vehicles.get(self.system(uav))
            if vehicle is None:
                raise GCSError(f"vehicle {self.system(uav)} is not connected")
            await vehicle.upload_mission(items, verify=True, on_progress=progress)
            m = self.missions[uav]
            await upload_fence_and_rally(vehicle, m.fence, m.rally)  # geofence, rally point
            a.update(state="verified", sent=len(items), error=None)
        except GCSError as exc:
            a.update(state="failed", error=str(exc))
        except Exception as exc:  # a bug: the UAV fails with its text, the others go on
            log.exception("upload of %s failed", uav)
            a.update(state="failed", error=f"internal error: {type(exc).__name__}: {exc}")
        self.persist(uav)
        self.on_change(True)

    def detach(self) -> None:
        """Stop following the vehicles' position reports."""
        if self.follower is not None:
            self.follower.detach()
