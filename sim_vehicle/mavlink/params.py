"""Parameter protocol, vehicle side (sans-IO): PARAM_REQUEST_LIST / _READ / PARAM_SET.

Integer parameters travel as ArduPilot does (C cast: the float holds the value) or, with
`bytewise=True`, as PX4 does (the float's four bytes are the int32); AUTOPILOT_VERSION says
which (PARAM_ENCODE_C_CAST / PARAM_ENCODE_BYTEWISE). A refused PARAM_SET is answered with the
unchanged value, which is how real autopilots say no; an unknown name gets no answer.
"""

from __future__ import annotations

import struct

from pymavlink.dialects.v20 import ardupilotmega as mav

from sim_vehicle.parameters import ParamTable


def _name(raw) -> str:
    if isinstance(raw, bytes | bytearray):
        raw = raw.decode("ascii", "replace")
    return str(raw).split("\x00", 1)[0]


def _int_to_bytes_float(v: float) -> float:
    return struct.unpack("<f", struct.pack("<i", int(v)))[0]


def _bytes_float_to_int(v: float) -> int:
    return struct.unpack("<i", struct.pack("<f", v))[0]


class ParamServer:
    def __init__(self, table: ParamTable, bytewise: bool = False) -> None:
        self.table = table
        self.bytewise = bytewise
        self.pending: list[int] = []  # indices still to stream after PARAM_REQUEST_LIST
        self.batch = 30  # PARAM_VALUEs per poll, so a list does not starve telemetry

    def value(self, i: int):
        d = self.table.defs[i]
        value = self.table.values[i]
        if self.bytewise and d.ptype != mav.MAV_PARAM_TYPE_REAL32:
            value = _int_to_bytes_float(value)
        return mav.MAVLink_param_value_message(d.name.encode(), value, d.ptype, len(self.table), i)

    def handle(self, msg) -> list:
        t = msg.get_type()
        if t == "PARAM_REQUEST_LIST":
            self.pending = list(range(len(self.table)))
            return self.poll()
        if t == "PARAM_REQUEST_READ":
            i = int(msg.param_index)
            if i < 0:
                i = self.table.index.get(_name(msg.param_id), -1)
            return [self.value(i)] if 0 <= i < len(self.table) else []
        if t == "PARAM_SET":
            name = _name(msg.param_id)
            i = self.table.index.get(name)
            if i is None:
                return []
            value = float(msg.param_value)
            if self.bytewise and msg.param_type != mav.MAV_PARAM_TYPE_REAL32:
                value = float(_bytes_float_to_int(value))
            self.table.set(name, value)
            return [self.value(i)]
        return []

    def poll(self) -> list:
        out = [self.value(i) for i in self.pending[: self.batch]]
        del self.pending[: self.batch]
        return out
