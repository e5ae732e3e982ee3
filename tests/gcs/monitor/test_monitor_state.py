"""Live vehicle state, alerts, progress along a route, and the Monitor's subscription API."""

from __future__ import annotations

import asyncio

import pytest

from gcs.comms import Network
from gcs.comms.dialect import mavlink, new_codec
from gcs.comms.peer import PeerVehicle
from gcs.monitor import Monitor, VehicleState, mode_name, progress_along


def wire(msg):
    return new_codec().parse_buffer(msg.pack(new_codec(3, 1)))[0]


def heartbeat(custom_mode, armed=False, autopilot=3):
    base = mavlink.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0
    return wire(mavlink.MAVLink_heartbeat_message(2, autopilot, base, custom_mode, 4, 3))


def test_mode_names_by_flavour():
    assert mode_name("ardupilot", 3) == "AUTO" and mode_name("ardupilot", 6) == "RTL"
    assert mode_name("px4", (4 << 16) | (4 << 24)) == "AUTO.MISSION"
    assert mode_name("px4", 3 << 16) == "POSCTL"


def test_state_folds_telemetry_and_raises_alerts():
    s = VehicleState(3, "ardupilot")
    assert s.update(heartbeat(4, armed=True)) == []
    assert (s.mode, s.armed) == ("GUIDED", True)
    pos = mavlink.MAVLink_global_position_int_message(
        0, 404168000, -37038000, 670000, 20000, 150, -20, 5, 0
    )
    s.update(wire(pos))
    assert (s.lat, s.lon, s.alt) == pytest.approx((40.4168, -3.7038, 20.0))
    assert s.velocity == pytest.approx((1.5, -0.2, 0.05))
    sys_status = mavlink.MAVLink_sys_status_message(0, 0, 0, 0, 15800, 0, 50, 0, 0, 0, 0, 0, 0)
    assert s.update(wire(sys_status)) == []
    low = mavlink.MAVLink_sys_status_message(0, 0, 0, 0, 14000, 0, 18, 0, 0, 0, 0, 0, 0)
    assert s.update(wire(low)) == [("low_battery", {"percent": 18})]
    alerts = s.update(heartbeat(6, armed=True))
    assert ("failsafe_or_return", {"mode": "RTL"}) in alerts
    active = mavlink.MISSION_STATE_ACTIVE
    s.update(wire(mavlink.MAVLink_mission_current_message(4, 9, active, 0)))
    assert (s.current_item, s.total_items, s.mission_state) == (4, 9, "ACTIVE")
    s.update(wire(mavlink.MAVLink_mission_item_reached_message(4)))
    complete = mavlink.MAVLink_mission_current_message(8, 9, mavlink.MISSION_STATE_COMPLETE, 0)
    done = s.update(wire(complete))
    assert done == [("mission_complete", {"items": 9})] and s.items_reached == [4]
    s.update(wire(mavlink.MAVLink_statustext_message(4, b"PreArm: GPS not healthy", 0, 0)))
    assert s.statustext[-1] == "PreArm: GPS not healthy"


def test_progress_fraction_eta_remaining_and_cross_track():
    route = [(0.0, 0.0), (100.0, 0.0), (100.0, 100.0)]
    p = progress_along(route, (50.0, 3.0), leg=1, speed=5.0)
    assert p.fraction == pytest.approx(0.25) and p.cross_track_m == pytest.approx(3.0)
    assert p.remaining_m == pytest.approx(150.0) and p.eta_s == pytest.approx(30.0)
    assert p.remaining_route == [(50.0, 0.0), (100.0, 0.0), (100.0, 100.0)]
    end = progress_along(route, (100.0, 100.0), leg=2)
    assert end.fraction == pytest.approx(1.0) and end.remaining_route == [(100.0, 100.0)]
    # the item already names leg 2 while the (older) position is still on leg 1: on the path
    late = progress_along(route, (80.0, 1.0), leg=2)
    assert late.cross_track_m == pytest.approx(1.0)
    off = progress_along(route, (50.0, 30.0), leg=2)
    assert off.cross_track_m == pytest.approx(30.0)


def test_monitor_snapshot_and_event_subscription(run):
    async def main():
        async with Network(discover=False) as net:
            link = await net.add_link("udpin:127.0.0.1:0")
            monitor = Monitor(net)
            events = monitor.events()
            peer = await PeerVehicle(("127.0.0.1", link.local_address[1]), 4, "px4").start()
            first = await asyncio.wait_for(anext(events), 5)
            assert (first.kind, first.system) == ("vehicle_found", 4)
            peer.send(mavlink.MAVLink_sys_status_message(0, 0, 0, 0, 16000, 0, 60, 0, 0, 0, 0,
                                                         0, 0))  # fmt: skip
            peer.send(mavlink.MAVLink_sys_status_message(0, 0, 0, 0, 14000, 0, 15, 0, 0, 0, 0,
                                                         0, 0))  # fmt: skip
            alert = await asyncio.wait_for(anext(events), 5)
            assert (alert.kind, alert.detail) == ("low_battery", {"percent": 15})
            [row] = monitor.snapshot()
            assert row["system"] == 4 and row["flavour"] == "px4" and row["battery_pct"] == 15
            assert row["loss"] == 0.0 and row["heartbeat_age_s"] < 2
            await events.aclose()
            await monitor.close()
            await peer.close()

    run(main())
