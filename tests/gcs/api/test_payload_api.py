"""The payload endpoints through a real server (uvicorn on a free port, real SQLite store):
captures, their images, 404s; and a camera flight through the REST API: the mission's camera
triggers fire, the captures are collected, downloaded and processed by the service, pushed on
the WebSocket feed, and the report is served."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from gcs.store import Store


def png(value: int) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(np.full((4, 6), value, dtype=np.uint16)).save(buf, format="PNG")
    return buf.getvalue()


def seed(data_dir, with_image: bool = True) -> tuple[int, list[dict]]:
    store = Store.open(data_dir)
    mid = store.create_mission("seeded", None, {})["id"]
    rows = []
    for i in range(3):
        path = data_dir / "captures" / str(mid) / "2" / f"{i}.png"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(png(30000 + i))
        fields = {"lat": 51.0 + i * 1e-5, "lon": -1.0, "relative_alt": 20.0, "uav": "uav1"}
        if with_image or i:
            fields.update(state="downloaded", file_path=str(path))
        rows.append(store.upsert_capture(mid, 2, i, **fields))
    other = store.create_mission("other", None, {})["id"]
    rows.append(store.upsert_capture(other, 2, 0, lat=0.0, lon=0.0))
    store.close()
    return mid, rows


def test_captures_and_images(service, tmp_path):
    mid, rows = seed(tmp_path / "data", with_image=False)
    svc = service()
    with svc.client(auth=False) as c:
        got = c.get(f"/api/missions/{mid}/captures")
        assert got.status_code == 200
        body = got.json()
        assert [r["image_index"] for r in body] == [0, 1, 2]
        assert body[1]["state"] == "downloaded" and body[1]["uav"] == "uav1"
        assert c.get(f"/api/missions/{mid}/captures?system=3").json() == []
        r = c.get(f"/api/missions/{mid}/captures/{rows[1]['id']}/image")
        assert r.status_code == 200 and r.headers["content-type"] == "image/png"
        assert r.content == png(30001)
        r = c.get(f"/api/missions/{mid}/captures/{rows[0]['id']}/image")  # not downloaded
        assert r.status_code == 404 and "no image yet" in r.json()["detail"]
        r = c.get(f"/api/missions/{mid}/captures/{rows[3]['id']}/image")  # another mission's
        assert r.status_code == 404 and "has no capture" in r.json()["detail"]
        assert c.get("/api/missions/999/captures").status_code == 404
        r = c.get(f"/api/missions/{mid}/captures/0/image")
        assert r.status_code == 422


def region_scenario(region: str = "4") -> tuple[dict, tuple[float, float]]:
    """West Kingsmill's region ``region`` as a scenario (local metres, origin), and the first
    UAV's start (lat, lon) for the emulator's home."""
    from dataclasses import replace

    from gcs.geo import LocalFrame
    from gcs.mission.scenario_io import plant_scenario

    sc = plant_scenario("West Kingsmill", n_uavs=1, lane_width=5.0)
    sc = replace(sc, regions=[r for r in sc.regions if str(r.id) == region])
    d = sc.to_dict()
    lon, lat = LocalFrame(sc.origin).to_wgs84(*sc.uavs[0].start)
    return d, (float(lat), float(lon))


def camera_emulator(port: int, home, tmp_path, defects: int = 5):
    import json
    import subprocess
    import sys

    from gcs.mission.scenario_io import _plants

    feats = [
        f
        for f in _plants()["West Kingsmill Farm Solar Park"]
        if str(f["properties"]["region"]) == "4"
    ]
    plant = tmp_path / "plant.geojson"
    plant.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    cmd = [
        sys.executable,
        "-m",
        "sim_vehicle",
        "--count",
        "1",
        "--home",
        f"{home[0]},{home[1]},0",
        "--connect",
        f"udpout:127.0.0.1:{port}",
        "--speedup",
        "20",
        "--camera",
        "boson640",
        "--plant",
        str(plant),
        "--defects",
        str(defects),
        "--seed",
        "5",
        "--truth",
        str(tmp_path / "truth.geojson"),
    ]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


@pytest.mark.slow
def test_a_camera_mission_through_the_api(service, tmp_path):
    from tests.gcs.api.helpers import ready_to_start, wait_until
    from tests.gcs.api.test_lifecycle import Feed

    svc = service()
    scenario, home = region_scenario()
    proc = camera_emulator(svc.link_port, home, tmp_path)
    feed = Feed(svc.ws)
    try:
        with svc.client() as c:
            wait_until(lambda: len(c.get("/api/vehicles").json()) == 1, 30, "the vehicle")
            options = {"camera": "boson640", "altitude": 20, "overlap": {"side": 0.3, "front": 0.6}}
            r = c.post(
                "/api/missions", json={"name": "thermal", "scenario": scenario, "options": options}
            )
            assert r.status_code == 201, r.text
            mid = r.json()["id"]
            assert c.post(f"/api/missions/{mid}/upload", json={}).status_code == 202
            wait_until(
                lambda: c.get(f"/api/missions/{mid}").json()["status"] == "uploaded", 30, "uploaded"
            )
            ready_to_start(c, mid)
            assert c.post(f"/api/missions/{mid}/start").status_code == 202
            seen, partial = [], []  # (status, payload progress) while it flies; partial reports

            def completed() -> bool:
                p = c.get(f"/api/missions/{mid}/payload/progress").json()
                status = c.get(f"/api/missions/{mid}").json()["status"]
                seen.append((status, p))
                if status == "flying" and p["analysed"] and not partial:
                    partial.append(c.get(f"/api/missions/{mid}/report").json())
                    partial.append(c.get(f"/api/missions/{mid}/report.html").text)
                return status == "completed"

            wait_until(completed, 90, "completed", every=0.3)
            # issue 12: the progress moves while it flies (k of N), a report then is partial
            flying = [p for s, p in seen if s == "flying"]
            assert flying and all(p["phase"] == "collecting" for p in flying)
            counts = [p["analysed"] for _, p in seen]
            assert counts == sorted(counts) and len(set(counts)) >= 2, counts
            assert all(p["analysed"] <= p["images"] for _, p in seen)
            assert partial, "no report asked while the images were analysed in flight"
            assert partial[0]["partial"] is True and partial[0]["progress"]["phase"] == "collecting"
            assert "Partial report" in partial[1]
            done = wait_until(
                lambda: [
                    e
                    for e in c.get(f"/api/events?mission_id={mid}").json()
                    if e["kind"] in ("payload_processed", "payload_failed")
                ],
                60,
                "payload processed",
            )
            assert done[0]["kind"] == "payload_processed", done
            caps = c.get(f"/api/missions/{mid}/captures").json()
            assert len(caps) > 10 and all(x["state"] == "downloaded" for x in caps)
            assert [x["image_index"] for x in caps] == list(range(len(caps)))
            assert all(x["footprint"] and x["analysis"] is not None for x in caps)
            assert all(x["uav"] == "uav1" and x["mission_item"] is not None for x in caps)
            img = c.get(f"/api/missions/{mid}/captures/{caps[3]['id']}/image")
            assert img.status_code == 200 and img.content.startswith(b"\x89PNG")
            summary = done[0]["detail"]
            assert summary["captures"] == len(caps) and summary["findings"] >= 5
            assert summary["inspected_fraction"] >= 0.99
            rep = c.get(f"/api/missions/{mid}/report")
            assert rep.status_code == 200, rep.text
            doc = rep.json()
            assert doc["mission"]["id"] == mid and len(doc["findings"]) == summary["findings"]
            assert doc["partial"] is False and doc["progress"]["phase"] == "done"
            final = c.get(f"/api/missions/{mid}/payload/progress").json()
            assert final["complete"] and final["analysed"] == len(caps) and final["pending"] == 0
            assert final["report"]["k"] == final["report"]["of"] == 4
            geo = c.get(f"/api/missions/{mid}/report.geojson")
            assert geo.headers["content-type"].startswith("application/geo+json")
            roles = {f["properties"].get("role") for f in geo.json()["features"]}
            assert {"region", "footprint"} <= roles
            page = c.get(f"/api/missions/{mid}/report.html")
            assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
            assert "<svg" in page.text and "data:image/png;base64," in page.text
            assert "Partial report" not in page.text
            assert c.get("/api/missions/999/report").status_code == 404
        wait_until(lambda: len(feed.of("finding")) >= 5, 10, "finding messages")
        progress = [m["progress"] for m in feed.of("payload_progress")]
        assert progress and all(p["mission_id"] == mid for p in progress)
        assert [p["analysed"] for p in progress] == sorted(p["analysed"] for p in progress)
        phases = [p["phase"] for p in progress]
        assert {"collecting", "analysing", "report"} <= set(phases) and phases[-1] == "done"
        steps = [p["report"]["step"] for p in progress if p["phase"] == "report"]
        assert steps == ["findings", "storing", "coverage", "summary"], steps
        pushed = feed.of("capture")
        assert {m["capture"]["image_index"] for m in pushed} == set(range(len(caps)))
        assert all(m["capture"]["mission_id"] == mid and m["capture"]["footprint"] for m in pushed)
        # each capture is pushed when reported (footprint from the pose, no analysis yet),
        # then again when analysed; the live footprints keep up with the flight
        msgs = list(feed.messages)
        done_at = next(
            i
            for i, m in enumerate(msgs)
            if m["type"] == "mission"
            and m["mission"]["id"] == mid
            and m["mission"]["status"] == "completed"
        )
        flying = [m["capture"] for m in msgs[:done_at] if m["type"] == "capture"]
        reported = [x for x in flying if x["state"] == "reported"]
        assert reported and all(x["footprint"] and x["detections"] is None for x in reported)
        by_index = {x["image_index"]: x for x in caps}
        for x in reported:  # the footprint at report time is the one the analysis stored
            ring = np.asarray(by_index[x["image_index"]]["footprint"])
            assert np.allclose(np.asarray(x["footprint"]), ring, atol=1e-9)
        # every capture reported in flight was on the feed, with its footprint, by completion
        assert {x["image_index"] for x in reported} == set(range(len(caps)))
        analysed = [m["capture"] for m in pushed if m["capture"]["state"] == "downloaded"]
        assert {x["image_index"] for x in analysed} == set(range(len(caps)))
        assert all(x["detections"] is not None for x in analysed)
        assert sum(x["detections"] for x in analysed) >= 5
    finally:
        feed.close()
        proc.terminate()
        proc.wait(10)


def test_the_service_downloads_after_a_restart_what_was_left_reported(service, tmp_path):
    """Captures reported before a restart (never downloaded) are fetched when it starts."""
    from tests.gcs.api.helpers import wait_until
    from tests.gcs.payload.test_collector import ImageServer

    data = tmp_path / "data"
    store = Store.open(data)
    mid = store.create_mission("restarted", None, {})["id"]
    with ImageServer(fail_first=1) as images:
        for i in range(3):
            store.upsert_capture(mid, 4, i, file_url=images.url(4, i), lat=51.0, lon=-1.0)
        store.close()
        svc = service()
        with svc.client(auth=False) as c:

            def all_downloaded():
                got = c.get(f"/api/missions/{mid}/captures").json()
                return got if got and all(r["state"] == "downloaded" for r in got) else None

            rows = wait_until(all_downloaded, 20, "downloads after the restart")
            assert len(rows) == 3 and all(images.hits[f"/sys4/0000{i}.png"] == 2 for i in range(3))
            r = c.get(f"/api/missions/{mid}/captures/{rows[2]['id']}/image")
            assert r.status_code == 200 and r.content.startswith(b"\x89PNG")


def test_camera_presets(service):
    """GET /api/cameras: every preset of gcs.planning.camera with its optics; each key plans."""
    import math

    from gcs.planning.camera import PRESETS, camera_from

    svc = service()
    with svc.client(auth=False) as c:
        r = c.get("/api/cameras")
        assert r.status_code == 200
        body = r.json()
    assert [x["key"] for x in body] == list(PRESETS)
    boson = next(x for x in body if x["key"] == "boson640")
    assert boson["name"] == "FLIR Boson 640 13.6mm"
    assert boson["resolution"] == [640, 512] and boson["sensor_mm"] == [7.68, 6.144]
    assert boson["focal_mm"] == 13.6 and boson["pixel_pitch_um"] == 12.0
    assert boson["hfov_deg"] == pytest.approx(2 * math.degrees(math.atan(7.68 / 27.2)), abs=1e-3)
    assert boson["vfov_deg"] == pytest.approx(2 * math.degrees(math.atan(6.144 / 27.2)), abs=1e-3)
    for x in body:  # the name is accepted as well as the key
        assert camera_from(x["name"]) == camera_from(x["key"]) == PRESETS[x["key"]]
        assert x["hfov_deg"] > x["vfov_deg"] > 0


@pytest.mark.parametrize("form", [False, True])
def test_an_overlap_percentage_gets_a_hint(service, form):
    """overlap 30 (a percentage) or 1.0 are 422s that say what to give, as JSON or multipart."""
    import json

    scenario, _ = region_scenario()
    svc = service()
    cases = [
        ({"side": 30}, "options.overlap.side", "a percentage? use 0.3"),
        ({"side": 0.3, "front": 60}, "options.overlap.front", "a percentage? use 0.6"),
        ({"front": 1.0}, "options.overlap.front", "outside [0, 0.95]"),
    ]
    with svc.client() as c:
        for overlap, field, hint in cases:
            options = {"camera": "boson640", "overlap": overlap}
            if form:
                r = c.post(
                    "/api/missions",
                    files={"file": ("s.json", json.dumps(scenario).encode(), "application/json")},
                    data={"options": json.dumps(options)},
                )
            else:
                r = c.post("/api/missions", json={"scenario": scenario, "options": options})
            assert r.status_code == 422, r.text
            body = r.json()
            assert body["field"] == field and hint in body["detail"], body
            assert "give a fraction of the image" in body["detail"]
        r = c.post("/api/missions", json={"scenario": scenario, "options": {
            "camera": "boson640", "overlap": {"side": -0.1}}})  # fmt: skip
        assert r.status_code == 422 and r.json()["field"] == "body.options.overlap.side"
        assert c.get("/api/missions").json() == []
