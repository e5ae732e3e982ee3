from __future__ import annotations

import asyncio

import pytest


@pytest.fixture
def run():
    """Run a coroutine on a fresh event loop, bounded so that no test can hang."""

    def _run(coro, timeout: float = 60.0):
        async def bounded():
            return await asyncio.wait_for(coro, timeout)

        return asyncio.run(bounded())

    return _run
