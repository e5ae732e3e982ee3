"""Images of an earlier flight are not counted in a mission after a restart (issue 14).

The emulated camera counts its images across flights. The service flies a first camera
mission, is stopped, and is started again on the same SQLite file and link port; the second
mission's first live report (index N) makes the camera client ask for the indexes below N:
those are the first flight's images, and must stay out of the second mission."""

from __future__ import annotations

import socket
import subprocess
import sys

import pytest

from tests.gcs.api.helpers import (
    HOME,
    Service,
    free_port,
    ready_to_start,
    small_scenario,
    wait_until,
)

OPTIONS = {"camera": "boson640", "altitude": 20, "overlap": {"side": 0.3, "front": 0.3}}


def fly(c, name: str) -> int:
    r = c.post("/api/missions", json={"name": name, "scenario": small_scenario(1, 30.0),
                                      "options": OPTIONS})  # fmt: skip
    assert r.status_code == 201, r.text
    mid = r.json()["id"]
    assert c.post(f"/api/missions/{mid}/upload", json={}).status_code == 202
    status = lambda: c.get(f"/api/missions/{mid}").json()["status"]  # noqa: E731
    wait_until(lambda: status() == "uploaded", 30, "uploaded")
    ready_to_start(c, mid)
    assert c.post(f"/api/missions/{mid}/start").status_code == 202, status()
    wait_until(lambda: status() == "completed", 120, "completed", every=0.3)
    done = lambda: [e for e in c.get(f"/api/events?mission_id={mid}").json()  # noqa: E731
                    if e["kind"] in ("payload_processed", "payload_failed")]  # fmt: skip
    wait_until(done, 60, "payload processed")
    return mid


@pytest.mark.slow
def test_images_of_an_earlier_flight_stay_out_after_a_restart(tmp_path):
    link = free_port(socket.SOCK_DGRAM)
    data = tmp_path / "data"
    cmd = [sys.executable, "-m", "sim_vehicle", "--count", "1", "--home",
           f"{HOME[0]},{HOME[1]},{HOME[2]}", "--connect", f"udpout:127.0.0.1:{link}",
           "--speedup", "20", "--camera", "boson640"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        svc = Service(data, link).start()
        try:
            with svc.client() as c:
                wait_until(lambda: len(c.get("/api/vehicles").json()) == 1, 30, "the vehicle")
                first = fly(c, "first")
                one = [x["image_index"] for x in c.get(f"/api/missions/{first}/captures").json()]
        finally:
            svc.stop()
        assert len(one) >= 2 and one == list(range(len(one))), one
        svc = Service(data, link).start()  # the same SQLite file, the camera still counting
        try:
            with svc.client() as c:
                wait_until(lambda: len(c.get("/api/vehicles").json()) == 1, 30, "the vehicle")
                second = fly(c, "second")
                caps = c.get(f"/api/missions/{second}/captures").json()
                two = sorted(x["image_index"] for x in caps)
                again = [x["image_index"] for x in c.get(f"/api/missions/{first}/captures").json()]
                progress = c.get(f"/api/missions/{second}/payload/progress").json()
        finally:
            svc.stop()
    finally:
        proc.terminate()
        proc.wait(10)
    # the second flight's images only: every index above the first flight's, none missing
    assert two and min(two) == len(one), (one, two)
    assert two == list(range(len(one), len(one) + len(two)))
    assert all(x["state"] == "downloaded" for x in caps)
    assert progress["images"] == len(two), progress
    assert again == one  # the first mission keeps its own
