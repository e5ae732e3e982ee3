"""MAVProxy (headless, driven through stdin after it prints `online system N`) as the ground
station: `wp load` a QGC WPL file, `wp list` / `wp save` it back, compare. Skipped with the reason
when MAVProxy is not installed (it is not a dependency of the package)."""

from __future__ import annotations

import os
import select
import subprocess
import sys
import time

import pytest

from tests.sim_vehicle.helpers import SimProcess, free_port

pytest.importorskip("MAVProxy", reason="MAVProxy is not installed (pip install MAVProxy)")
MAVPROXY = os.path.join(os.path.dirname(sys.executable), "mavproxy.py")

WPL = """QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t40.4168000\t-3.7038000\t650.000000\t1
1\t0\t3\t22\t0\t0\t0\t0\t0.0000000\t0.0000000\t10.000000\t1
2\t0\t3\t16\t0\t0\t0\t0\t40.4169000\t-3.7037000\t10.000000\t1
3\t0\t3\t16\t2\t0\t0\t0\t40.4170000\t-3.7036000\t12.000000\t1
4\t0\t3\t178\t1\t7\t-1\t0\t0.0000000\t0.0000000\t0.000000\t1
5\t0\t3\t19\t5\t0\t0\t0\t40.4171000\t-3.7035000\t12.000000\t1
6\t0\t3\t206\t4\t0\t0\t0\t0.0000000\t0.0000000\t0.000000\t1
7\t0\t3\t20\t0\t0\t0\t0\t0.0000000\t0.0000000\t0.000000\t1
"""


def rows(text: str) -> list[tuple]:
    out = []
    for line in text.strip().splitlines()[1:]:
        f = line.split("\t")
        out.append((int(f[0]), int(f[2]), int(f[3]), *(round(float(v), 5) for v in f[4:11])))
    return out


class Console:
    """A MAVProxy process whose stdout we wait on, line by line, with deadlines."""

    def __init__(self, port: int, tmp) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, MAVPROXY, f"--master=udpin:127.0.0.1:{port}", "--no-state",
             "--default-modules=wp,cmdlong,param,mode"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            text=True, bufsize=1, cwd=tmp, env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )  # fmt: skip
        self.lines: list[str] = []
        self.seen: list[str] = []  # every line, for the failure message

    def wait_for(self, text: str, timeout: float) -> str | None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for ln in self.lines:
                if text in ln:
                    self.lines = self.lines[self.lines.index(ln) + 1 :]
                    return ln
            r, _, _ = select.select([self.proc.stdout], [], [], 0.2)
            if r:
                line = self.proc.stdout.readline()
                if not line:
                    return None
                self.lines.append(line.rstrip())
                self.seen.append(line.rstrip())
        return None

    def send(self, cmd: str) -> None:
        self.proc.stdin.write(cmd + "\n")
        self.proc.stdin.flush()

    def stop(self) -> None:
        if self.proc.poll() is None:
            try:
                self.send("exit")
                self.proc.wait(5)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait(5)


@pytest.mark.slow
@pytest.mark.timeout(90)
def test_mavproxy_wp_load_list_round_trip(tmp_path):
    if not os.path.exists(MAVPROXY):
        pytest.skip(f"mavproxy.py not found next to {sys.executable}")
    src, back = tmp_path / "mission.txt", tmp_path / "back.txt"
    src.write_text(WPL)
    port = free_port()
    sim = SimProcess("--connect", f"udpout:127.0.0.1:{port}", "--speedup", "2")
    mp = Console(port, tmp_path)
    try:
        assert mp.wait_for("online system 1", 30), "MAVProxy never saw the vehicle"
        mp.send(f"wp load {src}")
        # MAVProxy does not always print the ACK it got: in one run of five to eight here its
        # tlog holds the vehicle's MISSION_ACK ACCEPTED 1 ms after the last item, but neither
        # "Sent all 8 waypoints" nor "Got MISSION_ACK" reaches its console. The list read back
        # below is the proof (the vehicle keeps an uploaded list only when it accepted it)
        ack = mp.wait_for("Got MISSION_ACK", 10)
        assert ack is None or "ACCEPTED" in ack, "\n".join(mp.seen[-40:])
        mp.send("wp list")
        assert mp.wait_for("Requesting 8 waypoints", 10), "\n".join(mp.seen[-40:])
        mp.send(f"wp save {back}")
        assert mp.wait_for("Saved 8 waypoints", 20), "\n".join(mp.seen[-40:])
    finally:
        mp.stop()
        sim.stop()
    assert rows(back.read_text()) == rows(WPL)
