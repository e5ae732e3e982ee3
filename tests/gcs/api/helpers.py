"""Helpers of the API tests: the token, a small scenario that flies in seconds, polling, and
the service served by uvicorn in a thread."""

from __future__ import annotations

import socket
import threading
import time
from pathlib import Path
from typing import Any

import httpx
import uvicorn

from gcs.api.app import create_app
from gcs.config import settings_from

TOKEN = "test-token-0123456789"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
HOME = (40.4168, -3.7038, 650.0)  # the emulator's first home; the others 5 m east


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def small_scenario(n_uavs: int = 3, size: float = 25.0) -> dict[str, Any]:
    """A ``size`` m square 20 m north of the fleet's homes, lane width 8 m, origin at home."""
    return {
        "lane_width": 8,
        "origin": {"lat": HOME[0], "lon": HOME[1], "alt": HOME[2]},
        "uavs": [{"id": f"uav{k + 1}", "start": [5.0 * k, 0.0]} for k in range(n_uavs)],
        "regions": [
            {"id": "A", "polygon": [[0, 20], [size, 20], [size, 20 + size], [0, 20 + size]]}
        ],
    }


def wait_until(probe: Any, timeout: float, what: str, every: float = 0.1) -> Any:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        got = probe()
        if got:
            return got
        time.sleep(every)
    raise AssertionError(f"{what}: not within {timeout:g} s")


def ready_to_start(c: Any, mission_id: int, timeout: float = 30.0) -> dict[str, Any]:
    """Wait until the mission's pre-flight checklist lets it start (``startable``): a vehicle
    that has just booted reports its pre-arm checks failing ("waiting for position estimate")
    for its first 2 sim s, and an upload now takes less than that."""
    return wait_until(
        lambda: (p := c.get(f"/api/missions/{mission_id}/preflight").json())["startable"] and p,
        timeout,
        f"mission {mission_id}'s pre-flight checks",
    )


class Service:
    """The app served by uvicorn in a thread (its own event loop) on a free port."""

    def __init__(self, data_dir: Path, link_port: int, **settings: Any):
        self.port = free_port()
        self.link_port = link_port
        self.settings = settings_from(
            {
                "host": "127.0.0.1",
                "port": self.port,
                "links": [f"udpin:127.0.0.1:{link_port}"],
                "data_dir": str(data_dir),
                "token": TOKEN,
                **settings,
            }
        )
        config = uvicorn.Config(
            create_app(self.settings),
            host="127.0.0.1",
            port=self.port,
            log_level="warning",
            ws="websockets-sansio",
        )
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, daemon=True)
        self.base = f"http://127.0.0.1:{self.port}"
        self.ws = f"ws://127.0.0.1:{self.port}/api/ws"

    def start(self) -> Service:
        self.thread.start()
        wait_until(lambda: self.server.started or not self.thread.is_alive(), 30, "server up")
        assert self.server.started, "the server did not start"
        return self

    def client(self, auth: bool = True) -> httpx.Client:
        return httpx.Client(base_url=self.base, headers=AUTH if auth else {}, timeout=60.0)

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(15)
