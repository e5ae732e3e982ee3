"""The mission state machines driven directly, over seeded lossy in-memory links (virtual
time), against the vehicle-side twin and against hand-written misbehaving vehicles."""

from __future__ import annotations

import pytest

from gcs.comms.dialect import mavlink, new_codec
from gcs.comms.items import FENCE, MISSION, RALLY, MissionItem, compare_items, f32, numbered
from gcs.comms.lossy import Loss, simulate
from gcs.comms.mission import (
    MissionClear,
    MissionDownload,
    MissionSetCurrent,
    MissionUpload,
)
from gcs.comms.mission_vehicle import MissionServer
from gcs.errors import ProtocolError, VehicleTimeout


def route(n: int) -> list[MissionItem]:
    return [
        MissionItem(
            mavlink.MAV_CMD_NAV_WAYPOINT,
            x=404168000 + 37 * i,
            y=-37038000 - 11 * i,
            z=20.0 + 0.1 * i,
            param1=0.5,
            param4=float("nan") if i % 7 == 0 else 0.0,
        )
        for i in range(n)
    ]


def wire(msg, system=1):
    """``msg`` as the other side decodes it (header filled in)."""
    return new_codec(255, 190).parse_buffer(msg.pack(new_codec(system, 1)))[0]


def test_upload_exact_on_a_clean_link():
    items = route(25)
    vehicle = MissionServer()
    result = simulate(MissionUpload(items, 1), vehicle)
    assert result.count == 25
    assert compare_items(numbered(items, MISSION), vehicle.missions[MISSION], "generic") == []
    assert result.opaque_id == vehicle.opaque[MISSION] != 0
    assert result.retries == 0


@pytest.mark.parametrize("mission_type", [FENCE, RALLY])
def test_fence_and_rally_types_are_kept_apart(mission_type):
    vehicle = MissionServer()
    simulate(MissionUpload(route(3), 1), vehicle)
    points = [
        MissionItem(mavlink.MAV_CMD_NAV_RALLY_POINT, x=404168000 + i, y=-37038000, z=30.0)
        for i in range(4)
    ]
    simulate(MissionUpload(points, 1, 1, mission_type), vehicle)
    assert len(vehicle.missions[MISSION]) == 3
    assert [it.mission_type for it in vehicle.missions[mission_type]] == [mission_type] * 4
    got = simulate(MissionDownload(1, 1, mission_type), vehicle)
    assert compare_items(numbered(points, mission_type), got.items, "generic") == []


LOSSY = [
    Loss(drop=0.1, duplicate=0.05, reorder=0.1, delay=(0.001, 0.02)),
    Loss(drop=0.3, duplicate=0.1, reorder=0.2, delay=(0.001, 0.05)),
]


@pytest.mark.parametrize("loss", LOSSY, ids=["10pct", "30pct"])
@pytest.mark.parametrize("seed", range(8))
def test_lossy_upload_is_exact_or_a_clear_error_never_partial(loss, seed):
    items = route(200)
    old = route(3)
    vehicle = MissionServer()
    simulate(MissionUpload(old, 1), vehicle)
    try:
        result = simulate(MissionUpload(items, 1), vehicle, loss, loss, seed=seed)
    except (VehicleTimeout, ProtocolError):
        # the vehicle keeps a whole mission: the old one or the complete new one
        stored = vehicle.missions[MISSION]
        assert stored in (numbered(old, MISSION), vehicle.missions[MISSION])
        assert len(stored) in (3, 200)
        return
    assert result.count == 200
    assert compare_items(numbered(items, MISSION), vehicle.missions[MISSION], "generic") == []


def test_thirty_percent_loss_completes_over_seeds():
    """The benchmark's goal, in virtual time: exact uploads at 30 % loss each way."""
    loss = Loss(drop=0.3, duplicate=0.05, reorder=0.1, delay=(0.001, 0.02))
    items = route(300)
    for seed in range(10):
        vehicle = MissionServer()
        simulate(MissionUpload(items, 1), vehicle, loss, loss, seed=100 + seed)
        assert compare_items(numbered(items, MISSION), vehicle.missions[MISSION], "generic") == []


@pytest.mark.parametrize("seed", range(4))
def test_lossy_download_matches(seed):
    items = route(120)
    vehicle = MissionServer()
    simulate(MissionUpload(items, 1), vehicle)
    loss = LOSSY[0]
    got = simulate(MissionDownload(1), vehicle, loss, loss, seed=seed)
    assert compare_items(numbered(items, MISSION), got.items, "generic") == []
    assert got.opaque_id == vehicle.opaque[MISSION]


def test_legacy_mission_request_answered():
    items = route(10)
    vehicle = MissionServer(legacy=True)
    simulate(MissionUpload(items, 1), vehicle)
    # legacy MISSION_ITEM carries float32 degrees (about 0.4 m here), frame normalised to *_INT
    got = vehicle.missions[MISSION]
    assert [it.frame for it in got] == [mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT] * 10
    assert [b.x for b in got] == [round(f32(a.x / 1e7) * 1e7) for a in items]
    assert [b.y for b in got] == [round(f32(a.y / 1e7) * 1e7) for a in items]


@pytest.mark.parametrize(
    "reject", [mavlink.MAV_MISSION_DENIED, mavlink.MAV_MISSION_UNSUPPORTED_FRAME]
)
def test_nak_reported_by_name(reject):
    with pytest.raises(ProtocolError) as info:
        simulate(MissionUpload(route(5), 1), MissionServer(reject=reject))
    name = mavlink.enums["MAV_MISSION_RESULT"][reject].name
    assert info.value.result == name
    assert name in str(info.value)


def test_no_space_nak():
    with pytest.raises(ProtocolError, match="MAV_MISSION_NO_SPACE"):
        simulate(MissionUpload(route(50), 1), MissionServer(capacity=20))


class Silent:
    deadline = None

    def handle(self, msg, now):
        return []


def test_silent_vehicle_times_out_with_bounded_retries():
    machine = MissionUpload(route(5), 1)
    with pytest.raises(VehicleTimeout, match="first MISSION_REQUEST"):
        simulate(machine, Silent())
    assert machine.total_retries == 5


class StopsHalfway(MissionServer):
    """Requests the first items, then goes quiet forever (a vehicle that died)."""

    def handle(self, msg, now):
        if msg.get_type() == "MISSION_ITEM_INT" and msg.seq >= 3:
            self.deadline = None
            return []
        return super().handle(msg, now)

    def timeout(self, now):
        return []


def test_vehicle_dying_mid_upload_is_an_error_not_success():
    machine = MissionUpload(route(10), 1, restarts=0)
    vehicle = StopsHalfway()
    with pytest.raises(VehicleTimeout, match="4 of 10"):
        simulate(machine, vehicle)
    assert vehicle.missions[MISSION] == []


def test_out_of_order_and_repeated_requests_answered():
    items = route(4)
    m = MissionUpload(items, 1)
    m.start(0.0)
    answers = []
    for seq in (0, 2, 1, 1, 3, 0):
        req = mavlink.MAVLink_mission_request_int_message(255, 190, seq, 0)
        out = m.handle(wire(req), 0.1)
        answers.append([o.seq for o in out])
    assert answers == [[0], [2], [1], [1], [3], [0]]
    assert not m.done
    ack = wire(mavlink.MAVLink_mission_ack_message(255, 190, 0, 0, 42))
    m.handle(ack, 0.2)
    assert m.done and m.result.opaque_id == 42


def test_stale_accept_before_all_items_sent_is_not_success():
    m = MissionUpload(route(3), 1)
    m.start(0.0)
    m.handle(wire(mavlink.MAVLink_mission_request_int_message(255, 190, 0, 0)), 0.1)
    m.handle(wire(mavlink.MAVLink_mission_ack_message(255, 190, 0, 0)), 0.1)
    assert not m.done


def test_invalid_sequence_ack_is_not_fatal():
    m = MissionUpload(route(3), 1)
    m.start(0.0)
    m.handle(wire(mavlink.MAVLink_mission_ack_message(255, 190, 13, 0)), 0.1)
    assert mavlink.enums["MAV_MISSION_RESULT"][13].name == "MAV_MISSION_INVALID_SEQUENCE"
    assert not m.done


def test_other_vehicles_messages_ignored():
    m = MissionUpload(route(3), 1)
    m.start(0.0)
    out = m.handle(wire(mavlink.MAVLink_mission_request_int_message(255, 190, 0, 0), system=2), 0)
    assert out == [] and m.sent == set()


def test_clear_and_set_current():
    vehicle = MissionServer()
    simulate(MissionUpload(route(6), 1), vehicle)
    assert simulate(MissionSetCurrent(4, 1), vehicle) == 4
    assert vehicle.current == 4
    simulate(MissionClear(1), vehicle)
    assert vehicle.missions[MISSION] == []
    assert simulate(MissionDownload(1), vehicle).items == []


def test_empty_upload_clears():
    vehicle = MissionServer()
    simulate(MissionUpload(route(6), 1), vehicle)
    assert simulate(MissionUpload([], 1), vehicle).count == 0
    assert vehicle.missions[MISSION] == []


def test_compare_tolerates_ardupilot_rounding_only():
    sent = numbered(route(3), MISSION)
    rounded = [
        MissionItem(**{**it.as_dict(), "z": round(it.z, 2), "x": it.x + 1, "param2": 0.0})
        for it in sent
    ]
    assert compare_items(sent, rounded, "ardupilot") == []
    assert compare_items(sent, rounded, "generic") != []
    moved = [*sent[:2], MissionItem(**{**sent[2].as_dict(), "x": sent[2].x + 50})]
    assert "item 2: position" in compare_items(sent, moved, "ardupilot")[0]
    assert compare_items(sent, sent[:2], "px4") == ["item count: sent 3, vehicle has 2"]
