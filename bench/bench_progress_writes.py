"""The event loop's share of a flight's periodic progress writes (issue 14), old way beside new
in the same run, on a real SQLite file.

Every ``KEEP_S`` (5 s) a flying mission stores each UAV's assignment: its progress and its
sortie queue (the waypoints a restart goes on from). The old way wrote it on the calling
thread (the event loop); the new way (:class:`gcs.service.write_behind.WriteBehind`) hands it
to one writer thread. For ``--vehicles`` UAVs with a queue of ``--points`` waypoints each,
``--rounds`` rounds of one write per UAV: the caller's time per write (what the loop loses),
the writes committed, and the ratio of the two ways.

    .venv/bin/python bench/bench_progress_writes.py [--vehicles 50] [--points 900] [--rounds 10]

Prints figures; nothing is asserted (the machine is shared)."""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from gcs.service.write_behind import WriteBehind
from gcs.store import Store


def payload(uav: int, k: int, points: int) -> dict:
    """An assignment as a flying SortieRun stores it (progress with its queue)."""
    sortie = [[round(1.5 * i, 2), round(0.7 * i + uav, 2)] for i in range(points // 3)]
    queue = {"uav": f"uav{uav}", "home": [0.0, 0.0], "state": "flying", "k": 1, "n": 3,
             "current": sortie, "pending": [sortie, sortie], "lost_work": [], "seqs": [1, 2],
             "flown_m": 10.0 * k, "flight_m": 3.0 * k}  # fmt: skip
    progress = {"fraction": k / 100, "distance_m": 10.0 * k, "eta_s": 600.0 - k, "queue": queue}
    return {"system": uav, "state": "verified", "sent": 300, "total": 300, "progress": progress}


def run(store: Store, mid: int, args: argparse.Namespace, background: bool) -> tuple[list, int]:
    writer = WriteBehind(lambda key, f: store.set_assignment(key[0], key[1], **f))
    caller: list[float] = []
    for k in range(args.rounds):
        for v in range(1, args.vehicles + 1):
            fields = payload(v, k, args.points)
            t = time.perf_counter()
            if background:
                writer.later((mid, f"uav{v}"), fields)
            else:
                store.set_assignment(mid, f"uav{v}", **fields)
            caller.append(time.perf_counter() - t)
        time.sleep(0.2)  # the loop's other work between rounds (5 s in a flight)
    writer.close()
    return caller, writer.writes if background else len(caller)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--vehicles", type=int, default=50)
    p.add_argument("--points", type=int, default=900, help="queued waypoints per UAV")
    p.add_argument("--rounds", type=int, default=10)
    args = p.parse_args()
    figures = {}
    with tempfile.TemporaryDirectory() as tmp:
        store = Store(f"sqlite:///{Path(tmp) / 'gcs.db'}")
        mid = store.create_mission("bench", {"regions": []}, {})["id"]
        for name, background in (("on the loop (old)", False), ("write-behind (new)", True)):
            caller, writes = run(store, mid, args, background)
            ms = [1000 * c for c in caller]
            figures[name] = statistics.mean(ms)
            print(f"{name}: caller {statistics.mean(ms):.3f} ms/write mean, "
                  f"p95 {sorted(ms)[int(0.95 * len(ms))]:.3f}, max {max(ms):.2f}; "
                  f"{writes} of {len(ms)} writes committed")  # fmt: skip
        store.close()
    old, new = figures.values()
    print(f"loop time per periodic write, new / old: {new / old:.4f} "
          f"({args.vehicles} UAVs every 5 s: {old * args.vehicles / 5:.0f} -> "
          f"{new * args.vehicles / 5:.1f} ms of loop per second)")  # fmt: skip


if __name__ == "__main__":
    main()
