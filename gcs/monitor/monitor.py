"""The fleet monitor: live :class:`VehicleState` per vehicle, alerts and events, and an async
subscription API for the HTTP layer::

    monitor = Monitor(network)
    async for event in monitor.events():   # gcs.comms.network.Event
        ...
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator
from typing import Any

from gcs.comms.network import Event, Network
from gcs.comms.vehicle import Vehicle
from gcs.monitor.state import VehicleState


class Monitor:
    def __init__(self, network: Network):
        self.network = network
        self.states: dict[int, VehicleState] = {}
        self._events = network.subscribe()
        self._subscribers: list[asyncio.Queue] = []
        self._task = asyncio.create_task(self._pump(), name="monitor")
        for vehicle in network.vehicles.values():
            self._attach(vehicle)

    def _attach(self, vehicle: Vehicle) -> None:
        if vehicle.system in self.states:
            return
        state = self.states[vehicle.system] = VehicleState(vehicle.system, vehicle.flavour)

        def listen(msg: Any) -> None:
            for kind, detail in state.update(msg):
                self._publish(Event(kind, vehicle.system, detail))

        vehicle.listeners.append(listen)
        listen(vehicle.heartbeat)

    def _publish_alert(self, kind: str, system: int, detail: Any) -> None:
        self._publish(Event(kind, system, detail))

    def _publish(self, event: Event) -> None:
        for queue in self._subscribers:
            queue.put_nowait(event)

    async def _pump(self) -> None:
        while True:
            event = await self._events.get()
            if event.kind == "vehicle_found" and event.system in self.network.vehicles:
                self._attach(self.network.vehicles[event.system])
            self._publish(event)

    def link_quality(self, system: int) -> dict[str, Any]:
        """Loss (fraction, from sequence gaps) and heartbeat age (s) of a vehicle."""
        received = lost = 0
        for link in self.network.links:
            for (sysid, _), stats in link.stats.items():
                if sysid == system:
                    received, lost = received + stats.received, lost + stats.lost
        total = received + lost
        return {
            "loss": lost / total if total else 0.0,
            "heartbeat_age_s": self.network.heartbeat_age(system),
        }

    def snapshot(self) -> list[dict[str, Any]]:
        return [
            {**state.as_dict(), **self.link_quality(system)}
            for system, state in sorted(self.states.items())
        ]

    async def events(self) -> AsyncIterator[Event]:
        """Every event and alert from now on, until the caller stops iterating."""
        queue: asyncio.Queue = asyncio.Queue()
        self._subscribers.append(queue)
        try:
            while True:
                yield await queue.get()
        finally:
            self._subscribers.remove(queue)

    async def close(self) -> None:
        self._task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await self._task
        self.network.unsubscribe(self._events)
