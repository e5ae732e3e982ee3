"""PARAM microservice, ground side, sans-IO: the whole list, one parameter by name, a set.

Values travel in a float field. ArduPilot casts integers to float; PX4 (and MAVSDK's
ParamServer) copy integer bytes into the float ("bytewise"). :func:`encode` / :func:`decode`
do either, chosen by ``bytewise``. A set is confirmed by the PARAM_VALUE echo carrying the
new value; a vehicle that keeps another value refused it.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import Any

from gcs.comms.dialect import GCS_SYSTEM, mavlink
from gcs.comms.machine import Machine
from gcs.errors import ProtocolError, VehicleTimeout

PARAM_TIMEOUT_S = 1.5
PARAM_RETRIES = 5

_INT_CODES = {
    mavlink.MAV_PARAM_TYPE_UINT8: "<B",
    mavlink.MAV_PARAM_TYPE_INT8: "<b",
    mavlink.MAV_PARAM_TYPE_UINT16: "<H",
    mavlink.MAV_PARAM_TYPE_INT16: "<h",
    mavlink.MAV_PARAM_TYPE_UINT32: "<I",
    mavlink.MAV_PARAM_TYPE_INT32: "<i",
}
REAL32 = mavlink.MAV_PARAM_TYPE_REAL32


def encode(value: float, param_type: int, bytewise: bool) -> float:
    if param_type not in _INT_CODES or not bytewise:
        return float(value)
    raw = struct.pack(_INT_CODES[param_type], int(value)).ljust(4, b"\0")
    return struct.unpack("<f", raw)[0]


def decode(raw: float, param_type: int, bytewise: bool) -> float | int:
    if param_type not in _INT_CODES:
        return raw
    if not bytewise:
        return int(raw)
    data = struct.pack("<f", raw)
    size = struct.calcsize(_INT_CODES[param_type])
    return struct.unpack(_INT_CODES[param_type], data[:size])[0]


@dataclass
class ParamValue:
    name: str
    value: float | int
    type: int
    index: int
    count: int


class _ParamMachine(Machine):
    """What every PARAM transfer knows: the target, the value encoding, the timing."""

    accepts = frozenset({"PARAM_VALUE"})

    def __init__(
        self,
        target_system: int,
        target_component: int = 1,
        *,
        bytewise: bool = False,
        gcs_system: int = GCS_SYSTEM,
        timeout: float = PARAM_TIMEOUT_S,
        retries: int = PARAM_RETRIES,
    ):
        super().__init__()
        self.target_system, self.target_component = target_system, target_component
        self.bytewise, self.gcs_system = bytewise, gcs_system
        self.wait, self.retries = timeout, retries


class _Param(_ParamMachine):
    def __init__(self, name: str, target_system: int, *args: Any, **kw: Any):
        super().__init__(target_system, *args, **kw)
        if not 0 < len(name) <= 16:
            raise ValueError(f"parameter name {name!r} must have 1..16 characters")
        self.name = name
        self.attempts = 0

    def _value(self, msg: Any) -> ParamValue | None:
        if msg.get_srcSystem() != self.target_system or msg.param_id != self.name:
            return None
        value = decode(msg.param_value, msg.param_type, self.bytewise)
        return ParamValue(self.name, value, msg.param_type, msg.param_index, msg.param_count)

    def _send(self, now: float) -> list[Any]:
        self.attempts += 1
        self.deadline = now + self.wait
        return [self._message()]

    def _message(self) -> Any:  # pragma: no cover - abstract
        raise NotImplementedError

    def start(self, now: float) -> list[Any]:
        return self._send(now)


class ParamRead(_Param):
    """PARAM_REQUEST_READ by name -> PARAM_VALUE. ``result`` is a :class:`ParamValue`."""

    def _message(self) -> Any:
        return mavlink.MAVLink_param_request_read_message(
            self.target_system, self.target_component, self.name.encode(), -1
        )

    def handle(self, msg: Any, now: float) -> list[Any]:
        value = None if self.done else self._value(msg)
        return [] if value is None else self._finish(value)

    def timeout(self, now: float) -> list[Any]:
        if self.attempts > self.retries:
            return self._fail(
                VehicleTimeout(f"vehicle {self.target_system}: no value for parameter {self.name}")
            )
        return self._send(now)


class ParamSet(_Param):
    """PARAM_SET -> PARAM_VALUE echo with the new value. ``result`` is a :class:`ParamValue`."""

    def __init__(self, name: str, value: float, target_system: int, *args: Any, **kw: Any):
        self.param_type = kw.pop("param_type", REAL32)
        super().__init__(name, target_system, *args, **kw)
        self.value = value
        self.kept: ParamValue | None = None

    def _message(self) -> Any:
        return mavlink.MAVLink_param_set_message(
            self.target_system, self.target_component, self.name.encode(),
            encode(self.value, self.param_type, self.bytewise), self.param_type,
        )  # fmt: skip

    def _matches(self, got: float | int) -> bool:
        want = self.value
        if self.param_type in _INT_CODES:
            return int(got) == int(want)
        tol = 1e-6 * max(1.0, abs(want))
        return math.isclose(
            float(got), struct.unpack("<f", struct.pack("<f", want))[0], abs_tol=tol
        )

    def handle(self, msg: Any, now: float) -> list[Any]:
        value = None if self.done else self._value(msg)
        if value is None:
            return []
        if self._matches(value.value):
            return self._finish(value)
        self.kept = value  # maybe a stale broadcast; a resend settles it
        return []

    def timeout(self, now: float) -> list[Any]:
        if self.attempts > self.retries:
            if self.kept is not None:
                return self._fail(
                    ProtocolError(
                        f"vehicle {self.target_system} refused {self.name}={self.value}: "
                        f"it keeps {self.kept.value}",
                        "PARAM_REJECTED",
                    )
                )
            return self._fail(
                VehicleTimeout(f"vehicle {self.target_system}: no echo for {self.name} set")
            )
        return self._send(now)


class ParamList(_ParamMachine):
    """PARAM_REQUEST_LIST -> every PARAM_VALUE, by index. Indexes still missing when the
    stream stalls are asked again one by one (PARAM_REQUEST_READ with the index, a batch per
    timeout), so a lossy link ends complete or in VehicleTimeout naming how many arrived.
    ``result`` is ``{name: ParamValue}`` in index order."""

    BATCH = 16  # indexes re-requested per timeout

    def __init__(self, target_system: int, *args: Any, **kw: Any):
        super().__init__(target_system, *args, **kw)
        self.count: int | None = None
        self.values: dict[int, ParamValue] = {}
        self.stalls = 0

    def start(self, now: float) -> list[Any]:
        self.deadline = now + self.wait
        return [
            mavlink.MAVLink_param_request_list_message(self.target_system, self.target_component)
        ]

    def handle(self, msg: Any, now: float) -> list[Any]:
        if self.done or msg.get_srcSystem() != self.target_system:
            return []
        count, index = msg.param_count, msg.param_index
        if not 0 <= index < count:  # an unsolicited echo (index 65535): not part of the list
            return []
        self.count = count
        if index not in self.values:
            value = decode(msg.param_value, msg.param_type, self.bytewise)
            self.values[index] = ParamValue(msg.param_id, value, msg.param_type, index, count)
            self.stalls = 0
            self.deadline = now + self.wait
        if len(self.values) >= count:
            return self._finish({self.values[i].name: self.values[i] for i in sorted(self.values)})
        return []

    def timeout(self, now: float) -> list[Any]:
        self.stalls += 1
        if self.stalls > self.retries:
            have = f"{len(self.values)} of {self.count}" if self.count else "none"
            return self._fail(
                VehicleTimeout(f"vehicle {self.target_system}: parameter list incomplete ({have})")
            )
        self.deadline = now + self.wait
        if self.count is None:
            return self.start(now)
        missing = [i for i in range(self.count) if i not in self.values][: self.BATCH]
        return [
            mavlink.MAVLink_param_request_read_message(
                self.target_system, self.target_component, b"", i
            )
            for i in missing
        ]
