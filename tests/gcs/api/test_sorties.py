"""Missions of several sorties per UAV flown end to end through HTTP on the emulated fleet
(issue 11): automatic swaps (``sim-vehicle --swap-after``) to ``completed``; a battery failsafe
resumed; a crashed vehicle's work flown by the others; the start refused far from the plant;
a service stopped and started again mid-mission on the same SQLite file goes on.

Each flies a small square at a high speed-up; a short endurance in the plan makes the sorties
(the emulated packs last far longer), so that they do not depend on the machine's speed."""

from __future__ import annotations

import socket
import time
from typing import Any

import pytest

from tests.gcs.api.helpers import (
    HOME,
    Service,
    free_port,
    ready_to_start,
    small_scenario,
    wait_until,
)
from tests.gcs.api.test_lifecycle import Feed
from tests.procs import start_emulator, stop

END = ("completed", "failed", "aborted")
# a 1.4 min pack (turns timed), quick climb and landing: the 60 m square takes 3 + 2 sorties
SHORT = {"endurance_min": 1.4, "climb_s": 5, "land_s": 10, "swap_min": 0.1}


def fly(c: Any, body: dict[str, Any], timeout: float = 240.0) -> tuple[dict, list[str], set]:
    """Create, upload, start and follow a mission to its end; (detail, statuses seen, the
    (uav, sortie, sorties, state) seen on the assignments)."""
    r = c.post("/api/missions", json=body)
    assert r.status_code == 201, r.text
    mid = r.json()["id"]
    assert c.post(f"/api/missions/{mid}/upload").status_code == 202
    wait_until(lambda: c.get(f"/api/missions/{mid}").json()["status"] == "uploaded", 60, "upload")
    ready_to_start(c, mid)
    r = c.post(f"/api/missions/{mid}/start")
    assert r.status_code == 202, r.text
    seen: list[str] = []
    states: set[tuple] = set()
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        m = c.get(f"/api/missions/{mid}").json()
        if not seen or seen[-1] != m["status"]:
            seen.append(m["status"])
        for a in m["assignments"]:
            states.add((a["uav"], a["sortie"], a["sorties"], a["progress"].get("state")))
        if m["status"] in END:
            return m, seen, states
        time.sleep(0.2)
    raise AssertionError(f"mission {mid} not ended within {timeout:g} s: {seen}, {m}")


def events(c: Any, mid: int) -> list[dict[str, Any]]:
    return [e for e in c.get("/api/events?limit=1000").json() if e.get("mission_id") == mid]


def emulate(svc: Any, count: int, *extra: str, speedup: float = 40.0):
    return start_emulator(svc.link_port, count, HOME, "ardupilot", speedup, extra)


def test_several_sorties_per_uav_with_automatic_swaps(service):
    svc = service()
    proc = emulate(svc, 2, "--swap-after", "5")
    try:
        c = svc.client()
        wait_until(lambda: len(c.get("/api/vehicles").json()) == 2, 30, "the vehicles")
        body = {"scenario": small_scenario(2, size=60), "options": {"vehicle": SHORT}}
        plan = c.post("/api/missions", json=body).json()["plan"]
        counts = [len(u["sorties"]) for u in plan["uavs"]]
        assert all(n >= 2 for n in counts), counts
        t0 = time.monotonic()
        m, seen, states = fly(c, body)
        print(f"\n{sum(counts)} sorties on 2 UAVs with swaps: {time.monotonic() - t0:.1f} s")
        assert m["status"] == "completed" and m["error"] is None, m
        assert seen[0] == "flying" and seen[-1] == "completed", seen
        for uav, n in zip(("uav1", "uav2"), counts, strict=True):
            assert (uav, 1, n, "flying") in states and (uav, n, n, "flying") in states
        for a, n in zip(m["assignments"], counts, strict=True):
            assert (a["sortie"], a["sorties"]) == (n, n), a
            assert a["progress"]["state"] in ("done", "waiting") and a["progress"]["fraction"] == 1
        kinds = [e["kind"] for e in events(c, m["id"])]
        assert kinds.count("uav_sortie_completed") == sum(counts)
        assert kinds.count("uav_swap_seen") == sum(counts) - len(counts)  # between sorties
        # flown already: flying it again takes an explicit request
        mid = m["id"]
        assert c.post(f"/api/missions/{mid}/upload").status_code == 202
        wait_until(lambda: c.get(f"/api/missions/{mid}").json()["status"] == "uploaded", 60, "up")
        r = c.post(f"/api/missions/{mid}/start")
        assert r.status_code == 409 and "was completed" in r.text and "force" in r.text, r.text
    finally:
        stop(proc)


def test_a_battery_failsafe_is_resumed_from_where_it_returned(service):
    svc = service()
    # a 300 mAh pack that returns with 200 mAh left (BATT_LOW_MAH): the route needs several
    proc = emulate(
        svc, 1, "--swap-after", "5", "--param", "BATT_CAPACITY=300", "--param", "BATT_LOW_MAH=200"
    )
    try:
        c = svc.client()
        wait_until(lambda: len(c.get("/api/vehicles").json()) == 1, 30, "the vehicle")
        # a profile without an endurance: one sortie planned, the queue handles the returns
        body = {"scenario": small_scenario(1, size=60), "options": {"vehicle": {}}}
        t0 = time.monotonic()
        m, _seen, states = fly(c, body)
        print(f"\nbattery failsafe resumed: {time.monotonic() - t0:.1f} s, {m['assignments']}")
        assert m["status"] == "completed", m
        a = m["assignments"][0]
        assert a["sorties"] >= 2 and a["sortie"] == a["sorties"], a
        returns = [e for e in events(c, m["id"]) if e["kind"] == "uav_returned_early"]
        assert len(returns) == a["sorties"] - 1, returns
        assert "came back early" in returns[0]["detail"]["reason"]
        assert ("uav1", 1, 1, "flying") in states and ("uav1", 1, 2, "waiting") in states
    finally:
        stop(proc)


def test_a_crashed_vehicles_work_is_flown_by_the_other(service):
    svc = service()
    proc = emulate(svc, 2, "--swap-after", "5", "--fault", "2:crash@25")
    try:
        c = svc.client()
        wait_until(lambda: len(c.get("/api/vehicles").json()) == 2, 30, "the vehicles")
        body = {"scenario": small_scenario(2, size=60), "options": {"vehicle": SHORT}}
        t0 = time.monotonic()
        m, _seen, _states = fly(c, body, timeout=300)
        print(f"\ncrash re-split: {time.monotonic() - t0:.1f} s")
        assert m["status"] == "completed", m
        assert "uav2" in m["error"] and "lost" in m["error"] and "uav1" in m["error"], m
        a1, a2 = m["assignments"]
        assert a2["progress"]["state"] == "lost" and "away from home" in a2["progress"]["reason"]
        replans = [e for e in events(c, m["id"]) if e["kind"] == "mission_replanned"]
        assert len(replans) == 1, replans
        d = replans[0]["detail"]
        print(f"re-split: {d}")
        assert d["lost"] == "uav2" and d["moved"]["uav1"]["sorties"] >= 1
        assert d["makespan_after_s"] > 0 and d["replan_ms"] >= 0
        assert a1["sorties"] == 3 + d["moved"]["uav1"]["sorties"] and a1["sortie"] == a1["sorties"]
    finally:
        stop(proc)


def test_a_start_far_from_the_vehicles_is_refused_unless_forced(service, emulator):
    svc = service()
    emulator(svc.link_port, count=1, speedup=10)
    c = svc.client()
    wait_until(lambda: c.get("/api/vehicles").json()[:1], 30, "the vehicle")
    wait_until(lambda: c.get("/api/vehicles/1").json()["lat"], 30, "its position")
    sc = small_scenario(1)
    sc["origin"]["lat"] = HOME[0] + 0.03  # the plant 3.3 km north of the vehicle
    mid = c.post("/api/missions", json={"scenario": sc}).json()["id"]
    assert c.post(f"/api/missions/{mid}/upload").status_code == 202
    wait_until(lambda: c.get(f"/api/missions/{mid}").json()["status"] == "uploaded", 60, "upload")
    r = c.post(f"/api/missions/{mid}/start")
    assert r.status_code == 409, r.text
    msg = r.json().get("detail", r.text)
    assert "uav1: vehicle 1 is 33" in str(msg) and "m from the start of its route" in str(msg)
    assert "2000 m" in str(msg) and "force" in str(msg)
    assert c.get(f"/api/missions/{mid}").json()["status"] == "uploaded"
    assert c.post(f"/api/missions/{mid}/start", json={"force": "yes"}).status_code == 422
    r = c.post(f"/api/missions/{mid}/start", json={"force": True})
    assert r.status_code == 202 and r.json()["status"] == "flying", r.text
    assert c.post(f"/api/missions/{mid}/abort").status_code == 202


def test_the_operator_confirms_the_swap(service):
    svc = service()
    proc = emulate(svc, 1)  # no automatic swap: the pack stays as it landed
    feed = Feed(svc.ws)
    try:
        c = svc.client()
        wait_until(lambda: len(c.get("/api/vehicles").json()) == 1, 30, "the vehicle")
        body = {"scenario": small_scenario(1, size=40), "options": {"vehicle": SHORT}}
        r = c.post("/api/missions", json=body)
        mid = r.json()["id"]
        assert [len(u["sorties"]) for u in r.json()["plan"]["uavs"]] == [2]
        r = c.post(f"/api/missions/{mid}/uavs/uav1/swapped")
        assert r.status_code == 409 and "planned" in r.text, r.text  # nothing flies yet
        assert c.post(f"/api/missions/{mid}/upload").status_code == 202
        wait_until(lambda: c.get(f"/api/missions/{mid}").json()["status"] == "uploaded", 60, "up")
        ready_to_start(c, mid)
        assert c.post(f"/api/missions/{mid}/start").status_code == 202
        r = c.post(f"/api/missions/{mid}/uavs/uav1/swapped")
        assert r.status_code == 409 and "uav1 is" in r.text, r.text  # in the air, not waiting
        m = wait_until(
            lambda: (m := c.get(f"/api/missions/{mid}").json())["status"] == "waiting" and m,
            120,
            "waiting for the swap",
        )
        a = m["assignments"][0]
        assert "battery swap" in m["error"] and (a["sortie"], a["sorties"]) == (1, 2), m
        assert a["progress"]["state"] == "waiting" and a["progress"]["eta_s"] > 0

        def pushed_waiting() -> bool:  # the WebSocket shows it too: sortie 1 of 2, waiting
            for msg in feed.of("mission"):  # any such message (not only the first one)
                mm = msg["mission"]
                if mm["id"] == mid and mm["status"] == "waiting":
                    b = mm["assignments"][0]
                    if (b["sortie"], b["sorties"], b["progress"]["state"]) == (1, 2, "waiting"):
                        return True
            return False

        wait_until(pushed_waiting, 10, "a waiting mission message")
        assert c.post(f"/api/missions/{mid}/uavs/uav9/swapped").status_code == 404
        r = c.post(f"/api/missions/{mid}/uavs/uav1/swapped")
        assert r.status_code == 202, r.text
        m = wait_until(
            lambda: (m := c.get(f"/api/missions/{mid}").json())["status"] in END and m,
            120,
            "the end",
        )
        assert m["status"] == "completed" and m["assignments"][0]["sortie"] == 2, m
        kinds = [e["kind"] for e in events(c, mid)]
        assert "uav_swap_confirmed" in kinds and "mission_waiting" in kinds
        assert "mission_resumed" in kinds
    finally:
        feed.close()
        stop(proc)


def test_a_vehicle_lost_by_link_has_its_work_flown_by_the_other(service):
    svc = service()
    proc = emulate(svc, 2, "--swap-after", "5", "--fault", "2:link_loss@25")
    try:
        c = svc.client()
        wait_until(lambda: len(c.get("/api/vehicles").json()) == 2, 30, "the vehicles")
        svc.server.config.app.state.services.missions.lost_grace_s = 2.0  # test speed
        body = {"scenario": small_scenario(2, size=60), "options": {"vehicle": SHORT}}
        t0 = time.monotonic()
        m, _seen, _states = fly(c, body, timeout=300)
        print(f"\nlink loss re-split: {time.monotonic() - t0:.1f} s")
        assert m["status"] == "completed", m
        a2 = m["assignments"][1]
        assert a2["progress"]["state"] == "lost" and "link silent" in a2["progress"]["reason"]
        assert "uav2 (vehicle 2) was lost" in m["error"], m
        replans = [e for e in events(c, m["id"]) if e["kind"] == "mission_replanned"]
        assert len(replans) == 1 and replans[0]["detail"]["moved"]["uav1"]["sorties"] >= 1
    finally:
        stop(proc)


@pytest.mark.slow
def test_a_mission_of_sorties_goes_on_after_a_restart(tmp_path):
    data, link = tmp_path / "data", free_port(socket.SOCK_DGRAM)
    svc = Service(data, link).start()
    proc = start_emulator(link, 2, HOME, "ardupilot", 40.0, ("--swap-after", "5"))
    services = [svc]
    try:
        c = svc.client()
        wait_until(lambda: len(c.get("/api/vehicles").json()) == 2, 30, "the vehicles")
        body = {"scenario": small_scenario(2, size=60), "options": {"vehicle": SHORT}}
        r = c.post("/api/missions", json=body)
        mid = r.json()["id"]
        counts = [len(u["sorties"]) for u in r.json()["plan"]["uavs"]]
        assert c.post(f"/api/missions/{mid}/upload").status_code == 202
        wait_until(lambda: c.get(f"/api/missions/{mid}").json()["status"] == "uploaded", 60, "up")
        ready_to_start(c, mid)
        assert c.post(f"/api/missions/{mid}/start").status_code == 202

        def second_sortie() -> bool:  # one UAV landed, swapped and flies again
            m = c.get(f"/api/missions/{mid}").json()
            return any(a["sortie"] >= 2 for a in m["assignments"]) or m["status"] in END

        wait_until(second_sortie, 120, "a second sortie")
        before = c.get(f"/api/missions/{mid}").json()
        assert before["status"] in ("flying", "waiting"), before
        assert all("queue" not in a["progress"] for a in before["assignments"])  # not shown
        svc.stop()  # the vehicles fly on unobserved
        svc = Service(data, link).start()
        services.append(svc)
        c = svc.client()
        m = wait_until(
            lambda: (m := c.get(f"/api/missions/{mid}").json())["status"] in END and m,
            240,
            "the end after the restart",
        )
        assert m["status"] == "completed" and m["error"] is None, m
        for a, n in zip(m["assignments"], counts, strict=True):
            assert (a["sortie"], a["sorties"]) == (n, n), a  # nothing added, nothing lost
        kinds = [e["kind"] for e in events(c, mid)]
        assert "mission_tracking_resumed" in kinds and kinds[-1] == "mission_completed"
        # every sortie ended once: those before the stop, the rest after it
        assert kinds.count("uav_sortie_completed") == sum(counts), kinds
        assert "uav_lost" not in kinds and "uav_returned_early" not in kinds
    finally:
        stop(proc)
        for s in services:
            s.stop()
