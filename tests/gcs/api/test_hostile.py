"""Every hostile input of issue 14 through a real ``gcs serve`` (subprocess): a clean 4xx
with a message, while ``/api/health`` keeps answering (its latency during each is printed,
not asserted: the machine is shared), and the server's memory stays bounded."""

from __future__ import annotations

import contextlib
import json
import os
import socket
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import pytest

from tests.gcs.api import hostile as h
from tests.gcs.api.serving import TOKEN, HealthProbe, Serve

MiB = 1024 * 1024


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    srv = Serve(tmp_path_factory.mktemp("hostile") / "data", env={"GCS_RATE_BURST": "1000"})
    yield srv
    srv.stop()


def attempt(server, what, send, statuses, detail=None):
    """``send(client) -> response`` under the health probe; the answer's status is one of
    ``statuses`` and its detail holds ``detail``."""
    with server.client() as c, HealthProbe(server.base) as probe:
        t = time.perf_counter()
        r = send(c)
        elapsed = time.perf_counter() - t
        seen = len(probe.latencies) + len(probe.failures)
        end = time.monotonic() + 30
        while len(probe.latencies) + len(probe.failures) <= seen and time.monotonic() < end:
            time.sleep(0.02)  # one more probe after the answer
    f = probe.figures()
    print(
        f"{what}: {r.status_code} in {elapsed:.2f} s; health n={f['n']} p50 {f['p50_ms']:.1f} "
        f"ms max {f['max_ms']:.1f} ms; server {server.memory_kb()}"
    )
    assert r.status_code in statuses, r.text[:500]
    body = r.json()
    assert isinstance(body.get("detail"), str) and body["detail"], body
    if detail:
        assert detail in body["detail"], body["detail"]
    assert f["n"] >= 1 and f["failures"] == 0, probe.failures
    return body


def post_json(obj):
    return lambda c: c.post("/api/missions", json=obj)


def post_raw(data, kind="application/json"):
    return lambda c: c.post("/api/missions", content=data, headers={"content-type": kind})


def post_file(name, data):
    return lambda c: c.post("/api/missions", files=h.files(name, data))


@pytest.mark.parametrize(
    ("what", "make", "statuses", "detail"),
    [
        ("1e300 coordinates", lambda: post_json(h.huge_coordinates()), {422}, "1000 km"),
        ("NUL in a region id", lambda: post_json(h.nul_region_name()), {422}, "control"),
        ("NUL in the name", lambda: post_json(h.nul_mission_name()), {422}, "control"),
        ("start 85 km away", lambda: post_json(h.far_start()), {422}, "km from the regions"),
        ("start 10,000 km away", lambda: post_json(h.far_start_geojson()), {422}, "km"),
        ("10^4 regions", lambda: post_json(h.many_regions()), {422}, "at most"),
        ("10^5 regions", lambda: post_json(h.many_regions(100_000)), {422}, "at most"),
        ("10^4 vertices", lambda: post_json(h.many_vertices()), {422}, "vertices"),
        ("1000 UAVs", lambda: post_json(h.many_uavs()), {422}, "UAVs"),
        ("2 cm lanes, 1 km square", lambda: post_json(h.tiny_lanes()), {422}, "lane width"),
        ("60 UAVs over 800 m", lambda: post_json(h.slow_plan()), {422}, "planning would take"),
        ("JSON 5000 deep", lambda: post_raw(h.nested_json()), {422}, "nested"),
        # refused before parsing: more lists than a scenario without a layout holds
        ("JSON 100000 deep", lambda: post_raw(h.nested_json(100_000)), {422}, "lists"),
        ("billion laughs", lambda: post_file("a.kml", h.billion_laughs()), {422}, "DOCTYPE"),
        ("external entity", lambda: post_file("a.kml", h.external_entity()), {422}, "DOCTYPE"),
        ("20 MB of <Folder/>", lambda: post_file("a.kml", h.folder_flood(19)), {422}, "tags"),
        ("KMZ: 64 MB <Folder/>", lambda: post_file("a.kmz", h.kmz(h.folder_flood(64))), {413}, ""),
        ("KMZ inflating to 1 GB", lambda: post_file("a.kmz", h.zeros_kmz(1024)), {413}, "inflates"),
        ("KMZ by content only", lambda: post_file("x.bin", h.zeros_kmz(64)), {413}, "inflates"),
        ("declared 1 GiB body", lambda: post_raw(b"{}" , None), {413, 422}, None),
    ],
)  # fmt: skip
def test_hostile_mission_input(server, what, make, statuses, detail):
    send = make()
    if what == "declared 1 GiB body":  # a Content-Length that promises 1 GiB: 413 at once

        def send(c):
            status, sent, _ = h.chunked_post(
                "127.0.0.1", server.port, "/api/missions", 0, TOKEN, declared=2**30
            )
            return httpx.Response(status or 0, json={"detail": f"status {status}, sent {sent}"})

        statuses = {413}
    attempt(server, what, send, statuses, detail)


def test_deep_json_on_every_json_route(server):
    deep = b"[" * 5000 + b"]" * 5000
    headers = {"content-type": "application/json"}
    with server.client() as c:
        for path in ("/api/missions/1/upload", "/api/vehicles/1/commands", "/api/tokens"):
            r = c.post(path, content=deep, headers=headers)
            assert r.status_code == 422, (path, r.status_code, r.text[:200])
        r = c.post("/api/vehicles/1/commands", content=b"x" * (2 * MiB), headers=headers)
        assert r.status_code == 413 and "1 MiB" in r.json()["detail"]


def test_chunked_gigabyte_is_cut_off(server):
    """A 1 GiB chunked POST: 413 after about the 21 MiB limit; the server never holds it."""
    before = server.memory_kb()
    with HealthProbe(server.base) as probe:
        status, sent, elapsed = h.chunked_post(
            "127.0.0.1", server.port, "/api/missions", 2**30, TOKEN
        )
    after = server.memory_kb()
    f = probe.figures()
    print(
        f"chunked 1 GiB: {status} after {sent / MiB:.0f} MiB sent, {elapsed:.2f} s; health "
        f"n={f['n']} p50 {f['p50_ms']:.1f} ms max {f['max_ms']:.1f} ms; memory {before} -> {after}"
    )
    assert status == 413 and sent < 200 * MiB
    assert after["VmHWM"] - before["VmHWM"] < 300 * 1024  # kB: far less than a GiB
    assert f["failures"] == 0


def test_concurrent_reads_do_not_starve_health(server):
    """40 clients reading the mission list and 40 WebSocket hellos at once: health answers."""
    from websockets.sync.client import connect

    with server.client() as c:
        for _ in range(5):
            assert (
                c.post(
                    "/api/missions", json={"scenario": h.scenario([h.square(0, 20, 25)])}
                ).status_code
                == 201
            )

    def reads(_):
        with server.client() as c:
            return sum(c.get("/api/missions").status_code == 200 for _ in range(10))

    def hello(_):
        with connect(f"ws://127.0.0.1:{server.port}/api/ws?token={TOKEN}", open_timeout=30) as ws:
            return '"hello"' in ws.recv(timeout=30)

    with HealthProbe(server.base) as probe, ThreadPoolExecutor(80) as pool:
        got = list(pool.map(reads, range(40))) + list(pool.map(hello, range(40)))
    f = probe.figures()
    print(f"40 readers x 10 + 40 hellos: health {f}")
    assert sum(got[:40]) == 400 and all(got[40:])
    assert f["n"] >= 1 and f["failures"] == 0


def test_rate_limit_on_planning(tmp_path):
    srv = Serve(tmp_path / "data", env={"GCS_RATE_BURST": "2", "GCS_RATE_PER_MIN": "6"})
    try:
        body = {"scenario": h.scenario([h.square(0, 20, 25)])}
        with srv.client() as c:
            codes = [c.post("/api/missions", json=body) for _ in range(3)]
            assert [r.status_code for r in codes] == [201, 201, 429], [r.text for r in codes]
            retry = int(codes[2].headers["retry-after"])
            assert 1 <= retry <= 10 and "retry in" in codes[2].json()["detail"]
            bad = {"scenario": {"lane_width": -1}}  # cheap refusals are not charged
            assert c.post("/api/missions", json=bad).status_code == 429  # the bucket is empty
            assert c.get("/api/missions").status_code == 200  # reads are not limited
    finally:
        srv.stop()


def test_large_json_bodies_are_judged_off_the_loop(server):
    """Over OFFLOAD_BYTES, a body is parsed and checked in the worker process (gcs.api.json_body):
    refused with the planner's own 422; a body without a layout and more lists than a scenario
    holds is refused on a byte count; a good large body still plans."""
    from gcs.api.json_body import NO_LAYOUT_LISTS, OFFLOAD_BYTES, precheck
    from tests.gcs.api.helpers import small_scenario

    ring = [[float(i % 100), float(i // 100)] for i in range(30_000)]
    big = {"scenario": {"lane_width": 5, "uavs": [{"id": "u", "start": [0, 0]}],
                        "regions": [{"id": "A", "polygon": ring}]},
           "layout": {"type": "FeatureCollection", "features": []}}  # fmt: skip
    assert len(json.dumps(big)) > OFFLOAD_BYTES
    attempt(server, "30000 vertices, layout", post_json(big), {422}, "at most 2000")
    many = {"scenario": big["scenario"] | {"regions": [{"id": "A", "polygon": ring * 3}]}}
    assert json.dumps(many).count("[") > NO_LAYOUT_LISTS
    attempt(server, "90000 lists, no layout", post_json(many), {422}, "lists")
    # the worker's judgement, in this process: a plannable body passes, the others get the
    # answer the service gives
    assert precheck(json.dumps({"scenario": small_scenario(1)}).encode()) is None
    status, body = precheck(json.dumps(big).encode())
    assert status == 422 and b"at most 2000" in body
    assert precheck(b"{")[0] == 422 and precheck(b'{"plant": "nowhere"}')[0] in (404, 422)


@pytest.mark.slow
def test_the_body_worker_does_not_outlive_a_kill_9(tmp_path):
    """The worker process of large JSON bodies exits when the service is killed (-9)."""
    import signal
    import subprocess

    from gcs.api.json_body import OFFLOAD_BYTES

    srv = Serve(tmp_path / "data")
    try:
        body = h.dumps(h.many_vertices())
        assert len(body) > OFFLOAD_BYTES
        with srv.client() as c:
            r = c.post("/api/missions", content=body, headers={"content-type": "application/json"})
        assert r.status_code == 422, r.text[:300]
        kids = subprocess.run(["pgrep", "-P", str(srv.proc.pid)], capture_output=True, text=True)
        assert kids.stdout.split(), "no worker process"
        srv.proc.send_signal(signal.SIGKILL)
        srv.proc.wait()

        def gone() -> bool:
            return all(not Path(f"/proc/{k}").exists() for k in kids.stdout.split())

        end = time.monotonic() + 20
        while not gone() and time.monotonic() < end:
            time.sleep(0.2)
        assert gone(), kids.stdout
    finally:
        srv.stop()


def _sockets(port: int) -> Counter:
    """TCP states of the sockets on the service's ``port`` (this machine's /proc/net/tcp*:
    the kernel's own table, so nothing the service says about itself)."""
    states = {"01": "ESTABLISHED", "08": "CLOSE_WAIT", "06": "TIME_WAIT", "0A": "LISTEN"}
    out: Counter = Counter()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with contextlib.suppress(FileNotFoundError):
            for line in Path(table).read_text().splitlines()[1:]:
                local, state = line.split()[1], line.split()[3]
                if int(local.rsplit(":", 1)[1], 16) == port:
                    out[states.get(state, state)] += 1
    return out


def test_websocket_storm_leaves_no_socket_open(server):
    """60 WebSocket clients vanish without a closing handshake (30 after reading the hello, 30
    that never read a byte): the service closes its side of every one (no CLOSE_WAIT left in
    the kernel's table) and its open files come back to what they were (issue 14's storm
    left 1000 CLOSE_WAIT sockets and 1 GB of RSS behind)."""
    from websockets.sync.client import connect

    pid = server.proc.pid

    def fds() -> int:
        return len(os.listdir(f"/proc/{pid}/fd"))

    with server.client() as c:
        assert c.get("/api/health").status_code == 200
    before_fds, before = fds(), _sockets(server.port)
    url = f"ws://127.0.0.1:{server.port}/api/ws?token={TOKEN}"

    def vanish(read: bool) -> bool:
        with contextlib.ExitStack() as stack:
            ws = stack.enter_context(connect(url, open_timeout=30))
            got = '"hello"' in ws.recv(timeout=30) if read else True
            ws.socket.shutdown(socket.SHUT_RDWR)  # gone: no close frame, no reply read
            stack.pop_all()  # and no closing handshake on the way out either
        ws.socket.close()
        return got

    with HealthProbe(server.base) as probe, ThreadPoolExecutor(20) as pool:
        got = list(pool.map(vanish, [True, False] * 30))
    assert all(got)
    end = time.monotonic() + 60
    while time.monotonic() < end:
        now = _sockets(server.port)
        calm = now["CLOSE_WAIT"] == 0 and now["ESTABLISHED"] <= before["ESTABLISHED"]
        if calm and fds() <= before_fds + 2:
            break
        time.sleep(0.5)
    now, f = _sockets(server.port), probe.figures()
    print(f"ws storm: sockets {dict(before)} -> {dict(now)}, fds {before_fds} -> {fds()}, {f}")
    assert now["CLOSE_WAIT"] == 0, now
    assert now["ESTABLISHED"] <= before["ESTABLISHED"], now
    assert fds() <= before_fds + 2
    assert f["failures"] == 0
