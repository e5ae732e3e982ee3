"""Live telemetry to the WebSocket clients, batched: every ``1 / hz`` seconds one
``{"type": "telemetry", "vehicles": [...]}`` message with the vehicles whose state changed
since the last batch (so each vehicle at most ``hz`` times a second), each with ``stamp``
(server ``time.time()`` of the newest MAVLink message folded into it). The store's vehicle
record is refreshed every ``touch_s`` seconds."""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from typing import Any

from gcs.service.fleet import FleetService
from gcs.service.hub import Hub

log = logging.getLogger(__name__)


class TelemetryService:
    def __init__(self, fleet: FleetService, hub: Hub, hz: float = 5.0, touch_s: float = 5.0):
        self.fleet, self.hub = fleet, hub
        self.period = 1.0 / max(0.1, min(float(hz), 50.0))
        self.touch_s = touch_s
        self._sent: dict[int, float] = {}  # system -> stamp of the last batch it was in
        self._touched: dict[int, float] = {}
        self._task: asyncio.Task | None = None

    def start(self) -> None:
        self._task = asyncio.create_task(self._loop(), name="telemetry")

    def batch(self) -> list[dict[str, Any]]:
        """The vehicles that changed since the previous batch."""
        out = []
        for system in sorted(self.fleet.network.vehicles):
            state = self.fleet.monitor.states.get(system)
            stamp = state.last_update if state is not None else 0.0
            if self._sent.get(system) == stamp:
                continue
            self._sent[system] = stamp
            out.append(self.fleet.get(system))
        return out

    def _touch(self, vehicles: list[dict[str, Any]]) -> None:
        now = time.monotonic()
        for v in vehicles:
            if now - self._touched.get(v["system"], -1e9) >= self.touch_s:
                self._touched[v["system"]] = now
                last = {k: v[k] for k in ("mode", "armed", "lat", "lon", "alt", "battery_pct")}
                self.fleet.store.touch_vehicle(v["system"], v["flavour"], state=last)

    async def _loop(self) -> None:
        while True:
            await asyncio.sleep(self.period)
            try:
                vehicles = self.batch()
                if vehicles:
                    self.hub.publish({"type": "telemetry", "vehicles": vehicles})
                    self._touch(vehicles)
            except Exception:  # never let one bad state end live telemetry
                log.exception("telemetry batch failed")

    async def close(self) -> None:
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
