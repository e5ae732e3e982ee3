"""Flight logs and the data dir (issue 12), through a real server: a mission flown by one
emulated vehicle leaves its tlog, downloadable from the API and read back by pymavlink's own
tlog reader; /api/health and /api/storage tell the data dir's disk use; with
keep_images_days the images of old missions are deleted at start (gcs.payload.retention)."""

from __future__ import annotations

import time
from datetime import UTC, datetime, timedelta

from pymavlink import mavutil

from gcs.payload.retention import PRUNED, describe, human, prune_images, usage
from gcs.store import Store
from tests.gcs.api.helpers import ready_to_start, small_scenario, wait_until


def test_a_flown_mission_leaves_a_tlog_that_pymavlink_reads(service, emulator, tmp_path):
    svc = service()
    emulator(svc.link_port, count=1, speedup=20)
    with svc.client() as c:
        wait_until(lambda: len(c.get("/api/vehicles").json()) == 1, 30, "the vehicle")
        r = c.post("/api/missions", json={"name": "logged", "scenario": small_scenario(1, 15.0)})
        assert r.status_code == 201, r.text
        mid = r.json()["id"]
        assert c.get(f"/api/missions/{mid}/uavs/uav1/tlog").status_code == 404  # not uploaded
        t0 = time.time()
        assert c.post(f"/api/missions/{mid}/upload", json={}).status_code == 202
        wait_until(lambda: c.get(f"/api/missions/{mid}").json()["status"] == "uploaded", 30, "up")
        ready_to_start(c, mid)
        assert c.post(f"/api/missions/{mid}/start").status_code == 202, "start"
        wait_until(
            lambda: c.get(f"/api/missions/{mid}").json()["status"] == "completed", 90, "completed"
        )
        listed = c.get(f"/api/missions/{mid}/tlogs").json()
        assert [x["uav"] for x in listed] == ["uav1"] and listed[0]["bytes"] > 1000
        r = c.get(listed[0]["url"])
        assert r.status_code == 200, r.text
        assert r.headers["content-type"] == "application/octet-stream"
        assert f"mission{mid}-uav1.tlog" in r.headers["content-disposition"]
        r404 = c.get(f"/api/missions/{mid}/uavs/uav9/tlog")
        assert r404.status_code == 404 and "has no UAV 'uav9'" in r404.json()["detail"]
        assert c.get("/api/missions/999/uavs/uav1/tlog").status_code == 404
        health = c.get("/api/health").json()
    path = tmp_path / "flight.tlog"
    path.write_bytes(r.content)
    log = mavutil.mavlink_connection(str(path))  # pymavlink's own tlog reader
    kinds: dict[str, int] = {}
    stamps, states = [], []
    while (m := log.recv_match()) is not None:
        if m.get_type() == "BAD_DATA":
            continue
        assert m.get_srcSystem() == 1  # only this mission's vehicle is in its log
        kinds[m.get_type()] = kinds.get(m.get_type(), 0) + 1
        stamps.append(m._timestamp)
        if m.get_type() == "MISSION_CURRENT":
            states.append(m.mission_state)
    assert kinds.get("HEARTBEAT", 0) > 3 and kinds.get("GLOBAL_POSITION_INT", 0) > 20, kinds
    assert kinds.get("MISSION_ITEM_REACHED", 0) >= 2, kinds
    assert stamps == sorted(stamps) and t0 - 1 <= stamps[0] <= stamps[-1] <= time.time()
    assert mavutil.mavlink.MISSION_STATE_COMPLETE in states  # the flight to its end
    disk = health["disk"]
    assert disk["parts"]["flight_logs"] >= listed[0]["bytes"] and disk["parts"]["database"] > 0
    assert disk["bytes"] == sum(disk["parts"].values())


def _seed_old_and_recent(data) -> tuple[int, int]:
    store = Store.open(data)
    ids = []
    for name, age_days in (("old", 40), ("recent", 2)):
        mid = store.create_mission(name, None, {})["id"]
        ended = datetime.now(UTC) - timedelta(days=age_days)
        store.update_mission(mid, status="completed", ended_at=ended)
        for i in range(3):
            p = data / "captures" / str(mid) / "1" / f"{i}.png"
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_bytes(b"\x89PNG" + bytes(1000))
            store.upsert_capture(mid, 1, i, state="downloaded", file_path=str(p), lat=51, lon=0)
        ids.append(mid)
    store.close()
    return ids[0], ids[1]


def test_retention_deletes_the_images_of_old_missions_only(tmp_path):
    data = tmp_path / "data"
    old, recent = _seed_old_and_recent(data)
    before = usage(data)
    assert before["parts"]["images"] == 6 * 1004 and before["files"] >= 6
    store = Store.open(data)
    out = prune_images(store, data, days=30)
    assert out == {"missions": [old], "files": 3, "bytes": 3012}
    assert not (data / "captures" / str(old)).exists()
    assert len(list((data / "captures" / str(recent)).rglob("*.png"))) == 3
    assert all(r["error"] == PRUNED for r in store.list_captures(old))
    assert all(r["error"] is None for r in store.list_captures(recent))
    assert prune_images(store, data, days=30)["missions"] == []  # nothing more to do
    assert prune_images(store, data, days=1)["missions"] == [recent]
    store.close()
    assert usage(data)["parts"]["images"] == 0
    assert human(825_300_000) == "825.3 MB" and human(512) == "512 B"
    assert describe(usage(data)).startswith(f"data dir {data.resolve()}: ")


def test_the_service_prunes_at_start_and_tells_its_disk_use(service, tmp_path):
    data = tmp_path / "data"  # the first service of the fixture uses this data dir
    old, _ = _seed_old_and_recent(data)
    svc = service(keep_images_days=30)
    with svc.client() as c:
        events = wait_until(
            lambda: [e for e in c.get("/api/events?limit=5000").json()
                     if e["kind"] == "images_pruned"],
            15,
            "images_pruned",
        )  # fmt: skip
        assert events[0]["detail"] == {"missions": [old], "files": 3, "bytes": 3012, "days": 30.0}
        storage = c.get("/api/storage").json()
        assert storage["keep_images_days"] == 30.0
        assert storage["disk"]["parts"]["images"] == 3 * 1004
        assert c.get("/api/health").json()["disk"]["path"] == str(data.resolve())
        cap = c.get(f"/api/missions/{old}/captures").json()[0]
        r = c.get(f"/api/missions/{old}/captures/{cap['id']}/image")
        assert r.status_code == 404 and "retention" in r.json()["detail"]
