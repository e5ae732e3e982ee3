"""Parameter protocol, vehicle side (sans-IO): PARAM_REQUEST_LIST / _READ / PARAM_SET.

Values travel as floats with the C-cast encoding (ArduPilot's; AUTOPILOT_VERSION advertises
PARAM_ENCODE_C_CAST). A refused PARAM_SET is answered with the unchanged value, which is how
real autopilots say no; an unknown name gets no answer (the GCS times out).
"""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

from sim_vehicle.parameters import ParamTable


def _name(raw) -> str:
    if isinstance(raw, bytes | bytearray):
        raw = raw.decode("ascii", "replace")
    return str(raw).split("\x00", 1)[0]


class ParamServer:
    def __init__(self, table: ParamTable) -> None:
        self.table = table
        self.pending: list[int] = []  # indices still to stream after PARAM_REQUEST_LIST
        self.batch = 30  # PARAM_VALUEs per poll, so a list does not starve telemetry

    def value(self, i: int):
        d = self.table.defs[i]
        return mav.MAVLink_param_value_message(
            d.name.encode(), self.table.values[i], d.ptype, len(self.table), i
        )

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
            self.table.set(name, float(msg.param_value))
            return [self.value(i)]
        return []

    def poll(self) -> list:
        out = [self.value(i) for i in self.pending[: self.batch]]
        del self.pending[: self.batch]
        return out
