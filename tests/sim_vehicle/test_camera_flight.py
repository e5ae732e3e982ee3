"""The camera in a flight without sockets: the real core, autopilot and camera service, fast.

Mission items reach the camera through the autopilot (DO_SET_CAM_TRIGG_DIST with param3,
IMAGE_START_CAPTURE, DO_MOUNT_CONTROL), and the reported position follows the GPS with noise.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from sim_vehicle.camera.service import CameraService
from sim_vehicle.camera.spec import PRESETS
from sim_vehicle.core.gps import GpsNoise
from sim_vehicle.missions import MissionItem
from tests.sim_vehicle.flight import Flight
from tests.sim_vehicle.helpers import HOME
from tests.sim_vehicle.test_camera_render import quat_matrix

MISSION = M.MAV_FRAME_MISSION


def nav(cmd, x=0.0, y=0.0, z=10.0, p1=0.0):
    lat, lon, _ = HOME.to_global(x, y)
    frame = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    return MissionItem(0, frame, cmd, 0, 1, p1, 0.0, 0.0, 0.0, round(lat * 1e7),
                       round(lon * 1e7), z)  # fmt: skip


def do(cmd, p1=0.0, p2=0.0, p3=0.0, p4=0.0, x=0, z=0.0):
    return MissionItem(0, MISSION, cmd, 0, 1, p1, p2, p3, p4, x, 0, z)


def fly(persona, body, gps=False, seconds=120):
    fl = Flight(persona)
    if gps:
        fl.link.gps = GpsNoise(3, 0)
    cam = CameraService(1, PRESETS["boson640"], HOME, (0.0, 0.0, 0.0), [], gps=fl.link.gps)
    fl.link.attach_camera(cam)
    home = [nav(M.MAV_CMD_NAV_WAYPOINT, z=0.0)] if fl.persona.home_is_item0 else []
    items = [it.with_seq(k) for k, it in enumerate(home + body)]
    fl.ap.store.replace(0, items)
    fl.run(2.5)
    auto = "AUTO" if persona == "ardupilot" else "AUTO.MISSION"
    if persona == "ardupilot":
        assert fl.ap.set_mode(fl.mode("LOITER")) == 0 and fl.ap.arm() == 0
        assert fl.ap.set_mode(fl.mode(auto)) == 0
    else:
        assert fl.ap.set_mode(fl.mode(auto)) == 0 and fl.ap.arm() == 0
    last = len(items) - 1
    assert fl.run(seconds, until=lambda f: last in f.reached)
    return fl, cam


def test_mission_items_drive_the_camera():
    W = M.MAV_CMD_NAV_WAYPOINT
    body = [
        nav(M.MAV_CMD_NAV_TAKEOFF, z=12),
        do(M.MAV_CMD_DO_MOUNT_CONTROL, -90.0, 0.0, 90.0, z=M.MAV_MOUNT_MODE_MAVLINK_TARGETING),
        nav(W, 0, 5, 12),
        do(M.MAV_CMD_DO_SET_CAM_TRIGG_DIST, 4.0, 0.0, 1.0),  # and one image at once
        nav(W, 30, 5, 12),
        do(M.MAV_CMD_DO_SET_CAM_TRIGG_DIST, 0.0),
        do(M.MAV_CMD_IMAGE_START_CAPTURE, 0.0, 1.0, 3.0),  # 3 images 1 s apart (hovering)
        nav(M.MAV_CMD_NAV_LOITER_TIME, 30, 5, 12, p1=4.0),  # hold 4 s
    ]
    fl, cam = fly("px4", body)
    caps = cam.captures
    xy = np.array([HOME.to_local(c.lat, c.lon)[:2] for c in caps])
    dist = [c for c in caps if c.t < caps[-3].t]
    assert len(caps) == len(dist) + 3
    dxy = xy[: len(dist)]
    assert abs(dxy[0, 0]) < 0.5 and abs(dxy[0, 1] - 5) < 0.6  # param3 = 1: one at the corner
    spacing = np.hypot(*np.diff(dxy, axis=0).T)
    assert len(dist) in (8, 9) and np.all(np.abs(spacing - 4.0) < 1e-6 + 0.05), spacing
    timed = caps[-3:]
    assert np.allclose(np.diff([c.t for c in timed]), 1.0, atol=0.011)
    for c in caps:  # DO_MOUNT_CONTROL: nadir, yaw 90 deg to the right of the heading (east)
        r = quat_matrix(c.q)
        assert r[2, 0] > 0.999
    # flying east (PX4 faces the waypoint), the mount's yaw +90: image up points south
    up = -quat_matrix(caps[3].q)[:, 2]  # image up, NED
    assert math.degrees(math.atan2(up[1], up[0])) % 360 == pytest.approx(180.0, abs=2.0)
    assert not fl.cameras  # the autopilot's own CAMERA_TRIGGER is off with a camera attached


def test_reported_position_is_the_noisy_gps():
    body = [
        nav(M.MAV_CMD_NAV_TAKEOFF, z=8),
        do(M.MAV_CMD_DO_SET_CAM_TRIGG_DIST, 3.0),
        nav(M.MAV_CMD_NAV_WAYPOINT, 0, 24, 8),
    ]
    _, cam = fly("ardupilot", body, gps=True)
    assert len(cam.captures) >= 7
    err = np.array(
        [np.subtract(HOME.to_local(c.lat, c.lon)[:2], c.true_pos[:2]) for c in cam.captures]
    )
    off = np.hypot(err[:, 0], err[:, 1])
    assert off.min() > 0.005 and off.max() < 3.0  # the receiver's bias + noise, not the truth
    true = np.array([c.true_pos[:2] for c in cam.captures])
    assert np.allclose(np.hypot(*np.diff(true, axis=0).T), 3.0, atol=0.05)  # truth is exact
