"""Commands, parameters, telemetry rates and hostile input, against pymavlink over real UDP."""

from __future__ import annotations

import os
import random
import struct
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from sim_vehicle.mavlink.commands import CommandServer
from sim_vehicle.mavlink.messages import CAPABILITIES, PARAM_ENCODING
from tests.sim_vehicle.helpers import HOME, Gcs, SimProcess, free_port

M = mav


@pytest.fixture(scope="module", params=["ardupilot", "px4"])
def shared(request):
    gcs = Gcs(free_port())
    sim = SimProcess(
        "--autopilot", request.param, "--connect", f"udpout:127.0.0.1:{gcs.port}", "--count", "2"
    )
    assert gcs.recv("HEARTBEAT", 10) is not None
    yield request.param, gcs, sim
    sim.stop()
    gcs.close()


@pytest.fixture
def v(shared):
    shared[1].collect(0.05)
    return shared


def acks_for(msgs, cmd):
    return [m for m in msgs if m.get_type() == "COMMAND_ACK" and m.command == cmd]


def test_exactly_one_ack_per_command_and_unknown_is_unsupported(v):
    _, gcs, _ = v
    gcs.send(M.MAVLink_command_long_message(1, 1, 31337, 0, *[0.0] * 7))
    gcs.send(
        M.MAVLink_command_int_message(
            1, 1, 6, M.MAV_CMD_DO_CHANGE_SPEED, 0, 0, 1, 6.0, -1, 0, 0, 0, 0
        )
    )
    msgs = gcs.collect(1.0)
    unknown = acks_for(msgs, 31337)
    assert [a.result for a in unknown] == [M.MAV_RESULT_UNSUPPORTED]
    assert [a.result for a in acks_for(msgs, M.MAV_CMD_DO_CHANGE_SPEED)] == [M.MAV_RESULT_ACCEPTED]
    assert unknown[0].target_system == 255 and unknown[0].target_component == 190


def test_duplicate_with_higher_confirmation_is_answered_not_rerun(v):
    _, gcs, _ = v
    cmd = M.MAV_CMD_COMPONENT_ARM_DISARM
    gcs.send(M.MAVLink_command_long_message(2, 1, cmd, 0, 0, 0, 0, 0, 0, 0, 0))  # disarm: no-op
    gcs.send(M.MAVLink_command_long_message(2, 1, cmd, 1, 0, 0, 0, 0, 0, 0, 0))  # GCS retry
    gcs.send(M.MAVLink_command_long_message(2, 1, cmd, 2, 0, 0, 0, 0, 0, 0, 0))
    msgs = [m for m in gcs.collect(1.0) if m.get_srcSystem() == 2]
    assert len(acks_for(msgs, cmd)) == 3  # every transmission is answered


def test_duplicate_logic_runs_the_handler_once():
    runs = []
    srv = CommandServer({400: lambda c: (runs.append(c) or M.MAV_RESULT_ACCEPTED, [])})
    mk = mav.MAVLink(None, srcSystem=255, srcComponent=190)

    def msg(conf, p1=1.0):
        m = M.MAVLink_command_long_message(1, 1, 400, conf, p1, 0, 0, 0, 0, 0, 0)
        return mk.decode(bytearray(m.pack(mk)))

    for conf in (0, 1, 2):
        assert srv.handle(msg(conf), wall=10.0)[0].result == M.MAV_RESULT_ACCEPTED
    assert len(runs) == 1
    srv.handle(msg(1, p1=0.0), wall=10.5)  # different parameters: a new command
    srv.handle(msg(0), wall=11.0)  # confirmation 0: a new command
    srv.handle(msg(1), wall=30.0)  # retry long after: run again
    assert len(runs) == 4


def test_autopilot_version_and_home(v):
    persona, gcs, _ = v
    ack = gcs.command(1, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    ver = gcs.recv("AUTOPILOT_VERSION", 3)
    assert ver.capabilities & M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    for bit in ("COMMAND_INT", "MAVLINK2", "MISSION_FENCE", "MISSION_RALLY", "PARAM_FLOAT"):
        assert ver.capabilities & getattr(M, f"MAV_PROTOCOL_CAPABILITY_{bit}")
    assert ver.capabilities == CAPABILITIES | PARAM_ENCODING[persona]
    assert ver.flight_sw_version != 0 and ver.uid != 0
    ack = gcs.command(1, M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)
    assert ack.result == M.MAV_RESULT_ACCEPTED and gcs.recv("AUTOPILOT_VERSION", 3)
    assert gcs.command(1, M.MAV_CMD_GET_HOME_POSITION).result == M.MAV_RESULT_ACCEPTED
    home = gcs.recv("HOME_POSITION", 3)
    assert home.latitude == 404168000 and home.altitude == 650000
    hb = gcs.recv("HEARTBEAT", 3, sysid=1)
    assert hb.type == M.MAV_TYPE_QUADROTOR
    assert hb.autopilot == (
        M.MAV_AUTOPILOT_ARDUPILOTMEGA if persona == "ardupilot" else M.MAV_AUTOPILOT_PX4
    )
    assert gcs.command(1, M.MAV_CMD_REQUEST_MESSAGE, 9999).result == M.MAV_RESULT_UNSUPPORTED


def test_set_message_interval_and_request_data_stream(v):
    _, gcs, _ = v
    att = M.MAVLINK_MSG_ID_ATTITUDE

    def attitudes(seconds: float) -> int:
        return sum(
            1 for m in gcs.collect(seconds) if m.get_type() == "ATTITUDE" and m.get_srcSystem() == 1
        )

    default = attitudes(1.0)  # 10 Hz by default
    assert (
        gcs.command(1, M.MAV_CMD_SET_MESSAGE_INTERVAL, att, 25_000).result == M.MAV_RESULT_ACCEPTED
    )
    fast = attitudes(1.0)  # 40 Hz asked; compared with the default so a loaded machine passes
    assert fast >= 2 * default and fast <= 50
    assert gcs.command(1, M.MAV_CMD_SET_MESSAGE_INTERVAL, att, -1).result == M.MAV_RESULT_ACCEPTED
    gcs.collect(0.5)  # frames already on their way
    assert attitudes(0.6) == 0
    gcs.send(M.MAVLink_request_data_stream_message(1, 1, M.MAV_DATA_STREAM_EXTRA1, 4, 1))
    gcs.collect(0.2)
    assert 1 <= attitudes(1.0) <= 7
    ack = gcs.command(1, M.MAV_CMD_GET_MESSAGE_INTERVAL, att)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    assert gcs.recv("MESSAGE_INTERVAL", 3).interval_us == 250_000
    assert gcs.command(1, M.MAV_CMD_SET_MESSAGE_INTERVAL, att, 0).result == M.MAV_RESULT_ACCEPTED


def test_param_list_read_set(v):
    persona, gcs, _ = v
    gcs.send(M.MAVLink_param_request_list_message(1, 1))
    values = {}
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:
        m = gcs.recv("PARAM_VALUE", 1, sysid=1)
        if m is None:
            break
        values[m.param_index] = m
        if len(values) == m.param_count:
            break
    count = next(iter(values.values())).param_count
    assert sorted(values) == list(range(count))
    names = {m.param_id for m in values.values()}
    speed = "WPNAV_SPEED" if persona == "ardupilot" else "MPC_XY_CRUISE"
    new = 300.0 if persona == "ardupilot" else 3.0
    assert speed in names
    gcs.send(M.MAVLink_param_set_message(1, 1, speed.encode(), new, M.MAV_PARAM_TYPE_REAL32))
    echo = gcs.recv("PARAM_VALUE", 3, cond=lambda m: m.param_id == speed)
    assert echo.param_value == pytest.approx(new)
    gcs.send(M.MAVLink_param_request_read_message(1, 1, speed.encode(), -1))
    assert gcs.recv(
        "PARAM_VALUE", 3, cond=lambda m: m.param_id == speed
    ).param_value == pytest.approx(new)
    # out of range: refused, the old value comes back
    gcs.send(M.MAVLink_param_set_message(1, 1, speed.encode(), -5.0, M.MAV_PARAM_TYPE_REAL32))
    assert gcs.recv(
        "PARAM_VALUE", 3, cond=lambda m: m.param_id == speed
    ).param_value == pytest.approx(new)
    # the other vehicle on the same socket did not change
    gcs.send(M.MAVLink_param_request_read_message(2, 1, speed.encode(), -1))
    other = gcs.recv("PARAM_VALUE", 3, cond=lambda m: m.param_id == speed, sysid=2)
    assert other.param_value != pytest.approx(new)
    gcs.send(M.MAVLink_param_request_read_message(1, 1, b"NO_SUCH_PARAM", -1))
    assert gcs.recv("PARAM_VALUE", 0.5, cond=lambda m: m.param_id == "NO_SUCH_PARAM") is None


def test_garbage_corrupt_frames_and_other_targets_are_ignored(v):
    _, gcs, sim = v
    rng = random.Random(7)
    for _ in range(200):
        gcs.send_raw(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300))))
    good = M.MAVLink_command_long_message(
        1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 21196, 0, 0, 0, 0, 0
    )
    raw = bytearray(good.pack(gcs.mav))
    for i in range(10, len(raw)):  # every single-byte corruption of a force-arm command
        bad = bytearray(raw)
        bad[i] ^= 0x5A
        gcs.send_raw(bytes(bad))
    gcs.send_raw(b"\xfd" * 50 + os.urandom(100) + b"\xfe\x09" + os.urandom(30))
    # a force-arm for system 99, and one for our vehicle's camera component: not ours
    gcs.send(
        M.MAVLink_command_long_message(
            99, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 21196, 0, 0, 0, 0, 0
        )
    )
    gcs.send(
        M.MAVLink_command_long_message(
            1, 100, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 21196, 0, 0, 0, 0, 0
        )
    )
    msgs = gcs.collect(1.0)
    assert not acks_for(msgs, M.MAV_CMD_COMPONENT_ARM_DISARM)
    hb = gcs.recv("HEARTBEAT", 3, sysid=1)
    assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert sim.proc.poll() is None
    # still answering
    assert gcs.command(1, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION).result == 0
    # a MAVLink 1 heartbeat is accepted input too
    m1 = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    m1.WIRE_PROTOCOL_VERSION = "1.0"
    gcs.send_raw(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(m1, force_mavlink1=True))
    assert gcs.recv("HEARTBEAT", 3, sysid=2) is not None


def test_two_vehicles_share_one_socket(v):
    _, gcs, _ = v
    beats = {m.get_srcSystem() for m in gcs.collect(1.5) if m.get_type() == "HEARTBEAT"}
    assert beats == {1, 2}
    pos = {}
    for _ in range(20):
        m = gcs.recv("GLOBAL_POSITION_INT", 2)
        pos[m.get_srcSystem()] = m
        if len(pos) == 2:
            break
    assert pos[2].lon > pos[1].lon  # homes 5 m apart towards the east


def test_param_set_over_the_wire_changes_the_flight(sim_gcs):
    """PARAM_SET WPNAV_SPEED, then GUIDED / arm / takeoff / DO_REPOSITION by COMMAND_INT: the
    ground speed the vehicle reports settles at the new cruise speed."""
    _, gcs = sim_gcs("--speedup", "10")
    gcs.send(M.MAVLink_param_set_message(1, 1, b"WPNAV_SPEED", 300.0, M.MAV_PARAM_TYPE_REAL32))
    assert gcs.recv("PARAM_VALUE", 3, cond=lambda m: m.param_id == "WPNAV_SPEED").param_value == 300
    time.sleep(0.3)  # pre-arm: position estimate ready after 2 s sim
    base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert gcs.command(1, M.MAV_CMD_DO_SET_MODE, base, 4).result == M.MAV_RESULT_ACCEPTED  # GUIDED
    assert gcs.command(1, M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    assert (
        gcs.command(1, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 6).result == M.MAV_RESULT_ACCEPTED
    )
    assert gcs.recv("GLOBAL_POSITION_INT", 10, cond=lambda m: m.relative_alt > 5500) is not None
    lat, lon, _ = HOME.to_global(0.0, 70.0)
    gcs.send(
        M.MAVLink_command_int_message(
            1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_DO_REPOSITION, 0, 0,
            -1, 0, 0, float("nan"), round(lat * 1e7), round(lon * 1e7), 6.0,
        )
    )  # fmt: skip
    assert (
        gcs.recv("COMMAND_ACK", 3, cond=lambda m: m.command == M.MAV_CMD_DO_REPOSITION).result == 0
    )
    speeds = [m.groundspeed for m in gcs.collect(2.0) if m.get_type() == "VFR_HUD"]
    assert 2.7 <= max(speeds) <= 3.3, speeds
    assert gcs.recv("GLOBAL_POSITION_INT", 10, cond=lambda m: abs(m.lat - round(lat * 1e7)) < 20)


def test_integer_params_use_the_persona_encoding(v):
    """ArduPilot sends integers as float values (C cast), PX4 as the float's raw bytes."""
    persona, gcs, _ = v
    name = b"FS_GCS_ENABLE" if persona == "ardupilot" else b"NAV_DLL_ACT"

    def enc(i: int) -> float:
        return float(i) if persona == "ardupilot" else struct.unpack("<f", struct.pack("<i", i))[0]

    def dec(f: float) -> int:
        return round(f) if persona == "ardupilot" else struct.unpack("<i", struct.pack("<f", f))[0]

    gcs.send(M.MAVLink_param_set_message(1, 1, name, enc(3), M.MAV_PARAM_TYPE_INT32))
    echo = gcs.recv("PARAM_VALUE", 3, cond=lambda m: m.param_id == name.decode())
    assert echo.param_type in (M.MAV_PARAM_TYPE_INT8, M.MAV_PARAM_TYPE_INT32)
    assert dec(echo.param_value) == 3
    gcs.send(M.MAVLink_param_set_message(1, 1, name, enc(0), M.MAV_PARAM_TYPE_INT32))
    assert (
        dec(gcs.recv("PARAM_VALUE", 3, cond=lambda m: m.param_id == name.decode()).param_value) == 0
    )


def test_gcs_heartbeat_loss_over_udp_triggers_rtl(sim_gcs):
    """End to end: heartbeats from SYSID_MYGCS (255) over UDP, then silence for FS_GCS_TIMEOUT
    wall seconds -> RTL, the vehicle lands at home and disarms."""
    fs = ("--param", "FS_GCS_ENABLE=1", "--param", "FS_GCS_TIMEOUT=1")
    rtl_here = ("--param", "RTL_ALT=500", "--param", "RTL_LOIT_TIME=0")  # no climb, no loiter
    _, gcs = sim_gcs("--speedup", "10", *fs, *rtl_here)

    sent = [0.0]

    def wait(mtype, timeout, cond):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            gcs.heartbeat()
            sent[0] = time.monotonic()
            m = gcs.recv(mtype, 0.3, cond=cond, sysid=1)
            if m is not None:
                return m
        return None

    base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    wait("HEARTBEAT", 2, lambda m: True)
    time.sleep(0.3)
    assert gcs.command(1, M.MAV_CMD_DO_SET_MODE, base, 4).result == M.MAV_RESULT_ACCEPTED
    assert gcs.command(1, M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    assert (
        gcs.command(1, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 5).result == M.MAV_RESULT_ACCEPTED
    )
    assert wait("GLOBAL_POSITION_INT", 10, lambda m: m.relative_alt > 4500) is not None
    # no more heartbeats from here on
    rtl = gcs.recv("HEARTBEAT", 5, cond=lambda m: m.custom_mode == 6, sysid=1)
    assert rtl is not None and time.monotonic() - sent[0] >= 1.0  # FS_GCS_TIMEOUT
    armed = M.MAV_MODE_FLAG_SAFETY_ARMED
    assert gcs.recv("HEARTBEAT", 15, cond=lambda m: not m.base_mode & armed, sysid=1) is not None
    pos = gcs.recv("GLOBAL_POSITION_INT", 3, sysid=1)
    assert abs(pos.lat - 404168000) < 10 and abs(pos.lon - (-37038000)) < 10  # home
