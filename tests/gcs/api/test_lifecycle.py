"""A mission's whole life through real HTTP and the WebSocket feed, with three emulated
vehicles at 20x speed-up: create -> upload (per-vehicle progress) -> start -> pause ->
resume -> completed, the state conflicts on the way (409), then a second mission on a
mapped vehicle, aborted in flight."""

from __future__ import annotations

import contextlib
import itertools
import json
import threading
from typing import Any

import pytest
from websockets.sync.client import connect

from tests.gcs.api.helpers import TOKEN, ready_to_start, small_scenario, wait_until


class Feed:
    """The WebSocket feed, read in a thread into ``messages``."""

    def __init__(self, url: str):
        self._cm = connect(f"{url}?token={TOKEN}", open_timeout=10)
        self.ws = self._cm.__enter__()
        self.messages: list[dict[str, Any]] = []
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self) -> None:
        with contextlib.suppress(Exception):  # ends when the socket closes
            while True:
                self.messages.append(json.loads(self.ws.recv()))

    def of(self, kind: str) -> list[dict[str, Any]]:
        return [m for m in list(self.messages) if m["type"] == kind]

    def close(self) -> None:
        self._cm.__exit__(None, None, None)
        self.thread.join(5)


@pytest.fixture
def fleet(service, emulator):
    svc = service()
    emulator(svc.link_port, count=3, speedup=20)
    with svc.client() as c:
        wait_until(lambda: len(c.get("/api/vehicles").json()) == 3, 30, "3 vehicles")
    return svc


def status_of(c, mid: int) -> str:
    return c.get(f"/api/missions/{mid}").json()["status"]


def test_mission_life_cycle_with_live_feed(fleet):
    feed = Feed(fleet.ws)
    with fleet.client() as c:
        r = c.post(
            "/api/missions",
            json={
                "name": "square",
                "scenario": small_scenario(),
                "options": {"speed": 8, "altitude": 10},
            },
        )
        assert r.status_code == 201, r.text
        m = r.json()
        mid = m["id"]
        assert m["status"] == "planned" and m["plan"]["origin"]["lat"] == pytest.approx(40.4168)
        paths = [f for f in m["geojson"]["features"] if f["properties"].get("role") == "path"]
        assert len(paths) == 3
        assert [x["id"] for x in c.get("/api/missions").json()] == [mid]

        r = c.post(f"/api/missions/{mid}/start")
        assert r.status_code == 409 and "upload" in r.json()["detail"]

        r = c.post(f"/api/missions/{mid}/upload", json={})
        assert r.status_code == 202, r.text
        assert [u["system"] for u in r.json()] == [1, 2, 3]  # free vehicles in system-id order
        wait_until(lambda: status_of(c, mid) != "uploading", 30, "upload over")
        ups = c.get(f"/api/missions/{mid}/uploads").json()
        assert status_of(c, mid) == "uploaded", ups
        assert all(u["state"] == "verified" and u["sent"] == u["total"] > 0 for u in ups)

        # every vehicle was seen uploading item k of N (0 < k <= N) before it was verified
        seen = {}
        for msg in feed.of("mission"):
            for a in msg["mission"]["assignments"]:
                if a["state"] == "uploading" and 0 < a["sent"] <= a["total"]:
                    seen.setdefault(a["uav"], a["sent"])
        assert set(seen) == {"uav1", "uav2", "uav3"}, feed.of("mission")

        # the vehicles are now busy: a second mission cannot take them
        other = c.post("/api/missions", json={"scenario": small_scenario(1)}).json()["id"]
        r = c.post(f"/api/missions/{other}/upload", json={})
        assert r.status_code == 409 and "free" in r.json()["detail"]
        r = c.post(f"/api/missions/{other}/upload", json={"assignments": {"uav1": 2}})
        assert r.status_code == 409 and "busy with mission" in r.json()["detail"]
        r = c.post(f"/api/missions/{other}/upload", json={"assignments": {"uav1": 77}})
        assert r.status_code == 409 and "not connected" in r.json()["detail"]
        r = c.post(f"/api/missions/{other}/upload", json={"assignments": {"uav9": 1}})
        assert r.status_code == 422 and r.json()["field"] == "assignments.uav9"

        ready_to_start(c, mid)
        r = c.post(f"/api/missions/{mid}/start")
        assert r.status_code == 202 and r.json()["status"] == "flying"
        assert c.delete(f"/api/missions/{mid}").status_code == 409
        v = c.get("/api/vehicles/2").json()
        assert (v["mission_id"], v["uav"]) == (mid, "uav2")
        r = c.post("/api/vehicles/2/commands", json={"command": "mode", "mode": "LOITER"})
        assert r.status_code == 409  # would break the mission in flight

        r = c.post(f"/api/missions/{mid}/pause")
        assert r.status_code == 202 and r.json()["status"] == "paused", r.text
        assert c.post(f"/api/missions/{mid}/pause").status_code == 409
        r = c.post(f"/api/missions/{mid}/resume")
        assert r.status_code == 202 and r.json()["status"] == "flying", r.text

        wait_until(lambda: status_of(c, mid) in ("completed", "failed"), 60, "mission over")
        m = c.get(f"/api/missions/{mid}").json()
        assert m["status"] == "completed", m["error"]
        assert m["progress"] == 1.0 and m["ended_at"] and m["started_at"]
        for a in m["assignments"]:
            assert a["progress"]["status"] == "complete" and a["progress"]["distance_m"] > 20

        kinds = [e["kind"] for e in c.get("/api/events", params={"mission_id": mid}).json()]
        for kind in (
            "mission_created",
            "mission_upload",
            "mission_uploaded",
            "mission_started",
            "mission_paused",
            "mission_resumed",
            "mission_completed",
        ):
            assert kind in kinds, kinds
        assert c.get("/api/events", params={"since": 10**6}).json() == []

        # the second mission on vehicle 2, aborted in flight: RTL
        r = c.post(f"/api/missions/{other}/upload", json={"assignments": {"uav1": 2}})
        assert r.status_code == 202 and r.json()[0]["system"] == 2, r.text
        wait_until(lambda: status_of(c, other) != "uploading", 30, "second upload")
        assert c.post(f"/api/missions/{other}/start").status_code == 202
        r = c.post(f"/api/missions/{other}/abort")
        assert r.status_code == 202 and r.json()["status"] == "aborted"
        wait_until(lambda: c.get("/api/vehicles/2").json()["mode"] == "RTL", 10, "RTL")

        assert c.delete(f"/api/missions/{mid}").status_code == 204
        assert c.get(f"/api/missions/{mid}").status_code == 404

    # the live feed: hello first, telemetry with stamps, events, mission status changes
    wait_until(lambda: feed.of("event"), 5, "events on the feed")
    feed.close()
    assert feed.messages[0]["type"] == "hello"
    assert {v["system"] for v in feed.messages[0]["vehicles"]} == {1, 2, 3}
    batches = feed.of("telemetry")
    assert len(batches) > 10
    for batch in batches:
        systems = [v["system"] for v in batch["vehicles"]]
        assert len(systems) == len(set(systems))  # one state per vehicle per batch
        assert all(v["stamp"] > 1e9 for v in batch["vehicles"])
    # at most telemetry_hz (5) per vehicle: a vehicle goes out again only with a message heard
    # at least a period after its last batch, so its stamps are a period apart or more
    stamps: dict[int, list[float]] = {}
    for batch in batches:
        for v in batch["vehicles"]:
            stamps.setdefault(v["system"], []).append(v["stamp"])
    for system, ts in stamps.items():
        gaps = [b - a for a, b in itertools.pairwise(ts)]
        assert len(ts) > 5 and min(gaps) >= 0.2 - 1e-3, (system, min(gaps))
    statuses = [m["mission"]["status"] for m in feed.of("mission") if m["mission"]["id"] == mid]
    for status in ("uploading", "uploaded", "flying", "paused", "completed"):
        assert status in statuses
    assert any(e["event"]["kind"] == "mission_completed" for e in feed.of("event"))
