"""``gcs serve`` killed with SIGKILL while its missions go on, then started again on the same
data dir and link port (issue 14's soak, made small): a sortie the vehicle finished while
nobody looked is finished, not flown again; a mission whose upload the kill cut half way is
uploaded again and flown. Real ``gcs serve`` subprocesses, a real ``sim-vehicle``, real UDP
and the SQLite file on disk."""

from __future__ import annotations

import signal
import socket
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from gcs.comms.dialect import mavlink, new_codec
from tests.gcs.api.helpers import HOME, free_port, ready_to_start, small_scenario, wait_until
from tests.gcs.api.test_restart import Serve
from tests.procs import start_emulator, stop

END = ("completed", "failed", "aborted")


@pytest.fixture
def serve() -> Iterator[Any]:
    """``start(data_dir, link_port) -> Serve``; every one is killed after the test."""
    started: list[Serve] = []

    def start(*args: Any) -> Serve:
        started.append(Serve(*args))
        return started[-1]

    yield start
    for s in started:
        s.stop(signal.SIGKILL)


@pytest.fixture
def uploading(tmp_path, serve) -> Iterator[tuple[Any, Path, int, int]]:
    """A ``gcs serve`` and one emulated vehicle on its link port, a one-region mission
    planned and its upload accepted: ``(service, data dir, link port, mission id)``; the
    emulator is stopped after the test."""
    data, link = tmp_path / "data", free_port(socket.SOCK_DGRAM)
    s = serve(data, link)
    proc = start_emulator(link, 1, HOME, "ardupilot", 40.0)
    try:
        c = s.client
        wait_until(lambda: len(c.get("/api/vehicles").json()) == 1, 30, "the vehicle")
        mid = c.post("/api/missions", json={"scenario": small_scenario(1)}).json()["id"]
        assert c.post(f"/api/missions/{mid}/upload").status_code == 202
        yield s, data, link, mid
    finally:
        stop(proc)


def watch_link(port: int, until: Any, timeout: float) -> dict[str, Any]:
    """Listen on the GCS's link port while no GCS does (as the radio would hear the vehicle):
    the vehicle's last HEARTBEAT armed state and MISSION_CURRENT, until ``until(seen)``."""
    seen: dict[str, Any] = {}
    codec = new_codec(254, 190)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", port))
        sock.settimeout(0.2)
        end = time.monotonic() + timeout
        while time.monotonic() < end and not until(seen):
            try:
                data, _ = sock.recvfrom(65536)
            except TimeoutError:
                continue
            for msg in codec.parse_buffer(data) or []:
                kind = msg.get_type()
                if kind == "HEARTBEAT" and msg.get_srcComponent() == 1:
                    seen["armed"] = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
                elif kind == "MISSION_CURRENT":
                    seen["state"], seen["seq"] = msg.mission_state, msg.seq
    assert until(seen), f"not seen within {timeout:g} s: {seen}"
    return seen


def mission(c: Any, mid: int) -> dict[str, Any]:
    return c.get(f"/api/missions/{mid}").json()


def kinds_of(c: Any, mid: int) -> list[str]:
    return [e["kind"] for e in c.get("/api/events", params={"mission_id": mid}).json()]


@pytest.mark.slow  # ~15-30 s: two gcs serve starts, a flight
def test_a_sortie_that_ended_while_the_service_was_down_is_complete(uploading, serve):
    """Kill -9 while the vehicle flies its only sortie, let it land (heard on the link port),
    start again: the mission completes, the sortie is not queued again as an early return
    (before: after a restart the positions came before the first MISSION_CURRENT, and a
    look at them read "0 waypoints reached": the mission waited for a battery swap for
    ever, its vehicle done and on the ground)."""
    s, data, link, mid = uploading
    c = s.client
    wait_until(lambda: mission(c, mid)["status"] == "uploaded", 30, "upload")
    ready_to_start(c, mid)
    assert c.post(f"/api/missions/{mid}/start").status_code == 202
    wait_until(lambda: "uav_sortie_started" in kinds_of(c, mid), 30, "the sortie started")
    assert s.stop(signal.SIGKILL) == -signal.SIGKILL

    watch_link(link, lambda v: v.get("armed") is True, 30)  # it flies on, unobserved
    landed = watch_link(
        link, lambda v: v.get("armed") is False and v.get("state") == 5, 120
    )  # disarmed, its mission COMPLETE
    assert landed["seq"] > 0

    s2 = serve(data, link)
    c = s2.client
    m = wait_until(lambda: (m := mission(c, mid))["status"] not in ("flying",) and m, 60, "judged")
    kinds = kinds_of(c, mid)
    assert m["status"] == "completed", (m["status"], m["error"], m["assignments"], kinds)
    a = m["assignments"][0]
    assert (a["sortie"], a["sorties"], a["progress"]["state"]) == (1, 1, "done"), a
    assert "uav_returned_early" not in kinds and "uav_lost" not in kinds, kinds
    assert "mission_tracking_resumed" in kinds and kinds[-1] == "mission_completed"


def cut_transfer(port: int, system: int, count: int = 7) -> int:
    """Play the killed service's half of a mission upload on its link port, with its ids
    (255/190): MISSION_COUNT, the vehicle's first request answered, then silence, as a
    kill -9 leaves it. Returns the seq the vehicle asks for next (it keeps asking)."""
    codec = new_codec(255, 190)
    item = mavlink.MAVLink_mission_item_int_message(
        system, 1, 0, mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_CMD_NAV_WAYPOINT, 0, 1,
        0, 0, 0, 0, int(HOME[0] * 1e7), int(HOME[1] * 1e7), 0.0, 0,
    )  # fmt: skip
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", port))
        sock.settimeout(0.2)
        end, vehicle, asked = time.monotonic() + 30, None, []
        while time.monotonic() < end and len(asked) < 2:
            try:
                data, addr = sock.recvfrom(65536)
            except TimeoutError:
                continue
            if vehicle is None:  # its address known: the count
                vehicle = addr
                count_msg = mavlink.MAVLink_mission_count_message(system, 1, count, 0)
                sock.sendto(count_msg.pack(codec), vehicle)
            for msg in codec.parse_buffer(data) or []:
                if msg.get_type() == "MISSION_REQUEST_INT" and msg.mission_type == 0:
                    asked.append(msg.seq)
                    if msg.seq == 0:
                        sock.sendto(item.pack(codec), vehicle)
    assert asked[:2] == [0, 1], asked
    return asked[-1]


@pytest.mark.slow  # ~20 s: two gcs serve starts, an upload, a flight
def test_an_upload_cut_half_way_by_the_kill_is_uploaded_again_and_flown(uploading, serve):
    """Kill -9 right after an upload was accepted, the vehicle left half way through a
    transfer with the killed service's ids (played here on the link port: count, one item,
    silence; the vehicle keeps asking for the next one), start again: the interrupted
    mission is failed ("interrupted by a restart") or uploaded, an upload again goes through
    (the vehicle takes the new count from the same ids: no DENIED, its stale requests are
    answered or ignored), and the mission flies to completed."""
    s, data, link, mid = uploading
    c = s.client
    assert s.stop(signal.SIGKILL) == -signal.SIGKILL
    assert cut_transfer(link, system=1) == 1  # the vehicle waits for item 1

    s2 = serve(data, link)
    c = s2.client
    m = mission(c, mid)
    assert m["status"] in ("failed", "uploaded"), m
    if m["status"] == "failed":
        assert "interrupted by a restart" in m["error"], m
    wait_until(lambda: c.get("/api/vehicles").json(), 30, "the vehicle again")
    r = c.post(f"/api/missions/{mid}/upload")
    assert r.status_code == 202, r.text
    m = wait_until(lambda: (m := mission(c, mid))["status"] != "uploading" and m, 60, "the upload")
    assert m["status"] == "uploaded", (m["error"], m["assignments"])
    ready_to_start(c, mid)
    assert c.post(f"/api/missions/{mid}/start").status_code == 202
    m = wait_until(lambda: (m := mission(c, mid))["status"] in END and m, 90, "the flight")
    assert m["status"] == "completed", (m["error"], m["assignments"])
