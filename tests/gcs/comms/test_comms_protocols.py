"""Command, parameter and heartbeat machines, URL parsing and the opaque_id extension."""

from __future__ import annotations

import pytest

from gcs.comms.command import Command
from gcs.comms.dialect import mavlink, new_codec
from gcs.comms.heartbeat import Liveness, flavour_of, gcs_heartbeat, is_vehicle_heartbeat
from gcs.comms.lossy import Loss, simulate
from gcs.comms.params import REAL32, ParamRead, ParamSet, decode, encode
from gcs.comms.urls import parse_link_url
from gcs.errors import LinkError, ProtocolError, VehicleTimeout


class CommandVehicle:
    """Acks every command with ``results`` in turn (None = drop the command)."""

    deadline = None

    def __init__(self, *results):
        self.results = list(results)
        self.seen = []

    def handle(self, msg, now):
        if msg.get_type() not in ("COMMAND_LONG", "COMMAND_INT"):
            return []
        self.seen.append(msg)
        result = self.results.pop(0) if self.results else mavlink.MAV_RESULT_ACCEPTED
        if result is None:
            return []
        results = result if isinstance(result, tuple) else (result,)
        return [
            mavlink.MAVLink_command_ack_message(msg.command, r, 10 * i, 0, 255, 190)
            for i, r in enumerate(results)
        ]


ARM = mavlink.MAV_CMD_COMPONENT_ARM_DISARM


def test_command_long_retries_with_increasing_confirmation():
    vehicle = CommandVehicle(None, None, mavlink.MAV_RESULT_ACCEPTED)
    result = simulate(Command(ARM, [1], 1), vehicle)
    assert result.result == "MAV_RESULT_ACCEPTED" and result.attempts == 3
    assert [m.confirmation for m in vehicle.seen] == [0, 1, 2]
    assert vehicle.seen[0].param1 == 1.0


def test_command_refusal_by_name():
    with pytest.raises(ProtocolError) as info:
        simulate(Command(ARM, [1], 1), CommandVehicle(mavlink.MAV_RESULT_TEMPORARILY_REJECTED))
    assert info.value.result == "MAV_RESULT_TEMPORARILY_REJECTED"
    assert "MAV_CMD_COMPONENT_ARM_DISARM" in str(info.value)


def test_command_in_progress_then_final():
    progress = (mavlink.MAV_RESULT_IN_PROGRESS, mavlink.MAV_RESULT_ACCEPTED)
    machine = Command(mavlink.MAV_CMD_PREFLIGHT_CALIBRATION, [1], 1)
    result = simulate(machine, CommandVehicle(progress))
    assert result.result == "MAV_RESULT_ACCEPTED" and result.attempts == 1


def test_command_in_progress_forever_times_out():
    machine = Command(ARM, [1], 1, in_progress_timeout=3.0)
    vehicle = CommandVehicle((mavlink.MAV_RESULT_IN_PROGRESS,))
    with pytest.raises(VehicleTimeout, match="stayed in progress"):
        simulate(machine, vehicle)
    assert len(vehicle.seen) == 1  # no resend once the vehicle said it is working on it


def test_command_no_ack_times_out():
    vehicle = CommandVehicle(*[None] * 10)
    with pytest.raises(VehicleTimeout, match="no COMMAND_ACK"):
        simulate(Command(ARM, [1], 1, retries=3), vehicle)
    assert len(vehicle.seen) == 4


def test_command_int_frame_and_position():
    vehicle = CommandVehicle()
    frame = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    cmd = Command(mavlink.MAV_CMD_DO_REPOSITION, [-1, 0, 0, 0, 404168000, -37038000, 30.0], 1,
                  frame=frame)  # fmt: skip
    simulate(cmd, vehicle)
    msg = vehicle.seen[0]
    assert msg.get_type() == "COMMAND_INT"
    assert (msg.frame, msg.x, msg.y, msg.z) == (frame, 404168000, -37038000, 30.0)


class ParamVehicle:
    deadline = None

    def __init__(self, bytewise, refuse=False, drop_first=0):
        self.bytewise, self.refuse, self.drop = bytewise, refuse, drop_first
        self.table = {"WPNAV_SPEED": (500.0, REAL32), "SYSID_MYGCS": (255, 6)}

    def handle(self, msg, now):
        if self.drop:
            self.drop -= 1
            return []
        name = msg.param_id
        if msg.get_type() == "PARAM_SET" and not self.refuse:
            ptype = self.table[name][1]
            self.table[name] = (decode(msg.param_value, ptype, self.bytewise), ptype)
        value, ptype = self.table[name]
        raw = encode(value, ptype, self.bytewise)
        return [mavlink.MAVLink_param_value_message(name.encode(), raw, ptype, 2, 0)]


@pytest.mark.parametrize("bytewise", [False, True])
def test_param_read_and_set_int(bytewise):
    vehicle = ParamVehicle(bytewise, drop_first=2)
    assert simulate(ParamRead("SYSID_MYGCS", 1, bytewise=bytewise), vehicle).value == 255
    machine = ParamSet("SYSID_MYGCS", 250, 1, param_type=6, bytewise=bytewise)
    assert simulate(machine, vehicle).value == 250
    assert vehicle.table["SYSID_MYGCS"][0] == 250


def test_param_set_float_over_lossy_link():
    vehicle = ParamVehicle(False)
    loss = Loss(drop=0.3, delay=(0.01, 0.05))
    assert simulate(ParamSet("WPNAV_SPEED", 750.5, 1), vehicle, loss, loss, seed=3).value == 750.5


def test_param_refused_names_the_value_kept():
    with pytest.raises(ProtocolError, match=r"keeps 500\.0"):
        simulate(ParamSet("WPNAV_SPEED", 1.0, 1), ParamVehicle(False, refuse=True))


def test_param_encoding_round_trips():
    for ptype, value in [(6, -123456), (5, 40000), (1, 200), (2, -5), (4, -300)]:
        assert decode(encode(value, ptype, True), ptype, True) == value
        assert decode(encode(value, ptype, False), ptype, False) == value


def test_heartbeat_and_flavour():
    hb = gcs_heartbeat()
    assert (hb.type, hb.autopilot) == (mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID)
    codec = new_codec(7, 1)
    for autopilot, flavour in [(3, "ardupilot"), (12, "px4"), (0, "generic")]:
        msg = mavlink.MAVLink_heartbeat_message(2, autopilot, 0, 0, 3, 3)
        decoded = new_codec().parse_buffer(msg.pack(codec))[0]
        assert flavour_of(decoded) == flavour and is_vehicle_heartbeat(decoded)
    gcs = new_codec().parse_buffer(hb.pack(new_codec(7, 1)))[0]
    assert not is_vehicle_heartbeat(gcs)


def test_liveness_lost_and_restored():
    live = Liveness(5.0)
    assert live.beat("v1", 0.0) == []
    assert live.poll(4.9) == []
    assert live.deadline == 5.0
    [lost] = live.poll(5.0)
    assert (lost.kind, lost.key) == ("lost", "v1") and not live.alive("v1")
    assert live.poll(9.0) == []
    [back] = live.beat("v1", 9.0)
    assert back.kind == "restored" and back.silent_s == pytest.approx(9.0)


def test_urls():
    assert str(parse_link_url("udpin:0.0.0.0:14550")) == "udpin:0.0.0.0:14550"
    url = parse_link_url("serial:/dev/ttyUSB0:57600")
    assert (url.kind, url.device, url.baud) == ("serial", "/dev/ttyUSB0", 57600)
    assert parse_link_url("tcp:[::1]:5760").host == "::1"
    for bad in ["udp:1.2.3.4:5", "udpin:14550", "tcp:host:port", "serial:/dev/x:0", "tcp:h:70000"]:
        with pytest.raises(LinkError):
            parse_link_url(bad)


def test_opaque_id_extension_on_the_wire():
    c = new_codec(1, 1)
    count = mavlink.MAVLink_mission_count_message(255, 190, 7, 0, opaque_id=0xDEADBEEF)
    got = new_codec().parse_buffer(count.pack(c))[0]
    assert (got.count, got.opaque_id) == (7, 0xDEADBEEF)
    plain = mavlink.MAVLink_mission_count_message(255, 190, 7, 0)
    assert new_codec().parse_buffer(plain.pack(c))[0].opaque_id == 0
    cur = mavlink.MAVLink_mission_current_message(3, 10, 2, 0, mission_id=99)
    got = new_codec().parse_buffer(cur.pack(c))[0]
    assert (got.seq, got.total, got.mission_id) == (3, 10, 99)


def test_fast_decode_equals_pymavlink():
    import math
    import random

    from gcs.comms.dialect import fast_decode
    from gcs.comms.items import MissionItem

    rng = random.Random(5)
    enc, dec = new_codec(7, 1), new_codec()
    msgs = [
        mavlink.MAVLink_mission_request_int_message(255, 190, 5, 0),
        mavlink.MAVLink_mission_ack_message(255, 190, 0, 1, 99),
        mavlink.MAVLink_mission_count_message(1, 1, 500, 0, opaque_id=3),
        mavlink.MAVLink_heartbeat_message(2, 3, 81, 4, 4, 3),
        mavlink.MAVLink_global_position_int_message(1, 404168000, -37038000, 6, 2, -1, 2, 5, 9),
        mavlink.MAVLink_command_ack_message(400, 0, 0, 0, 255, 190),
    ]
    msgs += [
        MissionItem(
            16, param4=math.nan, x=rng.randint(-9 * 10**8, 9 * 10**8), z=rng.random()
        ).to_msg(255, 190, rng.randint(0, 999))
        for _ in range(100)
    ]
    for msg in msgs:
        data = msg.pack(enc)
        enc.seq = (enc.seq + 1) % 256
        a, b = dec.decode(bytearray(data)), fast_decode(data)
        assert type(a) is type(b)
        for f in a.get_fieldnames():
            va, vb = getattr(a, f), getattr(b, f)
            assert va == vb or (math.isnan(va) and math.isnan(vb)), f
        assert (a.get_srcSystem(), a.get_seq(), bytes(a.get_msgbuf())) == (
            b.get_srcSystem(), b.get_seq(), bytes(b.get_msgbuf())
        )  # fmt: skip
    corrupt = bytearray(msgs[0].pack(enc))
    corrupt[-1] ^= 1
    assert fast_decode(bytes(corrupt)) is None  # bad CRC: left to pymavlink's parser
    text = mavlink.MAVLink_statustext_message(4, b"PreArm", 0, 0).pack(enc)
    assert fast_decode(text) is None  # strings are pymavlink's business
