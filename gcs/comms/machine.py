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
import time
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


async def drive(
    machine: Machine,
    send: Callable[[Any], None],
    inbox: asyncio.Queue,
    clock: Callable[[], float] = time.monotonic,
) -> Any:
    """Run ``machine`` to its end over a real link: ``send`` puts a message on the wire,
    ``inbox`` yields the decoded messages of the peer. Returns the result or raises the
    machine's error. Never waits past the machine's own deadlines, so it cannot hang."""
    for msg in machine.start(clock()):
        send(msg)
    while not machine.done:
        if machine.deadline is None:
            msg = await inbox.get()
            out = machine.handle(msg, clock())
        else:
            wait = machine.deadline - clock()
            out = None
            if not inbox.empty():  # the common case under load: no timer, no task
                out = machine.handle(inbox.get_nowait(), clock())
            elif wait > 0:
                try:
                    msg = await asyncio.wait_for(inbox.get(), wait)
                except TimeoutError:
                    pass
                else:
                    out = machine.handle(msg, clock())
            if out is None:
                out = machine.timeout(clock())
        for msg in out:
            send(msg)
    if machine.error is not None:
        raise machine.error
    return machine.result
