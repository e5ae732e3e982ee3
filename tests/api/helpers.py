"""Helpers of the API tests: the token, a small scenario that flies in seconds, polling."""

from __future__ import annotations

import socket
import time
from typing import Any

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
