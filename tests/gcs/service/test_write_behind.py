"""WriteBehind: latest-wins background writes that never overwrite a newer synchronous one,
with a real SQLite store and with a slow writer that lets the races happen on purpose."""

from __future__ import annotations

import threading
import time

from gcs.service.write_behind import WriteBehind
from gcs.store import Store


class SlowLog:
    """A write that records (key, value) in commit order, held while ``gate`` is clear."""

    def __init__(self) -> None:
        self.done: list[tuple[str, int]] = []
        self.gate = threading.Event()
        self.gate.set()
        self.started = threading.Event()
        self.fail_next = False

    def __call__(self, key, value) -> None:
        self.started.set()
        self.gate.wait(10)
        if self.fail_next:
            self.fail_next = False
            raise OSError("disk full")
        self.done.append((key, value))


def test_latest_value_wins_and_equal_values_are_not_written_again():
    log = SlowLog()
    w = WriteBehind(log)
    log.gate.clear()
    w.later("a", 1)  # taken by the thread, held at the gate
    assert log.started.wait(10)
    for v in (2, 3, 4):  # while it writes: coalesced into one write of the latest
        w.later("a", v)
    w.later("b", 1)
    log.gate.set()
    w.flush(10)
    assert log.done == [("a", 1), ("a", 4), ("b", 1)]
    w.later("a", 4)  # the same as the last one: nothing to write
    w.flush(10)
    assert len(log.done) == 3 and w.skipped >= 3
    w.close()


def test_a_synchronous_write_is_never_overwritten_by_an_older_background_one():
    log = SlowLog()
    w = WriteBehind(log)
    log.gate.clear()
    w.later("x", 0)  # the thread is busy with this one
    assert log.started.wait(10)
    w.later("a", 1)  # waiting behind it
    t = threading.Thread(target=w.now, args=("a", 2))  # newer, written on its own thread
    t.start()
    time.sleep(0.1)
    log.gate.set()
    t.join(10)
    w.flush(10)
    assert [v for k, v in log.done if k == "a"] == [2]  # 1 was superseded, never written
    w.close()


def test_a_failed_write_is_tried_again_by_the_next_and_close_writes_what_waits():
    log = SlowLog()
    w = WriteBehind(log)
    log.fail_next = True
    w.later("a", 1)
    w.flush(10)
    assert log.done == []
    w.later("a", 1)  # the same value again: it was not stored, so it is written
    w.flush(10)
    assert log.done == [("a", 1)]
    log.gate.clear()
    w.later("a", 2)
    threading.Timer(0.2, log.gate.set).start()
    w.close()  # waits for it
    assert log.done[-1] == ("a", 2)
    w.later("a", 3)  # after close: written on the caller's thread
    assert log.done[-1] == ("a", 3)


def test_with_a_real_sqlite_store_the_last_value_is_what_a_reader_finds(tmp_path):
    store = Store(f"sqlite:///{tmp_path / 'g.db'}")
    mid = store.create_mission("m", {"regions": []}, {})["id"]

    def write(key, fields):
        store.set_assignment(key[0], key[1], **fields)

    w = WriteBehind(write)
    for k in range(50):
        w.later((mid, "uav1"), {"system": 1, "sent": k, "total": 49})
    w.now((mid, "uav2"), {"system": 2, "sent": 7, "total": 7})
    w.close()
    rows = {a["uav"]: a for a in store.list_assignments(mid)}
    assert rows["uav1"]["sent"] == 49 and rows["uav2"]["sent"] == 7
    assert w.writes < 50  # coalesced: not one transaction per call
    store.close()
