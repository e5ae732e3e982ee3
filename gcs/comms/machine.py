"""The shape every sans-IO protocol state machine shares, and the one asyncio driver.

A machine never touches a socket or a clock. It is told what happened and answers with the
messages to send; between calls it exposes ``deadline`` (the monotonic time, in seconds, at
which ``timeout`` must be called if nothing else arrives) and, once finished, ``done`` with
either ``result`` or ``error`` (a :class:`gcs.errors.GCSError`).

    out = m.start(now)          # messages to send first
    out = m.handle(msg, now)    # a decoded message from the peer arrived
    out = m.timeout(now)        # the deadline passed
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Any

from gcs.errors import GCSError


class Machine:
    """Base class: bookkeeping of ``deadline`` / ``done`` / ``result`` / ``error``."""

    #: message types (MAVLink names) the machine wants to see; the driver filters on them
    accepts: frozenset[str] = frozenset()

    def __init__(self) -> None:
        self.deadline: float | None = None
        self.done = False
        self.result: Any = None
        self.error: GCSError | None = None

    def start(self, now: float) -> list[Any]:  # pragma: no cover - abstract
        raise NotImplementedError

    def handle(self, msg: Any, now: float) -> list[Any]:  # pragma: no cover - abstract
        raise NotImplementedError

    def timeout(self, now: float) -> list[Any]:  # pragma: no cover - abstract
        raise NotImplementedError

    def _finish(self, result: Any = None) -> list[Any]:
        self.done, self.result, self.deadline = True, result, None
        return []

    def _fail(self, error: GCSError) -> list[Any]:
        self.done, self.error, self.deadline = True, error, None
        return []


class Runner:
    """Runs a machine over a real link, driven by callbacks: ``feed`` each decoded message of
    the peer as it arrives (from the link's receive callback), one loop timer for the
    deadline. No task or queue per message, which matters for 1000-item transfers where
    every item is a round trip. ``await runner.run()`` returns the result or raises the
    machine's error; it cannot hang, since every machine bounds its own deadlines."""

    def __init__(self, machine: Machine, send: Callable[[Any], None]):
        self.machine, self.send = machine, send
        self.loop = asyncio.get_running_loop()
        self.future: asyncio.Future = self.loop.create_future()
        self._timer: asyncio.TimerHandle | None = None
        self._timer_at: float | None = None

    def feed(self, msg: Any) -> None:
        if not self.future.done():
            self._after(self.machine.handle, msg)

    def _on_timer(self) -> None:
        self._timer = self._timer_at = None
        if self.future.done():
            return
        deadline = self.machine.deadline
        if deadline is not None and deadline > self.loop.time():
            self._arm(deadline)  # the deadline moved on since this timer was set
            return
        self._after(self.machine.timeout)

    def _after(self, step: Callable[..., list[Any]], *args: Any) -> None:
        try:
            for out in step(*args, self.loop.time()):
                self.send(out)
        except Exception as exc:  # a broken link: end the operation, do not lose the error
            self._cancel_timer()
            self.future.set_exception(exc)
            return
        m = self.machine
        if m.done:
            self._cancel_timer()
            if m.error is not None:
                self.future.set_exception(m.error)
            else:
                self.future.set_result(m.result)
        elif m.deadline is None:
            self._cancel_timer()
        elif self._timer_at is None or m.deadline < self._timer_at:
            self._cancel_timer()
            self._arm(m.deadline)
        # a later deadline keeps the armed timer, which re-arms itself when it fires: one
        # timer per stall instead of one per message

    def _arm(self, deadline: float) -> None:
        self._timer_at = deadline
        self._timer = self.loop.call_at(deadline, self._on_timer)

    def _cancel_timer(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
        self._timer = self._timer_at = None

    async def run(self) -> Any:
        self._after(self.machine.start)
        try:
            return await self.future
        finally:
            self._cancel_timer()
