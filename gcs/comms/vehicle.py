"""A vehicle of the network: routing over its links (primary first, fallbacks after) and the
protocol operations, each a sans-IO machine driven over the vehicle's own message inbox."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from gcs.comms.command import Command, CommandResult
from gcs.comms.dialect import mavlink
from gcs.comms.heartbeat import PX4, flavour_of
from gcs.comms.items import MISSION, MissionItem, compare_items, numbered
from gcs.comms.machine import Machine, Runner
from gcs.comms.mission import (
    MissionClear,
    MissionDownload,
    MissionSetCurrent,
    MissionUpload,
    Timing,
    mission_type_name,
)
from gcs.comms.params import REAL32, ParamList, ParamRead, ParamSet, ParamValue
from gcs.comms.streams import stream_requests
from gcs.errors import ProtocolError, VehicleTimeout

if TYPE_CHECKING:
    from gcs.comms.link import Link
    from gcs.comms.network import Network


@dataclass
class UploadReport:
    system: int
    items: int
    seconds: float
    opaque_id: int = 0
    retries: int = 0
    restarts: int = 0
    verified: bool | None = None
    differences: list[str] = field(default_factory=list)


class Vehicle:
    def __init__(self, network: Network, system: int, heartbeat: Any, link: Link):
        self.network = network
        self.system = system
        self.component = heartbeat.get_srcComponent()
        self.heartbeat = heartbeat
        self.flavour = flavour_of(heartbeat)
        self.links: list[Link] = [link]
        self.autopilot_version: Any = None
        self.capabilities = 0
        self.listeners: list[Callable[[Any], None]] = []
        self._inboxes: list[tuple[frozenset[str], Callable[[Any], None]]] = []
        self._mission_lock = asyncio.Lock()
        self.timing = Timing()

    def __repr__(self) -> str:
        return f"Vehicle(system={self.system}, flavour={self.flavour!r})"

    @property
    def link(self) -> Link:
        """The link used to reach the vehicle: the first one (in discovery order) on which it
        is alive, the primary when none is."""
        for link in self.links:
            if self.network.alive_on(link, self.system):
                return link
        return self.links[0]

    def send(self, msg: Any) -> None:
        self.link.send(msg, self.system)

    def _dispatch(self, msg: Any) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT" and msg.get_srcComponent() == self.component:
            self.heartbeat = msg
        elif kind == "AUTOPILOT_VERSION":
            self.autopilot_version = msg
            self.capabilities = msg.capabilities
        for accepts, feed in self._inboxes:
            if kind in accepts:
                feed(msg)
        for listener in self.listeners:
            listener(msg)

    async def run(self, machine: Machine, accepts: frozenset[str] | None = None) -> Any:
        """Drive ``machine`` over this vehicle's link; returns its result or raises."""
        runner = Runner(machine, self.send)
        entry = (accepts or machine.accepts, runner.feed)
        self._inboxes.append(entry)
        try:
            return await runner.run()
        finally:
            self._inboxes.remove(entry)

    async def wait_for(self, kind: str, timeout: float, match: Callable[[Any], bool] = bool) -> Any:
        """The next message of type ``kind`` for which ``match`` holds, or VehicleTimeout."""
        queue: asyncio.Queue = asyncio.Queue()
        entry = (frozenset({kind}), queue.put_nowait)
        self._inboxes.append(entry)
        try:
            async with asyncio.timeout(timeout):
                while True:
                    msg = await queue.get()
                    if match(msg):
                        return msg
        except TimeoutError:
            raise VehicleTimeout(f"vehicle {self.system}: no {kind} within {timeout:g} s") from None
        finally:
            self._inboxes.remove(entry)

    # -- missions ---------------------------------------------------------------------------
    def _ids(self) -> tuple[int, int]:
        return self.system, self.component

    async def upload_mission(
        self,
        items: list[MissionItem],
        mission_type: int = MISSION,
        verify: bool = False,
        on_progress: Callable[[int, int], None] | None = None,
    ) -> UploadReport:
        """Upload (and with ``verify``, download and compare). A failed verify raises
        ProtocolError naming the first differences; the report lists all of them.
        ``on_progress(sent, total)`` is called each time one more item has been sent."""
        async with self._mission_lock:
            t0 = time.monotonic()
            m = MissionUpload(
                items, *self._ids(), mission_type, self.network.system, timing=self.timing,
                on_progress=on_progress,
            )  # fmt: skip
            try:
                res = await self.run(m)
            except ProtocolError as exc:
                self.network.emit("nak", self.system, {"result": exc.result, "error": str(exc)})
                raise
            report = UploadReport(
                self.system, len(items), 0.0, res.opaque_id, res.retries, m.restarts
            )
            if verify:
                got = await self._download(mission_type)
                report.differences = compare_items(
                    numbered(items, mission_type), got.items, self.flavour
                )
                if res.opaque_id and got.opaque_id and res.opaque_id != got.opaque_id:
                    # the vehicle's mission changed between our upload and the download
                    report.differences.append(
                        f"opaque_id: upload acked {res.opaque_id}, vehicle now has {got.opaque_id}"
                    )
                report.verified = not report.differences
            report.seconds = time.monotonic() - t0
        if report.verified is False:
            raise ProtocolError(
                f"vehicle {self.system}: {mission_type_name(mission_type)} verify failed: "
                + "; ".join(report.differences[:3]),
                "VERIFY_MISMATCH",
            )
        return report

    async def _download(self, mission_type: int) -> Any:
        # A vehicle that still heartbeats is not silent: a handshake lost to a bad link is
        # tried again (twice) instead of failing the whole verify.
        for attempt in range(3):
            m = MissionDownload(*self._ids(), mission_type, self.network.system, timing=self.timing)
            try:
                return await self.run(m)
            except VehicleTimeout:
                if attempt == 2 or not self.network.is_alive(self.system):
                    raise
        raise AssertionError("unreachable")

    async def download_mission(self, mission_type: int = MISSION) -> list[MissionItem]:
        async with self._mission_lock:
            return (await self._download(mission_type)).items

    async def clear_mission(self, mission_type: int = MISSION) -> None:
        async with self._mission_lock:
            m = MissionClear(*self._ids(), mission_type, self.network.system, timing=self.timing)
            await self.run(m)

    async def set_current(self, seq: int) -> None:
        m = MissionSetCurrent(seq, *self._ids(), MISSION, self.network.system, timing=self.timing)
        await self.run(m)

    # -- commands and parameters ------------------------------------------------------------
    async def command(
        self, command: int, *params: float, frame: int | None = None, **kw: Any
    ) -> CommandResult:
        m = Command(
            command, params, *self._ids(), frame=frame, gcs_system=self.network.system, **kw
        )
        return await self.run(m)

    async def get_param(self, name: str) -> ParamValue:
        m = ParamRead(
            name, *self._ids(), bytewise=self.flavour == PX4, gcs_system=self.network.system
        )
        return await self.run(m)

    async def get_params(self) -> dict[str, ParamValue]:
        """The whole parameter table (PARAM_REQUEST_LIST, missing indexes re-read)."""
        m = ParamList(*self._ids(), bytewise=self.flavour == PX4, gcs_system=self.network.system)
        return await self.run(m)

    async def set_param(self, name: str, value: float, param_type: int = REAL32) -> ParamValue:
        m = ParamSet(
            name, value, *self._ids(), param_type=param_type, bytewise=self.flavour == PX4,
            gcs_system=self.network.system,
        )  # fmt: skip
        return await self.run(m)

    # -- discovery --------------------------------------------------------------------------
    async def _ask(self, command: int, *params: float) -> None:
        """A discovery command: quick, and once more patiently if nothing came back. A timeout
        is a busy link (a service just restarted hears 50 vehicles at once and answers late),
        not a refusal: taken for one, it sent every vehicle's telemetry to the fallback."""
        try:
            await self.command(command, *params, timeout=0.5, retries=2)
        except VehicleTimeout:
            await self.command(command, *params, timeout=1.5, retries=3)

    async def discover(self, rates: dict[int, float]) -> None:
        """Ask for AUTOPILOT_VERSION (MAV_CMD_REQUEST_MESSAGE, else the older
        REQUEST_AUTOPILOT_CAPABILITIES) and set telemetry rates with SET_MESSAGE_INTERVAL,
        falling back to REQUEST_DATA_STREAM per stream group (:mod:`gcs.comms.streams`) when
        the vehicle refuses it or never answers it."""
        try:
            await self._ask(mavlink.MAV_CMD_REQUEST_MESSAGE, 148)
        except (ProtocolError, VehicleTimeout):
            try:
                await self._ask(mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)
            except (ProtocolError, VehicleTimeout):
                self.network.emit("capabilities_unknown", self.system, "no AUTOPILOT_VERSION")
        fallback = False
        for msg_id, hz in rates.items():
            try:
                await self._ask(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz)
            except (ProtocolError, VehicleTimeout):
                fallback = True
                break
        if fallback:
            for msg in stream_requests(self.system, self.component, rates):
                self.send(msg)
        self.network.emit(
            "discovered", self.system, "REQUEST_DATA_STREAM" if fallback else "SET_MESSAGE_INTERVAL"
        )
