"""Soak: a real ``gcs serve`` (subprocess, temp data dir, loopback) with N emulated vehicles
(one ``sim-vehicle`` process) flying small missions back to back in L lanes (each lane: plan ->
upload -> start -> completed, again), WebSocket clients connecting and leaving in a loop, one
client that connects and never reads, and ``kill -9`` of the service in the middle followed by
a restart on the same data directory and ports (issue 14). Bounded by ``--seconds``.

Every ``--every`` s one line: the service's RSS (MB) and open files, WS connect cycles,
telemetry latency (server time of the WS message minus the vehicle's ``stamp``: p50 / p95 ms
over the interval), missions completed. At the end: missions acknowledged (201 on create,
202 on upload/start) against what the restarted service has (every acknowledged id found,
and its status at least as far as acknowledged), and the first/last RSS and open files.

    .venv/bin/python bench/bench_soak.py [--seconds 120] [--vehicles 50] [--lanes 10]
                                         [--speedup 10] [--every 10] [--signing] [--no-kill]
                                         [--settle 30] [--keep]

No assert on timing; exit 1 only if an acknowledged mission is missing after the restart.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path

import httpx
from websockets.sync.client import connect

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from tests.gcs.api.helpers import HOME

TOKEN = "soak-token-0123456789"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
READY = "GCS ready: "
ORDER = ["planned", "uploading", "uploaded", "flying", "completed"]


def free(kind: int) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Service:
    """``gcs serve`` on fixed ports and data dir, restartable after a kill -9."""

    def __init__(self, data: Path, extra: list[str], log: Path | None = None):
        self.data, self.extra, self.log = data, extra, log
        self.http, self.link = free(socket.SOCK_STREAM), free(socket.SOCK_DGRAM)
        self.base = f"http://127.0.0.1:{self.http}"
        self.proc: subprocess.Popen | None = None

    def start(self) -> None:
        # the lanes all call from 127.0.0.1: the per-client limit of planning and upload calls
        # (10 at once, 30 a minute) is for a hostile client, not for a fleet's own scripts
        env = {k: v for k, v in os.environ.items() if not k.startswith("GCS_")} | {
            "GCS_TOKEN": TOKEN,
            "GCS_RATE_BURST": "1000",
            "GCS_RATE_PER_MIN": "6000",
        }
        cmd = [sys.executable, "-m", "gcs", "serve", "--host", "127.0.0.1",
               "--port", str(self.http), "--link", f"udpin:127.0.0.1:{self.link}",
               "--data-dir", str(self.data), *self.extra]  # fmt: skip
        self.proc = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env
        )
        end = time.monotonic() + 90
        for line in self.proc.stdout:  # type: ignore[union-attr]
            if READY in line or time.monotonic() > end:
                break
        threading.Thread(target=self._drain, daemon=True).start()

    def _drain(self) -> None:
        """The service's output: read (it must not block on a full pipe), kept with --keep."""
        out = self.log.open("a") if self.log is not None else None
        for line in self.proc.stdout:  # type: ignore[union-attr]
            if out is not None:
                out.write(line)
                out.flush()

    def kill9(self) -> None:
        assert self.proc is not None
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait()

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                self.proc.kill()

    def figures(self) -> tuple[float, int]:
        """(RSS MB, open files) of the running service."""
        try:
            pid = self.proc.pid  # type: ignore[union-attr]
            rss = next(
                int(x.split()[1])
                for x in Path(f"/proc/{pid}/status").read_text().splitlines()
                if x.startswith("VmRSS")
            )
            return rss / 1024, len(os.listdir(f"/proc/{pid}/fd"))
        except (OSError, StopIteration, AttributeError):
            return float("nan"), -1


class Shared:
    def __init__(self) -> None:
        self.stop = threading.Event()
        self.lock = threading.Lock()
        self.acked: dict[int, str] = {}  # mission id -> furthest status acknowledged
        self.completed = 0
        self.failed = 0
        self.ws_cycles = 0
        self.ws_errors = 0
        self.latency: list[float] = []
        self.errors = 0  # lane calls without an answer
        self.refused: Counter = Counter()  # (verb, status, detail) of the calls not accepted

    def ack(self, mid: int, status: str) -> None:
        with self.lock:
            self.acked[mid] = status


def scenario(lane: int, uavs: int) -> dict:
    """A 20 m square north of lane ``lane``'s vehicles, lane width 8 m, origin at HOME."""
    x0 = 5.0 * uavs * lane
    starts = [{"id": f"l{lane}u{k}", "start": [x0 + 5.0 * k, 0.0]} for k in range(uavs)]
    return {
        "lane_width": 8, "origin": {"lat": HOME[0], "lon": HOME[1], "alt": HOME[2]},
        "uavs": starts,
        "regions": [{"id": "A", "polygon": [[x0, 20], [x0 + 20, 20], [x0 + 20, 40], [x0, 40]]}],
    }  # fmt: skip


def lane_loop(svc: Service, sh: Shared, lane: int, uavs: int) -> None:
    """Plan, upload, start, wait completed, again. After a call without an answer (the service
    killed) the lane goes on with the mission it had, as an operator would: it follows it if it
    still flies, starts it if it is uploaded, uploads it again if it is planned or failed (at
    most 3 times), and plans a new one only once it has ended. (Starting over with a new
    mission left the old ones owning their vehicles: uploaded, never started.)"""
    mid: int | None = None
    tries = 0
    with httpx.Client(headers=AUTH, timeout=30) as c:
        while not sh.stop.is_set():
            try:
                status = None
                if mid is not None:
                    status = c.get(f"{svc.base}/api/missions/{mid}").json()["status"]
                if status in (None, "completed", "aborted") or tries >= 3:
                    body = {"name": f"lane{lane}", "scenario": scenario(lane, uavs)}
                    r = c.post(f"{svc.base}/api/missions", json=body)
                    if r.status_code != 201:
                        with sh.lock:
                            sh.refused[("create", r.status_code, r.text[:90])] += 1
                        time.sleep(1)
                        continue
                    mid, status, tries = r.json()["id"], "planned", 0
                    sh.ack(mid, "planned")
                if status in ("planned", "failed"):
                    tries += 1
                    if not _advance(c, svc, sh, mid, "upload", "uploaded", 60):
                        continue
                    status = "uploaded"
                if status == "uploaded":
                    if not _advance(c, svc, sh, mid, "start", "completed", 300):
                        continue
                elif not _follow(c, svc, sh, mid, "completed", 300):  # uploading, flying...
                    continue
                with sh.lock:
                    sh.completed += 1
                mid = None
            except httpx.HTTPError:
                with sh.lock:
                    sh.errors += 1
                time.sleep(1)


def _advance(c: httpx.Client, svc: Service, sh: Shared, mid: int, verb: str, want: str,
             timeout: float) -> bool:  # fmt: skip
    body = {} if verb == "upload" else None
    r = c.post(f"{svc.base}/api/missions/{mid}/{verb}", json=body)
    for _ in range(10):  # the concurrency cap (2 plannings/uploads at once): the same call again
        if r.status_code != 429 or sh.stop.is_set():
            break
        time.sleep(float(r.headers.get("retry-after", "1")))
        r = c.post(f"{svc.base}/api/missions/{mid}/{verb}", json=body)
    if r.status_code != 202:
        try:
            detail = str(r.json().get("detail"))[:90]
        except ValueError:
            detail = r.text[:90]
        with sh.lock:
            sh.refused[(verb, r.status_code, detail)] += 1
        time.sleep(1)
        return False
    sh.ack(mid, "uploading" if verb == "upload" else "flying")
    return _follow(c, svc, sh, mid, want, timeout, verb)


def _follow(c: httpx.Client, svc: Service, sh: Shared, mid: int, want: str, timeout: float,
            verb: str = "follow") -> bool:  # fmt: skip
    """Wait for mission ``mid`` to reach ``want`` (False when it failed, was aborted, or did
    not get there within ``timeout`` s)."""
    end = time.monotonic() + timeout
    while not sh.stop.is_set() and time.monotonic() < end:
        m = c.get(f"{svc.base}/api/missions/{mid}").json()
        st = m["status"]
        if st == want:
            sh.ack(mid, want)
            return True
        if st in ("failed", "aborted"):
            with sh.lock:
                sh.failed += 1
                sh.refused[(f"{verb} ended {st}", 0, str(m.get("error"))[:90])] += 1
            return False
        time.sleep(0.5)
    return False


def ws_churn(svc: Service, sh: Shared) -> None:
    ws = svc.base.replace("http", "ws") + f"/api/ws?token={TOKEN}"
    while not sh.stop.is_set():
        try:
            with connect(ws, open_timeout=10, close_timeout=2) as conn:
                json.loads(conn.recv(timeout=10))  # the hello
            with sh.lock:
                sh.ws_cycles += 1
        except Exception:
            with sh.lock:
                sh.ws_errors += 1
            time.sleep(0.5)


def ws_latency(svc: Service, sh: Shared) -> None:
    ws = svc.base.replace("http", "ws") + f"/api/ws?token={TOKEN}"
    while not sh.stop.is_set():
        try:
            with connect(ws, open_timeout=10, max_size=None) as conn:
                while not sh.stop.is_set():
                    m = json.loads(conn.recv(timeout=10))
                    if m.get("type") == "telemetry":
                        now = time.time()
                        with sh.lock:
                            sh.latency += [
                                now - v["stamp"] for v in m["vehicles"] if v.get("stamp")
                            ]
        except Exception:
            time.sleep(0.5)


def never_reads(svc: Service, sh: Shared) -> None:
    """A WebSocket handshake, then nothing read, ever (reconnects after a restart)."""
    while not sh.stop.is_set():
        try:
            s = socket.create_connection(("127.0.0.1", svc.http), timeout=5)
            s.sendall(
                f"GET /api/ws?token={TOKEN} HTTP/1.1\r\nHost: 127.0.0.1:{svc.http}\r\n"
                "Upgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Version: 13\r\n"
                "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\r\n".encode()
            )
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
            while not sh.stop.wait(1.0):
                try:
                    s.send(b"")  # still connected?
                except OSError:
                    break
            s.close()
        except OSError:
            time.sleep(1)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=120.0)
    ap.add_argument("--vehicles", type=int, default=50)
    ap.add_argument("--lanes", type=int, default=10)
    ap.add_argument("--speedup", type=float, default=10.0)
    ap.add_argument("--every", type=float, default=10.0)
    ap.add_argument("--no-kill", action="store_true", help="no kill -9 and restart")
    ap.add_argument("--ws-clients", type=int, default=4)
    ap.add_argument(
        "--settle",
        type=float,
        default=30.0,
        help="s after the run for the missions still going to end by themselves",
    )
    ap.add_argument("--signing", action="store_true", help="MAVLink signing required")
    ap.add_argument(
        "--keep",
        action="store_true",
        help="keep the data dir (and the service's output in serve.log there)",
    )
    a = ap.parse_args()
    keep = a.keep
    data = Path(tempfile.mkdtemp(prefix="soak-"))
    extra, sim_extra = [], []
    if a.signing:
        key = data.parent / f"{data.name}.key"
        key.write_text(bytes(range(3, 35)).hex())
        extra, sim_extra = ["--signing-key-file", str(key)], ["--signing-key-file", str(key)]
    svc = Service(data, extra, data / "serve.log" if keep else None)
    svc.start()
    sim = subprocess.Popen(
        [sys.executable, "-m", "sim_vehicle", "--count", str(a.vehicles), "--speedup",
         str(a.speedup), "--home", f"{HOME[0]},{HOME[1]},{HOME[2]}",
         "--connect", f"udpout:127.0.0.1:{svc.link}", *sim_extra],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    sh = Shared()
    with httpx.Client(headers=AUTH, timeout=30) as c:
        end = time.monotonic() + 120
        while time.monotonic() < end and len(c.get(f"{svc.base}/api/vehicles").json()) < a.vehicles:
            time.sleep(1)
        print(f"soak: {len(c.get(f'{svc.base}/api/vehicles').json())} vehicles up", flush=True)
    per_lane = a.vehicles // a.lanes
    threads = [threading.Thread(target=lane_loop, args=(svc, sh, k, per_lane), daemon=True)
               for k in range(a.lanes)]  # fmt: skip
    threads += [threading.Thread(target=ws_churn, args=(svc, sh), daemon=True)
                for _ in range(a.ws_clients)]  # fmt: skip
    threads += [threading.Thread(target=ws_latency, args=(svc, sh), daemon=True),
                threading.Thread(target=never_reads, args=(svc, sh), daemon=True)]  # fmt: skip
    for t in threads:
        t.start()
    t0, killed, rows = time.monotonic(), False, []
    print("t_s\trss_mb\tfds\tws_cycles\tws_err\tlat_p50_ms\tlat_p95_ms\tcompleted\tfailed")
    try:
        while (t := time.monotonic() - t0) < a.seconds:
            time.sleep(a.every)
            if not killed and not a.no_kill and t >= a.seconds / 2:
                svc.kill9()
                print(f"soak: kill -9 at t = {t:.0f} s; restarting", flush=True)
                svc.start()
                killed = True
            with sh.lock:
                lat, sh.latency = sorted(sh.latency), []
                row = (time.monotonic() - t0, *svc.figures(), sh.ws_cycles, sh.ws_errors,
                       1000 * statistics.median(lat) if lat else float("nan"),
                       1000 * lat[int(0.95 * (len(lat) - 1))] if lat else float("nan"),
                       sh.completed, sh.failed)  # fmt: skip
            rows.append(row)
            print("\t".join(f"{x:.1f}" if isinstance(x, float) else str(x) for x in row),
                  flush=True)  # fmt: skip
    finally:
        sh.stop.set()
        for t in threads:
            t.join(15)
    lost = []
    going = ("uploading", "flying", "waiting")
    with httpx.Client(headers=AUTH, timeout=60) as c:
        found = {m["id"]: m["status"] for m in c.get(f"{svc.base}/api/missions").json()}
        at_end = sum(1 for st in found.values() if st in going)
        # the lanes stopped: what was still going gets --settle s to end by itself (a flight
        # lands, an upload ends); what is still going after that is stuck
        end = time.monotonic() + a.settle
        while time.monotonic() < end and any(st in going for st in found.values()):
            time.sleep(1)
            found = {m["id"]: m["status"] for m in c.get(f"{svc.base}/api/missions").json()}
        unfinished = [m for m, st in found.items() if st in going]
        print(f"soak: missions going at the end {at_end}, still going {a.settle:g} s later "
              f"(stuck) {len(unfinished)}")  # fmt: skip
        for mid in unfinished[:5]:  # what a mission still going at the end is waiting for
            m = c.get(f"{svc.base}/api/missions/{mid}").json()
            states = [(a["uav"], a["state"], a["sent"], a["total"], a["progress"].get("state"),
                       a["progress"].get("reason")) for a in m["assignments"]]  # fmt: skip
            print(f"soak: mission {mid} {m['status']} still ({m.get('error')}): {states}")
            vehicles = {v.get("system_id", v.get("system")): v for v in c.get(
                f"{svc.base}/api/vehicles").json()}  # fmt: skip
            busy = [a for a in m["assignments"] if a["progress"].get("state") != "done"]
            for u in busy[:2]:  # those not done: what they are doing
                v = vehicles.get(u["system"]) or {}
                keys = ("armed", "mode", "alt", "landed", "current_item", "mission_state")
                print(f"soak:   {u['uav']} = vehicle {u['system']}: "
                      f"{ {k: v.get(k) for k in keys} }")  # fmt: skip
    for mid, status in sorted(sh.acked.items()):
        got = found.get(mid)
        behind = got is None or (got in ORDER and ORDER.index(got) < ORDER.index(status))
        interrupted = got == "failed" and status in ("uploading", "flying")  # by the restart
        if behind and not interrupted:
            lost.append((mid, status, got))
    sim.terminate()
    sim.wait(20)
    svc.stop()
    first, last = rows[0] if rows else None, rows[-1] if rows else None
    n_found = sum(1 for m in sh.acked if m in found)
    print(f"soak: statuses at the end {dict(Counter(found.values()))}")
    kinds: dict[tuple[str, int], list] = {}
    for (verb, status, detail), n in sh.refused.most_common():
        kinds.setdefault((verb, status), [0, detail])[0] += n
    for (verb, status), (n, detail) in kinds.items():  # by answer, one detail each
        print(f"soak: {n} x {verb} answered {status}, e.g. {detail}")
    print(f"soak: {sh.errors} calls failed without an answer (connection, timeout)")
    print(f"soak: missions acknowledged {len(sh.acked)}, found after restart {n_found}, "
          f"lost or rolled back {len(lost)} {lost[:5]}")  # fmt: skip
    if first and last:
        print(f"soak: RSS {first[1]:.0f} -> {last[1]:.0f} MB, open files {first[2]} -> {last[2]}, "
              f"WS cycles {last[3]}, completed {last[7]}, failed {last[8]}")  # fmt: skip
    if keep:
        print(f"soak: data dir kept: {data}")
    else:
        shutil.rmtree(data, ignore_errors=True)  # the temp data dir (and the key beside it)
        (data.parent / f"{data.name}.key").unlink(missing_ok=True)
    return 1 if lost else 0


if __name__ == "__main__":
    sys.exit(main())
