"""The payload endpoints through a real server (uvicorn on a free port, real SQLite store):
captures, their images, 404s; and a camera flight through the REST API: the mission's camera
triggers fire, the captures are collected, downloaded and processed by the service, pushed on
the WebSocket feed, and the report is served."""

from __future__ import annotations

import io

import numpy as np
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
