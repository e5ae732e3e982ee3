"""``gcs up`` (what the README's first command runs): the service, an emulated fleet of 3 with
thermal cameras and a demo inspection over a real plant, through the real processes and the
REST API, to completed and analysed."""

from __future__ import annotations

import json
import re
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from gcs.store import Store


def _free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
@pytest.mark.timeout(900)  # 3 min alone; 5+ min on a loaded 2-core CI machine
def test_up_flies_the_demo_mission_to_completed_and_prints_the_dashboard_url(tmp_path):
    port = _free_tcp_port()
    data = tmp_path / "data"
    proc = subprocess.run(
        [sys.executable, "-m", "gcs", "up", "--plant", "West Kingsmill", "--speedup", "20",
         "--port", str(port), "--data-dir", str(data), "--token", "demo-token",
         "--exit-when-complete", "--timeout", "700"],
        capture_output=True, text=True, timeout=880,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = proc.stdout
    url = re.search(r"Dashboard: (http://127\.0\.0\.1:(\d+)/\?token=(\S+))", out)
    assert url, out
    assert int(url.group(2)) == port and url.group(3) == "demo-token"
    assert re.search(r"mission 1 planned: 5 regions", out)
    assert "mission 1 uploaded to 3 vehicles" in out
    assert "mission 1 completed" in out
    assert re.search(r"camera FLIR Boson 640 .* at 30 m: lanes 11\.9 m", out), out
    assert "flight altitudes above home: uav1 30 m, uav2 35 m, uav3 40 m" in out  # the layers
    found = re.search(r"(\d+) of (\d+) seeded defects found", out)
    assert found and int(found.group(2)) == 8 and int(found.group(1)) >= 7, out
    # the report is written to disk (the server that served its URL is stopped by now)
    written = re.search(r"Report written: (\S+report\.html)", out)
    assert written, out
    page = Path(written.group(1))
    assert page.is_file() and page.parent == (data / "reports" / "mission-1").resolve()
    assert "Partial report" not in page.read_text()
    report = json.loads((page.parent / "report.json").read_text())
    assert report["partial"] is False and report["mission"]["id"] == 1
    assert (page.parent / "worklist.csv").is_file() and (page.parent / "report.geojson").is_file()
    assert "/api/missions/1/report.html" not in out  # no URL that is dead once it exits
    assert re.search(r"mission 1: analysing: \d+ of \d+ images analysed", out), out
    disk = re.findall(r"gcs up: data dir (\S+): ([\d.]+ [kMG]?B) \(images", out)
    assert len(disk) == 2 and disk[0][0] == str(data.resolve()), out  # at start and at the end
    # the service's store (the same file the service wrote) has it, completed, with 3 UAVs
    store = Store.open(data)
    mission = store.get_mission(1)
    assert mission["status"] == "completed"
    assigned = store.list_assignments(1)
    assert sorted(a["system"] for a in assigned) == [1, 2, 3]
    assert all(a["state"] == "verified" for a in assigned)


def test_up_refuses_a_bad_uav_count_in_one_line():
    proc = subprocess.run(
        [sys.executable, "-m", "gcs", "up", "--uavs", "0"],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "--uavs" in proc.stderr
