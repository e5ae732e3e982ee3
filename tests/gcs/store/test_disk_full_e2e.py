"""A disk that really fills up under a flying camera mission: ``gcs serve`` runs with its data
directory on a small tmpfs (its own user and mount namespace: ``unshare -rm``, no root needed
where user namespaces are allowed), the emulator's camera flies over UDP, and mid-flight a
filler file takes the remaining space. The image and database writes fail with ENOSPC /
SQLITE_FULL: the health says ``degraded`` / ``disk_full``, the flight task and the collector
live on, and once the filler is removed the collection resumes: the mission completes with
every capture downloaded, and the ``disk_full`` / ``disk_space_restored`` events are stored."""

from __future__ import annotations

import contextlib
import os
import shutil
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import pytest

from tests.gcs.api.helpers import HOME, ready_to_start, small_scenario, wait_until

TOKEN = "test-token-0123456789"
READY = "GCS ready: "


def _free(kind: int) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _tmpfs_ok() -> bool:
    if shutil.which("unshare") is None:
        return False
    probe = subprocess.run(
        ["unshare", "-rm", "sh", "-c", "mount -t tmpfs -o size=1m tmpfs /mnt 2>/dev/null"],
        capture_output=True,
        timeout=20,
    )
    return probe.returncode == 0


pytestmark = pytest.mark.skipif(
    sys.platform != "linux" or not _tmpfs_ok(), reason="no user+mount namespace for a tmpfs"
)


def fill(root: Path) -> Path:
    """Write a filler file into ``root`` until the filesystem is full."""
    path = root / "filler.bin"
    chunk = b"\xa5" * (256 << 10)
    with open(path, "wb", buffering=0) as f:
        with contextlib.suppress(OSError):
            while True:
                f.write(chunk)
        with contextlib.suppress(OSError):
            while True:  # the last bytes, one small write at a time
                f.write(b"\xa5" * 4096)
    return path


@pytest.mark.slow
def test_a_full_disk_mid_flight_pauses_and_resumes(tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    http, link = _free(socket.SOCK_STREAM), _free(socket.SOCK_DGRAM)
    serve = (
        f"mount -t tmpfs -o size=24m tmpfs {data} && exec {sys.executable} -m gcs serve "
        f"--host 127.0.0.1 --port {http} --link udpin:127.0.0.1:{link} --data-dir {data}"
    )
    env = {k: v for k, v in os.environ.items() if not k.startswith("GCS_")}
    env.update(GCS_TOKEN=TOKEN, GCS_DISK_PROBE_S="0.3")
    gcs = subprocess.Popen(
        ["unshare", "-rm", "sh", "-c", serve],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
    )
    out: list[str] = []
    threading.Thread(target=lambda: out.extend(gcs.stdout), daemon=True).start()  # type: ignore[arg-type]
    sim = None
    try:
        wait_until(lambda: any(READY in x for x in out) or gcs.poll() is not None, 60, "ready")
        assert gcs.poll() is None, "".join(out)[-2000:]
        root = Path(f"/proc/{gcs.pid}/root") / str(data).lstrip("/")  # its tmpfs, seen from here
        sim = subprocess.Popen(
            [sys.executable, "-m", "sim_vehicle", "--count", "1", "--speedup", "20",
             "--home", f"{HOME[0]},{HOME[1]},{HOME[2]}", "--camera", "boson640",
             "--connect", f"udpout:127.0.0.1:{link}"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        auth = {"Authorization": f"Bearer {TOKEN}"}
        with httpx.Client(base_url=f"http://127.0.0.1:{http}", headers=auth, timeout=30) as c:
            wait_until(lambda: len(c.get("/api/vehicles").json()) == 1, 30, "the vehicle")
            body = {
                "name": "full disk",
                "scenario": small_scenario(1, size=40.0),
                "options": {"camera": "boson640", "altitude": 20},
            }
            r = c.post("/api/missions", json=body)
            assert r.status_code == 201, r.text
            mid = r.json()["id"]
            assert c.post(f"/api/missions/{mid}/upload", json={}).status_code == 202
            status = lambda: c.get(f"/api/missions/{mid}").json()["status"]  # noqa: E731
            wait_until(lambda: status() == "uploaded", 30, "uploaded")
            ready_to_start(c, mid)
            assert c.post(f"/api/missions/{mid}/start").status_code == 202
            caps = lambda: c.get(f"/api/missions/{mid}/captures").json()  # noqa: E731
            wait_until(lambda: any(x["state"] == "downloaded" for x in caps()), 60, "a capture")
            filler = fill(root)
            health = wait_until(
                lambda: (h := c.get("/api/health").json())["storage"]["state"] == "disk_full" and h,
                60,
                "disk_full in /api/health",
            )
            assert health["status"] == "degraded" and health["storage"]["error"]
            # while full: still answering, the mission not failed, nothing failed for space
            time.sleep(2.0)
            assert status() in ("flying", "completed")
            assert c.get("/api/health").json()["storage"]["state"] == "disk_full"
            r = c.post("/api/missions", json=body)  # a write refused with a clear reason
            assert r.status_code in (201, 507), r.text
            if r.status_code == 507:
                assert "disk is full" in r.json()["detail"]
            filler.unlink()  # space returns
            wait_until(
                lambda: c.get("/api/health").json()["storage"]["state"] == "ok", 30, "space back"
            )
            wait_until(lambda: status() == "completed", 120, "completed")
            done = wait_until(
                lambda: [
                    e
                    for e in c.get(f"/api/events?mission_id={mid}").json()
                    if e["kind"] in ("payload_processed", "payload_failed")
                ],
                90,
                "payload processed",
            )
            assert done[0]["kind"] == "payload_processed", done
            rows = caps()
            assert len(rows) >= 3 and all(x["state"] == "downloaded" for x in rows), rows
            assert [x["image_index"] for x in rows] == list(range(len(rows)))
            kinds = [e["kind"] for e in c.get("/api/events?limit=5000").json()]
            assert "disk_full" in kinds and "disk_space_restored" in kinds
            assert kinds.index("disk_full") < kinds.index("disk_space_restored")
            assert c.get("/api/health").json()["status"] == "ok"
        assert not any("Traceback" in line for line in out), "".join(out)[-3000:]
    finally:
        if sim is not None:
            sim.terminate()
            sim.wait(10)
        gcs.terminate()
        try:
            gcs.wait(15)
        except subprocess.TimeoutExpired:
            gcs.kill()
            gcs.wait()
