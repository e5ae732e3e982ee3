"""Latest-wins writes of per-key records off the event loop.

A flying mission stores each UAV's assignment (its progress and sortie queue, what a restart
goes on from) every few seconds. One such write is a SQLite transaction of a few kilobytes of
JSON: 10-25 ms here, so 50 vehicles every 5 s took a fifth of the event loop that also
carries their telemetry. :meth:`WriteBehind.later` hands the snapshot to one writer thread and
returns at once; a key written again before the thread got to it is written once, with the
latest value; a value equal to the last one handed over is not written again.
:meth:`WriteBehind.now` writes on the caller's thread (the changes an API answer or a restart
must find committed) and supersedes whatever older value of that key is still waiting.

Order: every call takes a sequence number on the caller's thread; a value is committed only if
no later value of its key was committed before it, so a slow background write can never
overwrite a newer synchronous one."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Hashable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

log = logging.getLogger(__name__)


class WriteBehind:
    """``write(key, value)`` run by one background thread (:meth:`later`) or by the caller
    (:meth:`now`); ``value`` must not be changed by the caller after it is handed over (give a
    copy)."""

    def __init__(self, write: Callable[[Hashable, Any], None], name: str = "store-writer"):
        self._write = write
        self._pool = ThreadPoolExecutor(1, thread_name_prefix=name)
        self._state = threading.Lock()  # guards the tables below, held briefly
        self._writing = threading.Lock()  # one write at a time, with its sequence check
        self._seq = 0
        self._pending: dict[Hashable, tuple[int, Any]] = {}
        self._committed: dict[Hashable, int] = {}  # key -> sequence number last written
        self._last: dict[Hashable, Any] = {}  # key -> last value handed over
        self.writes = 0  # committed writes (figures and tests)
        self.skipped = 0  # values equal to the last one, or superseded before written
        self._closed = False

    def later(self, key: Hashable, value: Any) -> None:
        """Write ``value`` for ``key`` soon, in the writer thread; returns at once (after
        :meth:`close`, written on this thread)."""
        if self._closed:
            self.now(key, value)
            return
        with self._state:
            if key in self._last and self._last[key] == value:
                self.skipped += 1
                return
            self._last[key] = value
            self._seq += 1
            queued = key in self._pending
            self.skipped += queued  # the value it replaces is never written
            self._pending[key] = (self._seq, value)
        if not queued:
            self._pool.submit(self._drain, key)

    def now(self, key: Hashable, value: Any) -> None:
        """Write ``value`` for ``key`` on this thread, committed on return (the write's own
        errors are raised here); an older value still waiting is dropped."""
        with self._state:
            self._seq += 1
            seq = self._seq
            if self._pending.pop(key, None) is not None:
                self.skipped += 1
            self._last[key] = value
        with self._writing:
            self._write(key, value)
            self._done(key, seq)

    def flush(self, timeout: float | None = None) -> None:
        """Wait until every value handed over before this call is written."""
        self._pool.submit(lambda: None).result(timeout)

    def close(self) -> None:
        """Write what is waiting, then stop the thread."""
        self._closed = True
        self._pool.shutdown(wait=True)

    def _drain(self, key: Hashable) -> None:
        with self._state:
            item = self._pending.pop(key, None)
        if item is None:  # superseded by a synchronous write
            return
        seq, value = item
        with self._writing:
            if self._committed.get(key, 0) >= seq:
                self.skipped += 1
                return
            try:
                self._write(key, value)
            except Exception as exc:  # a full disk: the next write catches up; the thread goes on
                log.warning("write of %r not stored: %s: %s", key, type(exc).__name__, exc)
                with self._state:
                    self._last.pop(key, None)  # so that the same value is tried again
                return
            self._done(key, seq)

    def _done(self, key: Hashable, seq: int) -> None:
        with self._state:
            self._committed[key] = max(self._committed.get(key, 0), seq)
            self.writes += 1
