"""Fixtures shared by the ground-station tests: a bounded event loop, free UDP ports and
emulated vehicles (``sim-vehicle`` subprocesses, stopped by the fixture)."""

from __future__ import annotations

import asyncio

import pytest

from tests.procs import start_emulator, stop


@pytest.fixture
def run():
    """Run a coroutine on a fresh event loop, bounded so that no test can hang."""

    def _run(coro, timeout: float = 60.0):
        async def bounded():
            return await asyncio.wait_for(coro, timeout)

        return asyncio.run(bounded())

    return _run


@pytest.fixture
def emulator():
    """``start(port, count, autopilot, sysid_start=1, speedup=None, home_alt=650)`` launches
    emulated vehicles sending to 127.0.0.1:port; all are terminated after the test."""
    procs = []

    def start(
        port: int,
        count: int,
        autopilot: str,
        sysid_start: int = 1,
        speedup: float | None = None,
        home_alt: float = 650.0,
    ):
        proc = start_emulator(
            port, count, (40.4168, -3.7038, home_alt), autopilot, speedup,
            ("--sysid-start", str(sysid_start)),
        )  # fmt: skip
        procs.append(proc)
        return proc

    yield start
    for proc in procs:
        stop(proc)
