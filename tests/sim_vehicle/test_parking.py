"""Parked vehicles (runner.PARK_EVERY): an idle vehicle is ticked less often, a message wakes
it at once, and a flight with parking is the flight without it, bit for bit."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from sim_vehicle.runner import SimConfig, Simulation

GCS = mav.MAVLink(None, 255, 190)


def _msg(m):
    """A message as the transport hands it over (decoded, with its source ids)."""
    return mav.MAVLink(None).parse_buffer(m.pack(GCS))[0]


def _cmd(sysid: int, command: int, *p: float):
    p = (*p, *([0.0] * (7 - len(p))))
    return _msg(mav.MAVLink_command_long_message(sysid, 1, command, 0, *p))


def _fly(park: bool) -> Simulation:
    """Vehicle 1: GUIDED, armed, takes off to 8 m, lands and disarms; vehicle 2 stays idle."""
    sim = Simulation(SimConfig(count=2, park=park))
    script = {
        300: [_cmd(1, mav.MAV_CMD_DO_SET_MODE, 1, 4), _cmd(1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)],
        301: [_cmd(1, mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 8.0)],
        900: [_cmd(1, mav.MAV_CMD_DO_SET_MODE, 1, 9)],  # LAND
    }
    for tick in range(3600):
        for m in script.get(tick, ()):
            for lk in sim.links:
                lk.handle(m, 0.0)
        sim.guidance_tick(0.0)
        for lk in sim.links:  # as the runner's loop: events and telemetry out
            lk.poll(0.0)
            lk.out.clear()
    return sim


def test_parked_flight_is_the_unparked_flight():
    a, b = _fly(park=False), _fly(park=True)
    assert a.fleet.states.tolist() == b.fleet.states.tolist()
    for la, lb in zip(a.links, b.links, strict=True):
        assert (la.ap.armed, la.ap.mode, la.ap.t) == (lb.ap.armed, lb.ap.mode, lb.ap.t)
    assert b.fleet.t == pytest.approx(36.0)
    # vehicle 1 flew, landed and disarmed; both end parked
    assert not b.links[0].ap.armed and b.fleet.on_ground(0)
    assert b.links[0].parked and b.links[1].parked


def test_a_message_wakes_a_parked_vehicle():
    sim = Simulation(SimConfig(count=1))
    for _ in range(300):
        sim.guidance_tick(0.0)
    lk = sim.links[0]
    assert lk.parked and lk.ap.t == pytest.approx(sim.fleet.t - 0.01)
    lk.handle(_cmd(1, mav.MAV_CMD_DO_SET_MODE, 1, 4), 0.0)
    assert not lk.parked
    lk.handle(_cmd(1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1), 0.0)
    sim.guidance_tick(0.0)  # not a PARK_EVERY tick: it runs because the message woke it
    assert lk.ap.armed and not lk.parked  # armed: never parked
