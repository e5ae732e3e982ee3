"""COMMAND microservice, ground side, sans-IO: COMMAND_LONG / COMMAND_INT with COMMAND_ACK.

A lost command or ack is resent after ``timeout`` seconds, at most ``retries`` times, with
``confirmation`` counting the resends (COMMAND_LONG only; COMMAND_INT has no such field). An
IN_PROGRESS ack stops the resends and waits up to ``in_progress_timeout`` for the final ack.
Results are reported by their MAV_RESULT name.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from gcs.comms.dialect import GCS_SYSTEM, enum_name, mavlink
from gcs.comms.machine import Machine
from gcs.errors import ProtocolError, VehicleTimeout

COMMAND_TIMEOUT_S = 1.5
COMMAND_RETRIES = 5
IN_PROGRESS_TIMEOUT_S = 30.0


def command_name(command: int) -> str:
    return enum_name("MAV_CMD", command)


@dataclass
class CommandResult:
    command: str
    result: str  # MAV_RESULT name, always MAV_RESULT_ACCEPTED for a finished machine
    attempts: int
    progress: int | None = None  # last IN_PROGRESS percentage seen
    result_param2: int = 0


class Command(Machine):
    """One command to one component. ``params`` are param1..param7; for COMMAND_INT
    (``frame`` given) params 5 and 6 are x/y as int (degE7 for global frames), 7 is z."""

    accepts = frozenset({"COMMAND_ACK"})

    def __init__(
        self,
        command: int,
        params: Sequence[float] = (),
        target_system: int = 1,
        target_component: int = 1,
        *,
        frame: int | None = None,
        gcs_system: int = GCS_SYSTEM,
        timeout: float = COMMAND_TIMEOUT_S,
        retries: int = COMMAND_RETRIES,
        in_progress_timeout: float = IN_PROGRESS_TIMEOUT_S,
    ):
        super().__init__()
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        if len(p) != 7:
            raise ValueError("a command has at most 7 parameters")
        self.command, self.params, self.frame = command, p, frame
        self.target_system, self.target_component = target_system, target_component
        self.gcs_system = gcs_system
        self.wait, self.retries, self.in_progress_timeout = timeout, retries, in_progress_timeout
        self.attempts = 0
        self.in_progress = False
        self.progress: int | None = None
        self.name = command_name(command)

    def _message(self) -> Any:
        if self.frame is None:
            return mavlink.MAVLink_command_long_message(
                self.target_system, self.target_component, self.command,
                min(self.attempts, 255), *self.params,
            )  # fmt: skip
        p = self.params
        return mavlink.MAVLink_command_int_message(
            self.target_system, self.target_component, self.frame, self.command, 0, 0,
            p[0], p[1], p[2], p[3], int(p[4]), int(p[5]), p[6],
        )  # fmt: skip

    def _send(self, now: float) -> list[Any]:
        msg = self._message()
        self.attempts += 1
        self.deadline = now + self.wait
        return [msg]

    def start(self, now: float) -> list[Any]:
        return self._send(now)

    def handle(self, msg: Any, now: float) -> list[Any]:
        if (
            self.done
            or msg.get_type() != "COMMAND_ACK"
            or msg.command != self.command
            or msg.get_srcSystem() != self.target_system
            or getattr(msg, "target_system", 0) not in (0, self.gcs_system)
        ):
            return []
        if msg.result == mavlink.MAV_RESULT_IN_PROGRESS:
            self.in_progress = True
            self.progress = msg.progress
            self.deadline = now + self.in_progress_timeout
            return []
        name = enum_name("MAV_RESULT", msg.result)
        if msg.result == mavlink.MAV_RESULT_ACCEPTED:
            return self._finish(
                CommandResult(self.name, name, self.attempts, self.progress, msg.result_param2)
            )
        return self._fail(
            ProtocolError(f"vehicle {self.target_system} refused {self.name}: {name}", name)
        )

    def timeout(self, now: float) -> list[Any]:
        if self.in_progress:
            return self._fail(
                VehicleTimeout(
                    f"vehicle {self.target_system}: {self.name} stayed in progress "
                    f"for {self.in_progress_timeout:.0f} s without a final result"
                )
            )
        if self.attempts > self.retries:
            return self._fail(
                VehicleTimeout(
                    f"vehicle {self.target_system}: no COMMAND_ACK for {self.name} after "
                    f"{self.attempts} attempts"
                )
            )
        return self._send(now)
