"""Fault injection, end to end: `sim-vehicle --fault SYS:KIND@T` and the loopback control
interface, with a pymavlink GCS on UDP and the control's HTTP JSON (urllib)."""

from __future__ import annotations

import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from sim_vehicle import cli
from tests.sim_vehicle.helpers import HOME_ARG, upload
from tests.sim_vehicle.ops import (
    AUTO,
    GUIDED,
    LAND,
    RTL,
    Control,
    Recorder,
    disarmed,
    heartbeats,
    is_hb,
    out_and_back,
    start_mission,
)
from tests.sim_vehicle.test_battery_ops import ALT, FAST, metres_from_home, remaining

ARM = M.MAV_CMD_COMPONENT_ARM_DISARM
BASE = ["--home", HOME_ARG, "--connect", "udpout:127.0.0.1:14550"]
CUSTOM = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--fault", "1:meteor@5"], "fault kind must be one of"),
        (["--fault", "1:battery:150@5"], "PERCENT in 0..100"),
        (["--fault", "1:battery:x@5"], "PERCENT in 0..100"),
        (["--fault", "1:crash"], "SYS:KIND@SECONDS"),
        (["--fault", "one:crash@5"], "with numbers"),
        (["--fault", "1:crash@-1"], "SECONDS >= 0"),
        (["--fault", "3:crash@5"], "no vehicle 3"),
        (["--fault", "1:link_restore@5"], "fault kind must be one of"),
        (["--swap-after", "-1"], "--swap-after"),
        (["--control-port", "70000"], "--control-port"),
    ],
)
def test_bad_operations_arguments_are_one_line_exit_2(argv, words, capsys):
    with pytest.raises(SystemExit) as e:
        cli.main([*BASE, *argv])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("sim-vehicle: error:") and words in err, err


def test_crash_fault_stops_the_motors_in_flight(sim_gcs):
    _, gcs = sim_gcs(*FAST, "--fault", "1:crash@12")
    rec = Recorder(gcs)
    start_mission(gcs, out_and_back(2000.0, ALT))
    assert rec.text("Motors stopped: crash") is not None
    assert rec.text("Crash: Disarming") is not None
    hb = rec.until(disarmed)
    assert hb is not None and hb.system_status == M.MAV_STATE_EMERGENCY
    pos = rec.last("GLOBAL_POSITION_INT")
    assert abs(pos.relative_alt) < 300 and metres_from_home(pos) > 20.0
    assert rec.command(1, ARM, 1).result == M.MAV_RESULT_DENIED
    assert rec.text("Arm: Crashed") is not None


def test_gps_loss_fault_reports_no_fix_and_lands_where_it_is(sim_gcs):
    _, gcs = sim_gcs(*FAST, "--fault", "1:gps_loss@12")
    rec = Recorder(gcs)
    start_mission(gcs, out_and_back(2000.0, ALT))
    assert rec.text("GPS 1: lost fix") is not None
    assert rec.text("EKF Failsafe: LAND") is not None
    raw = rec.until(lambda m: m.get_type() == "GPS_RAW_INT")
    assert raw.fix_type == 0 and raw.lat == raw.lon == 0  # GPS_FIX_TYPE_NO_GPS
    assert raw.satellites_visible == 0 and raw.eph == 0xFFFF
    assert rec.until(lambda m: is_hb(m, lambda h: h.custom_mode == LAND)) is not None
    # flying without a position: a return or a mission is refused
    assert rec.command(1, M.MAV_CMD_DO_SET_MODE, CUSTOM, RTL).result == M.MAV_RESULT_DENIED
    assert rec.text("no GPS") is not None
    hb = rec.until(disarmed)
    assert hb is not None and hb.system_status != M.MAV_STATE_EMERGENCY
    frozen = [m for m in rec.msgs if m.get_type() == "GLOBAL_POSITION_INT"][-3:]
    assert len({(m.lat, m.lon) for m in frozen}) == 1  # the last fix, not the truth
    assert metres_from_home(frozen[-1]) > 20.0 and abs(frozen[-1].relative_alt) < 300
    sys_status = rec.last("SYS_STATUS")
    assert not sys_status.onboard_control_sensors_health & M.MAV_SYS_STATUS_SENSOR_GPS
    assert rec.command(1, M.MAV_CMD_DO_SET_MODE, CUSTOM, GUIDED).result == M.MAV_RESULT_DENIED
    assert rec.command(1, ARM, 1).result == M.MAV_RESULT_DENIED
    assert rec.text("PreArm: GPS 1: Bad fix") is not None


def test_battery_fault_drops_the_pack_at_once_and_the_failsafe_returns(sim_gcs):
    sim, gcs = sim_gcs(*FAST, "--fault", "1:battery:12@8", "--control-port", "0")
    rec = Recorder(gcs)
    start_mission(gcs, out_and_back(2000.0, ALT))
    assert rec.text("Battery low: RTL") is not None
    assert remaining(rec) <= 12  # 8 s of flight drain a 2200 mAh pack by under 1 %
    v = Control.of(sim).vehicle(1)
    assert v["faults"][0]["kind"] == "battery:12" and not v["pending_faults"]
    assert v["faults"][0]["t"] - v["first_armed_t"] == pytest.approx(8.0, abs=0.02)
    assert rec.until(lambda m: is_hb(m, lambda h: h.custom_mode == RTL)) is not None
    status = rec.last("BATTERY_STATUS")
    assert status.battery_remaining <= 12 and status.current_consumed >= 0.88 * 2200


def test_link_loss_fault_silences_the_vehicle_which_flies_its_gcs_failsafe_home(sim_gcs):
    """FS_GCS_ENABLE 1: without a GCS heartbeat for FS_GCS_TIMEOUT (wall) s the vehicle returns;
    the GCS hears nothing of it meanwhile; the control interface still sees it land at home."""
    fs = ("--param", "FS_GCS_ENABLE=1", "--param", "FS_GCS_TIMEOUT=1")
    sim, gcs = sim_gcs(*FAST, *fs, "--fault", "1:link_loss@10", "--control-port", "0")
    ctl = Control.of(sim)
    rec = Recorder(gcs)
    with heartbeats(gcs):
        start_mission(gcs, out_and_back(2000.0, ALT))
        assert rec.until(lambda m: is_hb(m, lambda h: h.custom_mode == AUTO)) is not None
        lost = ctl.wait(1, lambda v: v["link_lost"])
        assert lost is not None and lost["faults"][0]["kind"] == "link_loss" and lost["armed"]
        rec.until(lambda m: False, timeout=0.3)  # what was on the way before the fault
        heard = len(rec.msgs)
        assert rec.command(1, M.MAV_CMD_DO_SET_MODE, CUSTOM, LAND, timeout=1.0) is None  # deaf
        rtl = ctl.wait(1, lambda v: v["mode"] == "RTL", timeout=30)
        assert rtl is not None and "gcs" in rtl["failsafes"]
        home = ctl.wait(1, lambda v: not v["armed"] and v["on_ground"], timeout=90)
        assert home is not None and home["home_distance_m"] < 5.0 and not home["crashed"]
        rec.until(lambda m: False, timeout=0.2)
        assert len(rec.msgs) == heard  # not one message from the vehicle since the fault
        # the link comes back (control only): the vehicle hears the GCS and is heard again
        ctl.fault(1, "link_restore")
        assert rec.text("GCS Failsafe Cleared", timeout=10) is not None
        assert rec.until(is_hb, timeout=5) is not None


def test_link_loss_without_the_gcs_failsafe_flies_the_mission_to_its_end(sim_gcs):
    """FS_GCS_ENABLE 0 (the default, as ArduPilot's): the silent vehicle flies its mission on,
    its closing RTL brings it home, and it lands and disarms there unheard."""
    sim, gcs = sim_gcs(*FAST, "--fault", "1:link_loss@6", "--control-port", "0")
    ctl = Control.of(sim)
    rec = Recorder(gcs)
    start_mission(gcs, out_and_back(120.0, ALT))
    assert ctl.wait(1, lambda v: v["link_lost"]) is not None
    rec.until(lambda m: False, timeout=0.3)
    heard = len(rec.msgs)
    done = ctl.wait(1, lambda v: not v["armed"] and v["on_ground"], timeout=90)
    assert done is not None and done["home_distance_m"] < 5.0 and not done["failsafes"]
    assert done["mission"]["state"] == M.MISSION_STATE_COMPLETE
    assert done["mission"]["current"] == 3  # the RTL item, the last one
    rec.until(lambda m: False, timeout=0.2)
    assert len(rec.msgs) == heard


def test_control_interface_faults_one_vehicle_of_a_fleet_at_a_mission_progress(sim_gcs):
    """Two vehicles fly; when vehicle 2 is on its way to its waypoint, a crash is injected into
    it through the control interface: it falls, vehicle 1 flies on; then a battery drop on 1."""
    sim, gcs = sim_gcs(*FAST, "--count", "2", "--control-port", "0", count=2)
    ctl = Control.of(sim)
    status, fleet = ctl.request("GET", "vehicles")
    assert status == 200 and [v["sysid"] for v in fleet["vehicles"]] == [1, 2]
    assert all(v["battery"]["remaining_pct"] > 99 for v in fleet["vehicles"])
    rec = Recorder(gcs)
    for sysid in (1, 2):
        start_mission(gcs, out_and_back(2000.0, ALT), sysid)
    on_way = ctl.wait(2, lambda v: v["mission"]["current"] == 2 and v["position"]["alt_rel"] > 9)
    assert on_way is not None
    r = ctl.fault(2, "crash")
    assert r["applied"] == "crash" and r["vehicle"]["motors_stopped"] == "crash"
    down = ctl.wait(2, lambda v: v["crashed"])
    assert down is not None and not down["armed"] and down["position"]["alt_rel"] < 0.5
    assert rec.text("Crash: Disarming", sysid=2) is not None
    one = ctl.vehicle(1)
    assert one["armed"] and one["mode"] == "AUTO" and not one["crashed"] and not one["faults"]
    # well away from home first (how far it got by now depends on the machine's load), so that
    # landing where it is and returning home are told apart
    away = ctl.wait(1, lambda v: v["home_distance_m"] > 40, timeout=90)
    assert away is not None and away["armed"]
    r = ctl.fault(1, "battery:5")
    assert r["vehicle"]["battery"]["remaining_pct"] == pytest.approx(5, abs=0.5)
    assert rec.text("Battery critical: LAND", sysid=1) is not None
    landed = ctl.wait(1, lambda v: not v["armed"], timeout=90)
    assert landed is not None and not landed["crashed"] and landed["home_distance_m"] > 20
    assert rec.until(lambda m: is_hb(m), sysid=1) is not None


def test_control_interface_gps_and_link_faults_and_its_errors(sim_gcs):
    sim, gcs = sim_gcs("--speedup", "20", "--control-port", "0")
    ctl = Control.of(sim)
    rec = Recorder(gcs)
    v = ctl.fault(1, "gps_loss")["vehicle"]
    assert v["gps_lost"] and v["faults"][0]["kind"] == "gps_loss"
    raw = rec.until(lambda m: m.get_type() == "GPS_RAW_INT" and m.fix_type == 0, timeout=5)
    assert raw is not None
    assert not ctl.fault(1, "gps_restore")["vehicle"]["gps_lost"]
    assert rec.until(lambda m: m.get_type() == "GPS_RAW_INT" and m.fix_type == 3, timeout=5)
    assert ctl.fault(1, "link_loss")["vehicle"]["link_lost"]
    rec.until(lambda m: False, timeout=0.3)
    heard = len(rec.msgs)
    rec.until(lambda m: False, timeout=1.5)
    assert len(rec.msgs) == heard
    ctl.fault(1, "link_restore")
    assert rec.until(is_hb, timeout=5) is not None
    # errors: JSON with a reason, the right status
    assert ctl.request("GET", "vehicles/9")[0] == 404
    assert ctl.request("GET", "nowhere")[0] == 404
    assert ctl.request("GET", "vehicles/1/fault")[0] == 405
    assert ctl.request("POST", "vehicles")[0] == 405
    status, err = ctl.request("POST", "vehicles/1/fault", {"kind": "meteor"})
    assert status == 400 and "fault kind" in err["error"]
    status, err = ctl.request("POST", "vehicles/1/fault", ["crash"])
    assert status == 400 and "kind" in err["error"]
    assert ctl.request("POST", "vehicles/1/fault", {"kind": "battery:101"})[0] == 400
    assert ctl.vehicle(1)["faults"][-1]["kind"] == "link_restore"
    assert not ctl.vehicle(1)["crashed"]


def test_px4_persona_crash_and_battery_faults(sim_gcs):
    """The same honesty on the PX4 persona: a mission started in AUTO.MISSION, a battery drop
    to 10 % (COM_LOW_BAT_ACT 3: RTL at critical) and then a crash into the ground."""
    _, gcs = sim_gcs(
        "--autopilot", "px4", "--speedup", "40", "--param", "MPC_XY_CRUISE=8",
        "--fault", "1:battery:6@10", "--fault", "1:crash@14",
    )  # fmt: skip
    rec = Recorder(gcs)
    items = out_and_back(2000.0, ALT)[1:]  # PX4: no home item
    for seq, it in enumerate(items):
        it.seq = seq
    start = time.monotonic()
    ack = upload(gcs, items)
    assert ack is not None and ack.type == M.MAV_MISSION_ACCEPTED
    rec.ready()
    assert rec.command(1, M.MAV_CMD_DO_SET_MODE, CUSTOM, 4, 4).result == 0  # AUTO.MISSION
    while rec.command(1, ARM, 1).result != 0:  # PX4 arms in AUTO.MISSION and starts
        assert time.monotonic() - start < 10
    assert rec.text("Battery critical: RTL") is not None
    assert rec.text("Motors stopped: crash") is not None
    crash = rec.text("Crash: Disarming")
    assert crash is not None and crash.severity == M.MAV_SEVERITY_EMERGENCY
    hb = rec.until(disarmed)
    assert hb is not None and hb.system_status == M.MAV_STATE_EMERGENCY
    assert rec.command(1, ARM, 1, 21196).result == M.MAV_RESULT_DENIED
