"""Command protocol, vehicle side (sans-IO): exactly one COMMAND_ACK per COMMAND_LONG/INT.

A re-send (confirmation > 0) of a command we already executed - same sender, command and
parameters, within DUPLICATE_WINDOW s - is answered with the same result again, not executed
twice. Unknown commands get MAV_RESULT_UNSUPPORTED. Commands that answer with data
(REQUEST_MESSAGE, GET_HOME_POSITION, ...) send the ACK first, then the message.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mav

M = mav
log = logging.getLogger(__name__)
DUPLICATE_WINDOW = 5.0  # s (wall)


@dataclass(frozen=True)
class Command:
    """A COMMAND_LONG or COMMAND_INT in one shape. For COMMAND_INT, lat/lon are degrees."""

    command: int
    p1: float
    p2: float
    p3: float
    p4: float
    p5: float  # COMMAND_LONG param5 / COMMAND_INT x as degrees
    p6: float
    p7: float
    frame: int | None  # None for COMMAND_LONG
    confirmation: int = 0

    @classmethod
    def from_msg(cls, m) -> Command:
        if m.get_type() == "COMMAND_INT":
            return cls(
                m.command, m.param1, m.param2, m.param3, m.param4,
                m.x / 1e7, m.y / 1e7, m.z, m.frame,
            )  # fmt: skip
        return cls(
            m.command, m.param1, m.param2, m.param3, m.param4,
            m.param5, m.param6, m.param7, None, m.confirmation,
        )  # fmt: skip

    def key_params(self) -> tuple:
        return tuple(
            None if isinstance(v, float) and math.isnan(v) else v
            for v in (self.p1, self.p2, self.p3, self.p4, self.p5, self.p6, self.p7, self.frame)
        )


class CommandServer:
    """Dispatches commands to `handlers`: {MAV_CMD: fn(Command) -> (result, [followups])}."""

    def __init__(self, handlers: dict) -> None:
        self.handlers = handlers
        self.last: dict[tuple[int, int, int], tuple[tuple, int, float]] = {}
        self.executed = 0  # commands run (not counting answered duplicates), for tests

    def handle(self, msg, wall: float) -> list:
        cmd = Command.from_msg(msg)
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        key = (src[0], src[1], cmd.command)
        params = cmd.key_params()
        prev = self.last.get(key)
        if (
            cmd.confirmation > 0
            and prev is not None
            and prev[0] == params
            and wall - prev[2] <= DUPLICATE_WINDOW
        ):
            return [self._ack(cmd.command, prev[1], src)]
        fn = self.handlers.get(cmd.command)
        followups: list = []
        if fn is None:
            result = M.MAV_RESULT_UNSUPPORTED
        else:
            try:
                result, followups = fn(cmd)
            except Exception:  # a bug in one handler must not take the vehicle down
                log.exception("command %d failed", cmd.command)
                result, followups = M.MAV_RESULT_FAILED, []
            self.executed += 1
        self.last[key] = (params, result, wall)
        return [self._ack(cmd.command, result, src), *followups]

    @staticmethod
    def _ack(command: int, result: int, src: tuple[int, int]):
        return M.MAVLink_command_ack_message(command, result, 0, 0, src[0], src[1])
