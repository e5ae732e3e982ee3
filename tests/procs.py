"""Child processes of the tests (emulators, servers): stopped politely, then firmly."""

from __future__ import annotations

import subprocess
import sys


def stop(proc: subprocess.Popen, timeout: float = 10.0) -> None:
    """SIGTERM, and SIGKILL if it has not exited within ``timeout`` seconds."""
    if proc.poll() is None:
        proc.terminate()
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def start_emulator(
    port: int,
    count: int,
    home: tuple[float, float, float],
    autopilot: str = "ardupilot",
    speedup: float | None = None,
    extra: tuple[str, ...] = (),
) -> subprocess.Popen:
    """``sim-vehicle`` (``python -m sim_vehicle``) with ``count`` vehicles sending to
    127.0.0.1:``port``, the first at ``home`` (lat, lon, alt), output discarded."""
    cmd = [
        sys.executable, "-m", "sim_vehicle", "--count", str(count), "--autopilot", autopilot,
        "--home", f"{home[0]},{home[1]},{home[2]:g}", "--connect", f"udpout:127.0.0.1:{port}",
        *(["--speedup", str(speedup)] if speedup is not None else []), *extra,
    ]  # fmt: skip
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
