"""``gcs serve`` as a subprocess: the ready line, one-line errors (bad args: 2, port in use: 1),
and kill -9 in the middle of a flight and of an upload, then a restart on the same data dir:
everything acknowledged is still there, the upload is failed ("interrupted by a restart") and
the flight is followed again until it completes."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
from pathlib import Path

import httpx
import pytest

from tests.gcs.api.helpers import AUTH, TOKEN, free_port, ready_to_start, small_scenario, wait_until

READY = "GCS ready: "


class Serve:
    def __init__(self, data_dir: Path, link_port: int, port: int | None = None):
        self.port = port or free_port()
        cmd = [
            sys.executable,
            "-m",
            "gcs",
            "serve",
            "--port",
            str(self.port),
            "--link",
            f"udpin:127.0.0.1:{link_port}",
            "--data-dir",
            str(data_dir),
            "--token",
            TOKEN,
        ]
        env = {k: v for k, v in os.environ.items() if not k.startswith("GCS_")}
        self.proc = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
        )
        self.lines: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()
        wait_until(
            lambda: any(READY in x for x in self.lines) or self.proc.poll() is not None,
            60,
            "GCS ready",
        )
        assert self.proc.poll() is None, self.proc.stderr.read()
        self.url = next(x for x in self.lines if READY in x).split(READY, 1)[1].strip()
        self.client = httpx.Client(
            base_url=f"http://127.0.0.1:{self.port}", headers=AUTH, timeout=30
        )

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line)

    def stop(self, sig: int = signal.SIGTERM) -> int:
        self.client.close()
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            return self.proc.wait(15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait()


@pytest.fixture
def serve():
    started: list[Serve] = []

    def start(*args, **kw) -> Serve:
        started.append(Serve(*args, **kw))
        return started[-1]

    yield start
    for s in started:
        s.stop(signal.SIGKILL)


def run_gcs(*arg_lists: list[str]) -> list[tuple[int, str]]:
    """Run ``gcs serve`` with each argument list, all at once: (exit code, stderr) of each."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("GCS_")}
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "gcs", "serve", *args],
            env=env,
            text=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        for args in arg_lists
    ]
    return [(p.wait(60), p.stderr.read()) for p in procs]


def test_serve_ready_line_and_one_line_errors(tmp_path, serve):
    s = serve(tmp_path / "data", free_port(socket.SOCK_DGRAM))
    assert s.url == f"http://127.0.0.1:{s.port}/?token={TOKEN}"
    assert s.client.get("/api/health").json()["status"] == "ok"
    assert s.client.get("/docs").status_code == 200
    assert "/api/missions" in s.client.get("/openapi.json").json()["paths"]
    web = Path(__file__).resolve().parents[3] / "web" / "index.html"
    if web.is_file():  # the dashboard is served at /
        r = s.client.get("/")
        assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")

    other = ["--data-dir", str(tmp_path / "other")]
    runs = run_gcs(
        ["--port", str(s.port), "--link", "udpin:127.0.0.1:0", *other],  # port in use
        ["--port", "http", *other],
        ["--port", "70000", *other],
        ["--link", "carrier-pigeon:1", *other],
        ["--token", "short", *other],
    )
    (code, err), bad = runs[0], runs[1:]
    assert code == 1 and len(err.strip().splitlines()) == 1 and "cannot listen" in err, err
    for code, err in bad:
        assert code == 2 and len(err.strip().splitlines()) == 1, err
        assert err.startswith("gcs serve: error: ")
    assert s.stop(signal.SIGINT) == 0
    assert s.stop(signal.SIGINT) == 0  # stopped once, cleanly


def test_kill_9_and_restart_keeps_everything(tmp_path, serve, emulator, fake_vehicle):
    data, link = tmp_path / "data", free_port(socket.SOCK_DGRAM)
    s = serve(data, link)
    emulator(link, count=1, speedup=10)
    fake_vehicle(link, system=9)  # never answers: its upload stays in progress
    c = s.client
    wait_until(lambda: len(c.get("/api/vehicles").json()) == 2, 30, "two vehicles")

    planned = c.post("/api/missions", json={"plant": 1, "uavs": 2, "options": {"lane_width": 15}})
    assert planned.status_code == 201
    fly = c.post("/api/missions", json={"scenario": small_scenario(1, size=30)}).json()["id"]
    assert (
        c.post(f"/api/missions/{fly}/upload", json={"assignments": {"uav1": 1}}).status_code == 202
    )
    wait_until(lambda: c.get(f"/api/missions/{fly}").json()["status"] == "uploaded", 30, "upload")
    ready_to_start(c, fly)
    assert c.post(f"/api/missions/{fly}/start").status_code == 202
    wait_until(lambda: c.get(f"/api/missions/{fly}").json()["progress"] > 0, 30, "progress")
    stuck = c.post("/api/missions", json={"scenario": small_scenario(1)}).json()["id"]
    r = c.post(f"/api/missions/{stuck}/upload", json={"assignments": {"uav1": 9}})
    assert r.status_code == 202
    before = c.get("/api/missions").json()
    events = c.get("/api/events").json()
    detail = c.get(f"/api/missions/{planned.json()['id']}").json()

    assert s.stop(signal.SIGKILL) == -signal.SIGKILL
    s2 = serve(data, link)
    c = s2.client
    after = {m["id"]: m for m in c.get("/api/missions").json()}
    assert sorted(after) == [m["id"] for m in before]
    again = c.get(f"/api/missions/{planned.json()['id']}").json()
    assert again["plan"] == detail["plan"] and again["scenario"] == detail["scenario"]
    assert again["geojson"] == detail["geojson"] and again["status"] == "planned"
    kept = c.get("/api/events", params={"limit": len(events)}).json()
    assert kept == events

    m = c.get(f"/api/missions/{stuck}").json()
    assert m["status"] == "failed" and "interrupted by a restart" in m["error"]
    assert m["assignments"][0]["state"] == "failed"
    # the flight went on without us; it is followed again and completes
    wait_until(
        lambda: c.get(f"/api/missions/{fly}").json()["status"] != "flying", 60, "flight over"
    )
    m = c.get(f"/api/missions/{fly}").json()
    assert m["status"] == "completed", m
    kinds = [e["kind"] for e in c.get("/api/events", params={"mission_id": fly}).json()]
    assert "mission_tracking_resumed" in kinds and kinds[-1] == "mission_completed"
