"""A minimal vehicle on a real socket: heartbeat, AUTOPILOT_VERSION, the mission store of
:mod:`gcs.comms.mission_vehicle`, COMMAND_ACK and a parameter table. It is the vehicle-side
peer of the comms tests and benchmarks (the flying emulator is ``sim_vehicle``)."""

from __future__ import annotations

import asyncio
import contextlib
import time
from typing import Any

from gcs.comms.dialect import mavlink, new_codec
from gcs.comms.mission_vehicle import MissionServer
from gcs.comms.params import REAL32, decode, encode

AUTOPILOTS = {
    "ardupilot": mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
    "px4": mavlink.MAV_AUTOPILOT_PX4,
    "generic": mavlink.MAV_AUTOPILOT_GENERIC,
}


class _Proto(asyncio.DatagramProtocol):
    def __init__(self, peer: PeerVehicle):
        self.peer = peer

    def datagram_received(self, data: bytes, addr: Any) -> None:
        self.peer._received(data)

    def error_received(self, exc: Exception) -> None:
        pass


class PeerVehicle:
    """``udpout`` to ``target``. ``command_results`` maps MAV_CMD -> MAV_RESULT (default
    ACCEPTED); ``in_progress`` lists commands acked IN_PROGRESS first; ``silent`` stops all
    sending (a dead link) while True."""

    def __init__(
        self,
        target: tuple[str, int],
        system: int = 1,
        flavour: str = "ardupilot",
        mission: MissionServer | None = None,
        params: dict[str, tuple[float, int]] | None = None,
    ):
        self.target, self.system, self.flavour = target, system, flavour
        self.codec = new_codec(system, 1)
        self.mission = mission or MissionServer()
        self.params = dict(params or {"WPNAV_SPEED": (500.0, REAL32)})
        self.command_results: dict[int, int] = {}
        self.in_progress: set[int] = set()
        self.commands: list[Any] = []
        self.silent = False
        self.received: list[Any] = []
        self._sock: Any = None
        self._tasks: list[asyncio.Task] = []

    async def start(self) -> PeerVehicle:
        loop = asyncio.get_running_loop()
        self._sock, _ = await loop.create_datagram_endpoint(
            lambda: _Proto(self), remote_addr=self.target
        )
        self._tasks = [asyncio.create_task(self._heartbeat()), asyncio.create_task(self._timer())]
        return self

    def send(self, msg: Any) -> None:
        if self.silent or self._sock is None:
            return
        self._sock.sendto(msg.pack(self.codec))
        self.codec.seq = (self.codec.seq + 1) % 256

    async def _heartbeat(self) -> None:
        while True:
            self.send(
                mavlink.MAVLink_heartbeat_message(
                    mavlink.MAV_TYPE_QUADROTOR,
                    AUTOPILOTS[self.flavour],
                    0,
                    0,
                    mavlink.MAV_STATE_STANDBY,
                    3,
                )
            )
            await asyncio.sleep(0.5)

    async def _timer(self) -> None:
        while True:
            await asyncio.sleep(0.02)
            d = self.mission.deadline
            if d is not None and d <= time.monotonic():
                for out in self.mission.timeout(time.monotonic()):
                    self.send(out)

    def _received(self, data: bytes) -> None:
        for msg in self.codec.parse_buffer(data) or []:
            if getattr(msg, "target_system", self.system) not in (0, self.system):
                continue
            self.received.append(msg)
            for out in self.handle(msg):
                self.send(out)

    def handle(self, msg: Any) -> list[Any]:
        kind = msg.get_type()
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if kind.startswith("MISSION_"):
            return self.mission.handle(msg, time.monotonic())
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            self.commands.append(msg)
            out = []
            if msg.command in self.in_progress:
                out.append(self._ack(msg.command, mavlink.MAV_RESULT_IN_PROGRESS, src, 50))
            result = self.command_results.get(msg.command, mavlink.MAV_RESULT_ACCEPTED)
            out.append(self._ack(msg.command, result, src))
            if msg.command == mavlink.MAV_CMD_REQUEST_MESSAGE and int(msg.param1) == 148:
                out.append(self.autopilot_version())
            return out
        if kind == "PARAM_REQUEST_READ":
            return [self._param_value(msg.param_id)] if msg.param_id in self.params else []
        if kind == "PARAM_SET" and msg.param_id in self.params:
            _, ptype = self.params[msg.param_id]
            value = decode(msg.param_value, ptype, self.flavour == "px4")
            self.params[msg.param_id] = (value, ptype)
            return [self._param_value(msg.param_id)]
        return []

    def _ack(self, command: int, result: int, src: tuple[int, int], progress: int = 0) -> Any:
        return mavlink.MAVLink_command_ack_message(command, result, progress, 0, *src)

    def _param_value(self, name: str) -> Any:
        value, ptype = self.params[name]
        index = list(self.params).index(name)
        raw = encode(value, ptype, self.flavour == "px4")
        return mavlink.MAVLink_param_value_message(
            name.encode(), raw, ptype, len(self.params), index
        )

    def autopilot_version(self) -> Any:
        caps = (
            mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
            | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
            | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
            | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
            | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
        )
        return mavlink.MAVLink_autopilot_version_message(
            caps, 0, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, self.system, [0] * 18
        )

    async def close(self) -> None:
        for task in self._tasks:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
        if self._sock is not None:
            self._sock.close()
