"""Autopilot behaviour with the real flight core: failsafes, parameters that change behaviour,
mission items, arming rules. In-process (sans-IO), so sim time runs as fast as the core."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from sim_vehicle.missions import MissionItem
from tests.sim_vehicle.flight import Flight
from tests.sim_vehicle.helpers import HOME

M = mav


def item(seq, cmd, x=0.0, y=0.0, z=10.0, p1=0.0, p2=0.0, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
    lat, lon, _ = HOME.to_global(x, y)
    xy = (round(lat * 1e7), round(lon * 1e7)) if (x or y) else (0, 0)
    return MissionItem(seq, frame, cmd, 0, 1, p1, p2, 0.0, 0.0, *xy, z)


def load(fl: Flight, body: list) -> None:
    """Store `body` (items without seq) with ArduPilot's home item in front when needed."""
    items = [item(0, M.MAV_CMD_NAV_WAYPOINT, z=0.0)] if fl.persona.home_is_item0 else []
    items += [it.with_seq(len(items) + k) for k, it in enumerate(body)]
    fl.ap.store.replace(0, items)


# ---------------------------------------------------------------------- GCS failsafe
@pytest.mark.parametrize("persona", ["ardupilot", "px4"])
def test_gcs_heartbeat_loss_triggers_rtl_and_lands_home(persona):
    if persona == "ardupilot":
        params = {"FS_GCS_ENABLE": 1, "FS_GCS_TIMEOUT": 2, "RTL_ALT": 1200}
    else:
        params = {"NAV_DLL_ACT": 2, "COM_DL_LOSS_T": 2, "RTL_RETURN_ALT": 12}
    fl = Flight(persona, params)
    fl.heartbeats = (255, M.MAV_TYPE_GCS)
    fl.takeoff(10)
    fl.ap.reposition((25.0, 10.0, 10.0), None)
    assert fl.run(20, until=lambda f: math.dist(f.pos, (25, 10, 10)) < 0.5)
    assert fl.ap.internal_mode != "rtl"
    fl.heartbeats = None  # the link dies
    assert fl.run(5, until=lambda f: f.ap.internal_mode == "rtl")
    assert 2.0 <= fl.t - fl.ap.last_gcs_heartbeat <= 2.1  # FS_GCS_TIMEOUT after the last one
    assert any("GCS Failsafe" in t for t in fl.texts)
    assert fl.run(90, until=lambda f: f.landed_disarmed())
    assert math.hypot(fl.pos[0], fl.pos[1]) < 1.0  # at home
    assert fl.max_alt >= 11.5  # climbed to the RTL altitude


def test_only_sysid_mygcs_heartbeats_count():
    fl = Flight("ardupilot", {"FS_GCS_ENABLE": 1, "FS_GCS_TIMEOUT": 2})
    fl.heartbeats = (255, M.MAV_TYPE_GCS)
    fl.takeoff(8)
    fl.heartbeats = (42, M.MAV_TYPE_GCS)  # another GCS keeps talking: not ours
    assert fl.run(4, until=lambda f: f.ap.internal_mode == "rtl")


def test_gcs_failsafe_disabled_by_default():
    fl = Flight("ardupilot")
    fl.heartbeats = (255, M.MAV_TYPE_GCS)
    fl.takeoff(8)
    fl.heartbeats = None
    assert not fl.run(10, until=lambda f: f.ap.internal_mode != "guided")


def test_gcs_failsafe_land_action():
    fl = Flight("ardupilot", {"FS_GCS_ENABLE": 5, "FS_GCS_TIMEOUT": 1})
    fl.heartbeats = (255, M.MAV_TYPE_GCS)
    fl.takeoff(6)
    fl.heartbeats = None
    assert fl.run(3, until=lambda f: f.ap.internal_mode == "land")
    assert fl.run(60, until=lambda f: f.landed_disarmed())


# ---------------------------------------------------------------------- battery failsafe
def test_battery_low_rtl_then_critical_land():
    fl = Flight("ardupilot", {"RTL_ALT": 1000, "RTL_LOIT_TIME": 0})
    fl.takeoff(10)
    fl.ap.reposition((60.0, 0.0, 10.0), None)
    assert fl.run(30, until=lambda f: math.dist(f.pos, (60, 0, 10)) < 0.5)
    used = fl.fleet.battery(0).consumed_mah
    cap = fl.ap.setting("batt_capacity")
    assert fl.link.params.set("BATT_LOW_MAH", cap - used - 2)  # ~2 s of hover away
    assert fl.link.params.set("BATT_CRT_MAH", cap - used - 8)
    assert fl.run(10, until=lambda f: f.ap.internal_mode == "rtl")
    assert any("Battery low" in t for t in fl.texts)
    assert fl.run(20, until=lambda f: f.ap.internal_mode == "land")
    assert any("Battery critical" in t for t in fl.texts)
    assert fl.run(60, until=lambda f: f.landed_disarmed())
    assert math.hypot(fl.pos[0], fl.pos[1]) > 10.0  # critical: landed on the way, not home


def test_px4_battery_critical_lands():
    fl = Flight("px4", {"COM_LOW_BAT_ACT": 2})
    fl.takeoff(8)
    used = fl.fleet.battery(0).consumed_mah
    # a tiny configured capacity: the estimate drops through 15 % and 7 % within seconds
    assert fl.link.params.set("BAT1_CAPACITY", used / 0.9)
    assert fl.run(30, until=lambda f: f.ap.internal_mode == "land")
    assert any("Battery low" in t for t in fl.texts) and any(
        "Battery critical" in t for t in fl.texts
    )
    assert fl.run(60, until=lambda f: f.landed_disarmed())


# ---------------------------------------------------------------------- parameters matter
@pytest.mark.parametrize("speed_cms", [300, 800])
def test_wpnav_speed_sets_the_cruise_speed(speed_cms):
    fl = Flight("ardupilot", {"WPNAV_SPEED": speed_cms})
    fl.takeoff(10)
    fl.max_speed = 0.0
    fl.ap.reposition((0.0, 80.0, 10.0), None)
    assert fl.run(60, until=lambda f: math.dist(f.pos, (0, 80, 10)) < 0.5)
    assert fl.max_speed == pytest.approx(speed_cms / 100.0, rel=0.1)


def test_rtl_alt_sets_the_return_altitude():
    fl = Flight("ardupilot", {"RTL_ALT": 2500, "RTL_LOIT_TIME": 0})
    fl.takeoff(5)
    fl.ap.reposition((20.0, 0.0, 5.0), None)
    fl.run(10)
    assert fl.ap.set_mode(fl.mode("RTL")) == M.MAV_RESULT_ACCEPTED
    assert fl.run(120, until=lambda f: f.landed_disarmed())
    assert 24.0 <= fl.max_alt <= 26.0


# ---------------------------------------------------------------------- missions
def test_mission_items_jump_loiter_camera_land():
    W = M.MAV_CMD_NAV_WAYPOINT
    fl = Flight("ardupilot")
    body = [
        item(0, M.MAV_CMD_NAV_TAKEOFF, z=8),
        item(0, M.MAV_CMD_DO_SET_CAM_TRIGG_DIST, p1=5.0, frame=M.MAV_FRAME_MISSION, z=0),
        item(0, W, x=20, y=0, z=8),
        item(0, W, x=20, y=20, z=8),
        item(
            0, M.MAV_CMD_DO_JUMP, p1=3, p2=1, frame=M.MAV_FRAME_MISSION, z=0
        ),  # back to item 3 once
        item(0, M.MAV_CMD_NAV_LOITER_TIME, x=0, y=20, z=8, p1=4.0),
        item(0, M.MAV_CMD_NAV_LAND, x=0.01, y=0, z=0),  # at home (lat = lon = 0 means "here")
    ]
    load(fl, body)
    fl.run(2.5)
    assert fl.ap.set_mode(fl.mode("LOITER")) == 0 and fl.ap.arm() == 0
    assert fl.ap.mission_start() == M.MAV_RESULT_ACCEPTED
    assert fl.run(200, until=lambda f: f.landed_disarmed())
    assert fl.reached == [1, 2, 3, 4, 3, 4, 5, 6, 7]  # a taken DO_JUMP is not "reached"
    assert fl.ap.run.state == M.MISSION_STATE_COMPLETE
    assert math.hypot(fl.pos[0], fl.pos[1]) < 1.0
    # 20 + 20 + 20 + 20 + 20 + 20 m flown with a 5 m trigger distance (+ the LAND leg)
    assert 22 <= fl.cameras <= 32


def test_hold_time_at_waypoint():
    fl = Flight("px4")
    load(
        fl,
        [
            item(0, M.MAV_CMD_NAV_WAYPOINT, x=10, y=0, z=6, p1=5.0),
            item(0, M.MAV_CMD_NAV_WAYPOINT, x=10, y=10, z=6),
        ],
    )
    fl.run(2.5)
    assert fl.ap.set_mode(fl.mode("AUTO.MISSION")) == 0 and fl.ap.arm() == 0  # PX4 arms in mission
    assert fl.run(60, until=lambda f: math.dist(f.pos, (10, 0, 6)) < 0.3)
    t0 = fl.t
    assert fl.run(30, until=lambda f: 0 in f.reached)
    assert 5.0 <= fl.t - t0 <= 7.0  # the 5 s hold (plus settling into the radius)
    assert fl.run(30, until=lambda f: 1 in f.reached)
    assert fl.ap.mode_name == "AUTO.LOITER" and fl.ap.armed  # PX4 holds after the mission


# ---------------------------------------------------------------------- arming rules
def test_prearm_checks_and_disarm_rules():
    fl = Flight("ardupilot")
    assert fl.ap.arm() == M.MAV_RESULT_DENIED  # position estimate not ready yet
    fl.run(2.5)
    load(fl, [item(0, M.MAV_CMD_NAV_TAKEOFF, z=5)])
    assert fl.ap.set_mode(fl.mode("AUTO")) == M.MAV_RESULT_ACCEPTED
    assert fl.ap.arm() == M.MAV_RESULT_DENIED  # ArduCopter does not arm in AUTO
    fl.run(0.01)
    assert any("not armable" in t for t in fl.texts)
    assert fl.ap.arm(force=True) == M.MAV_RESULT_ACCEPTED
    fl.run(6)
    assert fl.pos[2] > 3.0
    assert fl.ap.disarm() == M.MAV_RESULT_DENIED  # not while flying
    assert fl.ap.armed


def test_auto_disarm_when_idle_on_the_ground():
    fl = Flight("ardupilot", {"DISARM_DELAY": 3})
    fl.run(2.5)
    assert fl.ap.arm() == M.MAV_RESULT_ACCEPTED
    assert fl.run(5, until=lambda f: not f.ap.armed)
    assert fl.t >= 5.4


def _decoded(msg):
    mk = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    return mk.decode(bytearray(msg.pack(mk)))


def test_guided_fly_here_and_position_target():
    fl = Flight("ardupilot")
    fl.takeoff(8)
    lat, lon, _ = HOME.to_global(15.0, -10.0)
    goto = M.MAVLink_mission_item_int_message(
        1, 1, 0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_WAYPOINT, 2, 1,
        0, 0, 0, 0, round(lat * 1e7), round(lon * 1e7), 12.0, 0,
    )  # fmt: skip
    fl.link.handle(_decoded(goto), wall=fl.t)
    assert fl.run(30, until=lambda f: math.dist(f.pos, (15, -10, 12)) < 0.3)
    lat, lon, alt = HOME.to_global(-5.0, 5.0, 6.0)
    target = M.MAVLink_set_position_target_global_int_message(
        0, 1, 1, M.MAV_FRAME_GLOBAL_INT, 0b0000_1111_1111_1000,
        round(lat * 1e7), round(lon * 1e7), alt, 0, 0, 0, 0, 0, 0, 0, 0,
    )  # fmt: skip
    fl.link.handle(_decoded(target), wall=fl.t)
    assert fl.run(30, until=lambda f: math.dist(f.pos, (-5, 5, 6)) < 0.3)
    assert fl.ap.mode_name == "GUIDED"


@pytest.mark.parametrize("wind", ["none", "strong"])
def test_back_and_forth_mission_tracked_in_wind(wind):
    """The autopilot's setpoints are flyable: the ASMC keeps the vehicle on them, even in the
    strong-wind preset (PAPER_NOTES 3.4), while flying a lawnmower through the mission."""
    fl = Flight("px4", {"MPC_XY_CRUISE": 4.0}, wind=wind)
    lanes = [
        (x, y)
        for k in range(4)
        for x, y in (((8 * k, 0), (8 * k, 40)) if k % 2 == 0 else ((8 * k, 40), (8 * k, 0)))
    ]
    load(
        fl,
        [item(0, M.MAV_CMD_NAV_TAKEOFF, z=15)]
        + [item(0, M.MAV_CMD_NAV_WAYPOINT, x=x + 0.01, y=y, z=15) for x, y in lanes],
    )
    fl.run(2.5)
    assert fl.ap.set_mode(fl.mode("AUTO.MISSION")) == 0 and fl.ap.arm() == 0
    assert fl.run(300, until=lambda f: f.ap.run.state == M.MISSION_STATE_COMPLETE)
    err = fl.errors[200:]  # after the first 2 s of climb
    rms = math.sqrt(sum(e * e for e in err) / len(err))
    assert rms < (0.3 if wind == "none" else 0.5), rms
    assert max(err) < 2.0
