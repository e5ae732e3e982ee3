"""The emulated camera over real sockets: pymavlink as the GCS on UDP, images over HTTP."""

from __future__ import annotations

import http.client
import io
import json
import math
import socket
import threading
import time

import numpy as np
import pytest
from PIL import Image
from pymavlink.dialects.v20 import ardupilotmega as M

from tests.sim_vehicle.helpers import HOME, Gcs, SimProcess, free_port, upload
from tests.sim_vehicle.test_camera_render import quat_matrix
from tests.sim_vehicle.test_camera_truth import write_plant

CAM = 100


class CamSim(SimProcess):
    """SimProcess that also keeps the CAMERA lines."""

    def _read_stdout(self) -> None:
        self.camera_lines: list[str] = []
        for line in self.proc.stdout:
            if line.startswith("CAMERA"):
                self.camera_lines.append(line.strip())
            elif line.startswith("READY"):
                self.ready.append(line.strip())


def start(tmp_path, *extra: str):
    gcs = Gcs(free_port())
    sim = CamSim(
        "--connect", f"udpout:127.0.0.1:{gcs.port}", "--camera", "boson640", "--plant",
        write_plant(tmp_path), "--plant-name", "Test", "--defects", "6", "--seed", "4", *extra,
    )  # fmt: skip
    assert gcs.recv("HEARTBEAT", 10, cond=lambda m: m.get_srcComponent() == CAM) is not None
    line = sim.camera_lines[0]
    port = int(line.split("images=http://127.0.0.1:")[1].split("/")[0])
    return sim, gcs, port


@pytest.fixture(scope="module")
def camsim(tmp_path_factory):
    sim, gcs, port = start(tmp_path_factory.mktemp("cam"))
    yield sim, gcs, port
    sim.stop()
    gcs.close()


def cmd(gcs, command, *params, comp=CAM):
    p = [*params, *([0.0] * (7 - len(params)))]
    gcs.send(M.MAVLink_command_long_message(1, comp, command, 0, *p))
    return gcs.recv("COMMAND_ACK", 3, cond=lambda m: m.command == command)


def test_camera_heartbeat_and_information(camsim):
    sim, gcs, port = camsim
    assert sim.camera_lines == [
        f"CAMERA sysid=1 compid=100 images=http://127.0.0.1:{port}/sys1/ "
        f"truth=http://127.0.0.1:{port}/truth.geojson"
    ]
    hb = gcs.recv("HEARTBEAT", 3, cond=lambda m: m.get_srcComponent() == CAM)
    assert hb.type == M.MAV_TYPE_CAMERA and hb.autopilot == M.MAV_AUTOPILOT_INVALID
    for request in ((M.MAV_CMD_REQUEST_MESSAGE, 259), (M.MAV_CMD_REQUEST_CAMERA_INFORMATION, 1)):
        ack = cmd(gcs, *request)
        assert ack.result == M.MAV_RESULT_ACCEPTED and ack.get_srcComponent() == CAM
        info = gcs.recv("CAMERA_INFORMATION", 3)
        assert info.get_srcComponent() == CAM
        assert (info.resolution_h, info.resolution_v) == (640, 512)
        assert info.sensor_size_h == pytest.approx(7.68) and info.sensor_size_v == pytest.approx(
            6.144
        )
        assert info.focal_length == pytest.approx(13.6)
        assert info.flags & M.CAMERA_CAP_FLAGS_CAPTURE_IMAGE and info.cam_definition_uri == ""
    # broadcast: the camera answers, the autopilot stays quiet (one ACK only)
    gcs.send(
        M.MAVLink_command_long_message(1, 0, M.MAV_CMD_REQUEST_MESSAGE, 0, 259, 0, 0, 0, 0, 0, 0)
    )
    acks = [m for m in gcs.collect(0.5) if m.get_type() == "COMMAND_ACK"]
    assert [(a.get_srcComponent(), a.result) for a in acks] == [(CAM, 0)]
    assert cmd(gcs, M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_UNSUPPORTED


def test_capture_resend_nack_and_http_download(camsim):
    _, gcs, port = camsim
    ack = cmd(gcs, M.MAV_CMD_IMAGE_START_CAPTURE, 0, 0, 1)
    assert ack.result == M.MAV_RESULT_ACCEPTED and ack.get_srcComponent() == CAM
    cap = gcs.recv("CAMERA_IMAGE_CAPTURED", 3)
    fb = gcs.recv("CAMERA_FEEDBACK", 3)
    assert cap.capture_result == 1 and fb.img_idx == cap.image_index
    assert cap.file_url == f"http://127.0.0.1:{port}/sys1/{cap.image_index:05d}.png"
    lat, lon = cap.lat / 1e7, cap.lon / 1e7
    assert abs(lat - HOME.lat0) < 1e-5 and abs(lon - HOME.lon0) < 1e-5
    assert cap.alt == 650000 and cap.relative_alt == 0
    # re-send by index; NACK for one never taken
    ack = cmd(gcs, M.MAV_CMD_REQUEST_MESSAGE, 263, cap.image_index)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    again = gcs.recv("CAMERA_IMAGE_CAPTURED", 3)
    assert again.to_dict() == cap.to_dict()
    assert cmd(gcs, M.MAV_CMD_REQUEST_MESSAGE, 263, 9999).result == M.MAV_RESULT_FAILED
    # interval capture: 3 images 0.5 s (sim) apart, the first at once
    assert cmd(gcs, M.MAV_CMD_IMAGE_START_CAPTURE, 0, 0.5, 3).result == M.MAV_RESULT_ACCEPTED
    three = [gcs.recv("CAMERA_IMAGE_CAPTURED", 3) for _ in range(3)]
    assert [c.image_index for c in three] == [cap.image_index + k for k in (1, 2, 3)]
    gaps = np.diff([c.time_boot_ms for c in three])
    assert np.all(np.abs(gaps - 500) <= 10), gaps
    assert gcs.recv("CAMERA_IMAGE_CAPTURED", 0.5) is None  # the count is respected
    # camera commands to the autopilot work too (ArduPilot's way), ACKed by the autopilot
    ack = cmd(gcs, M.MAV_CMD_DO_SET_CAM_TRIGG_DIST, 0, 0, 1, comp=1)
    assert ack.result == M.MAV_RESULT_ACCEPTED and ack.get_srcComponent() == 1
    one = gcs.recv("CAMERA_IMAGE_CAPTURED", 3)
    assert one.image_index == cap.image_index + 4 and one.get_srcComponent() == CAM
    # download over HTTP: 16-bit PNG with the metadata chunk; keep-alive connection
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    conn.request("GET", f"/sys1/{cap.image_index:05d}.png")
    r = conn.getresponse()
    body = r.read()
    assert r.status == 200 and r.getheader("Content-Type") == "image/png"
    im = Image.open(io.BytesIO(body))
    assert im.mode == "I;16" and im.size == (640, 512)
    meta = json.loads(im.text["capture"])
    assert meta["system"] == 1 and meta["index"] == cap.image_index
    assert meta["lat"] == pytest.approx(lat, abs=1e-7) and meta["q"] == pytest.approx(cap.q)
    assert meta["camera"]["focal_mm"] == 13.6
    k = np.asarray(im, dtype=float) / 100.0
    assert 270 < np.median(k) < 330  # a sitting vehicle sees the ground under it
    conn.request("GET", "/sys1/99999.png")
    r = conn.getresponse()
    assert r.status == 404 and r.read()
    conn.request("HEAD", f"/sys1/{cap.image_index:05d}.png")
    r = conn.getresponse()
    assert r.status == 200 and int(r.getheader("Content-Length")) == len(body) and not r.read()
    conn.request("GET", "/truth.geojson")
    r = conn.getresponse()
    doc = json.loads(r.read())
    assert r.status == 200 and r.getheader("Content-Type") == "application/geo+json"
    assert sum(f["properties"]["role"] == "defect" for f in doc["features"]) == 6
    conn.request("POST", "/truth.geojson")
    assert conn.getresponse().status == 405
    conn.close()


def test_http_server_survives_garbage_and_parallel_clients(camsim):
    _, _, port = camsim
    with socket.create_connection(("127.0.0.1", port), timeout=5) as s:
        s.sendall(b"NONSENSE\r\n\r\n")
        assert s.recv(100).startswith(b"HTTP/1.1 400")
    results = []

    def get():
        c = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
        c.request("GET", "/sys1/00000.png", headers={"Connection": "close"})
        r = c.getresponse()
        results.append((r.status, len(r.read())))
        c.close()

    threads = [threading.Thread(target=get) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(15)
    assert len(results) == 4 and len({r for r in results}) == 1 and results[0][0] == 200


def do_item(seq, command, *params):
    p = [*params, *([0.0] * (4 - len(params)))][:4]
    x = round(params[4]) if len(params) > 4 else 0
    z = params[6] if len(params) > 6 else 0.0
    return M.MAVLink_mission_item_int_message(
        1, 1, seq, M.MAV_FRAME_MISSION, command, 0, 1, *p, x, 0, z, 0
    )


def wp(seq, command, x, y, z):
    lat, lon, _ = HOME.to_global(x, y)
    return M.MAVLink_mission_item_int_message(
        1, 1, seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command, 0, 1, 0, 0, 0, 0,
        round(lat * 1e7), round(lon * 1e7), z, 0,
    )  # fmt: skip


def test_distance_trigger_in_flight_spacing_and_off(tmp_path):
    sim, gcs, _ = start(tmp_path, "--speedup", "10")
    try:
        W = M.MAV_CMD_NAV_WAYPOINT
        items = [
            wp(0, W, 0, 0, 0),  # home (ArduPilot item 0)
            wp(1, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 10),
            do_item(2, M.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, -90, 0, math.nan, math.nan, 0),
            wp(3, W, 0, 10, 10),
            do_item(4, M.MAV_CMD_DO_SET_CAM_TRIGG_DIST, 5.0, 0, 0),
            wp(5, W, 0, 50, 10),
            do_item(6, M.MAV_CMD_DO_SET_CAM_TRIGG_DIST, 0.0, 0, 0),
            wp(7, W, 0, 62, 10),
            wp(8, W, 12, 62, 10),
        ]
        assert upload(gcs, items).type == M.MAV_MISSION_ACCEPTED
        time.sleep(0.3)  # pre-arm: 2 s sim
        base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        assert cmd(gcs, M.MAV_CMD_DO_SET_MODE, base, 5, comp=1).result == 0  # LOITER
        assert cmd(gcs, M.MAV_CMD_COMPONENT_ARM_DISARM, 1, comp=1).result == 0
        assert cmd(gcs, M.MAV_CMD_MISSION_START, comp=1).result == 0
        caps, deadline = [], time.monotonic() + 30
        while time.monotonic() < deadline:
            m = gcs.recv(("CAMERA_IMAGE_CAPTURED", "MISSION_ITEM_REACHED"), 2)
            if m is None:
                continue
            if m.get_type() == "CAMERA_IMAGE_CAPTURED":
                caps.append(m)
            elif m.seq == 8:
                break
        else:
            pytest.fail(f"mission not flown; {len(caps)} captures")
        caps += [m for m in gcs.collect(1.0) if m.get_type() == "CAMERA_IMAGE_CAPTURED"]
    finally:
        sim.stop()
        gcs.close()
    xy = np.array([HOME.to_local(c.lat / 1e7, c.lon / 1e7)[:2] for c in caps])
    assert 7 <= len(caps) <= 8, xy
    assert [c.image_index for c in caps] == list(range(len(caps)))
    spacing = np.hypot(*np.diff(xy, axis=0).T)
    assert np.all(np.abs(spacing - 5.0) <= 0.5), spacing
    assert xy[0, 1] == pytest.approx(15.0, abs=0.5)  # 5 m after the item that enabled it
    assert xy[:, 1].max() <= 50.5 and np.abs(xy[:, 0]).max() < 0.5  # none after the off item
    for c in caps:
        r = quat_matrix(c.q)
        assert r[2, 0] > 0.999  # the gimbal item: nadir
        assert -r[0, 2] > 0.99  # image up (-z_cam) = north = the vehicle's heading
        assert c.relative_alt == pytest.approx(10000, abs=300)
