"""A vehicle that goes silent in flight: once its link is lost for longer than the grace
period, with no other vehicle to take its work, the mission fails, naming the vehicle, and the
event log says so."""

from __future__ import annotations

from tests.gcs.api.helpers import ready_to_start, small_scenario, wait_until


def test_mission_fails_when_a_vehicle_is_lost_in_flight(service, emulator):
    svc = service()
    proc = emulator(svc.link_port, count=1, speedup=5)
    c = svc.client()
    wait_until(lambda: len(c.get("/api/vehicles").json()) == 1, 30, "the vehicle")
    svc.server.config.app.state.services.missions.lost_grace_s = 1.0  # test speed: 1 s
    mid = c.post("/api/missions", json={"scenario": small_scenario(1, size=80)}).json()["id"]
    assert c.post(f"/api/missions/{mid}/upload").status_code == 202
    wait_until(lambda: c.get(f"/api/missions/{mid}").json()["status"] == "uploaded", 30, "upload")
    ready_to_start(c, mid)
    assert c.post(f"/api/missions/{mid}/start").status_code == 202
    wait_until(lambda: c.get(f"/api/missions/{mid}").json()["progress"] > 0, 30, "progress")
    proc.kill()
    wait_until(lambda: c.get(f"/api/missions/{mid}").json()["status"] != "flying", 30, "failed")
    m = c.get(f"/api/missions/{mid}").json()
    assert (
        m["status"] == "failed"
        and "uav1 (vehicle 1) was lost: link silent for more than 1 s" in m["error"]
    ), m
    assert m["assignments"][0]["progress"]["status"] == "failed"
    assert 0 < m["progress"] < 1 and m["ended_at"]
    kinds = [(e["kind"], e["system"]) for e in c.get("/api/events").json()]
    assert ("link_lost", 1) in kinds and ("mission_failed", None) in kinds
    assert c.get("/api/vehicles/1").json()["link"]["alive"] is False
