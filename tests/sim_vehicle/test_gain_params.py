"""Controller-gain parameters (ASMC_*, PSC_* / MPC_*): over real UDP with pymavlink, and
in-process through the runner's Simulation, where setting one changes how the vehicle flies."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from sim_vehicle.core import ASMCGains, PIDGains
from sim_vehicle.runner import SimConfig, Simulation

M = mav
REAL32 = M.MAV_PARAM_TYPE_REAL32
_mk = mav.MAVLink(None, srcSystem=255, srcComponent=190)


def wire(msg):
    """`msg` as a vehicle receives it: packed and decoded by pymavlink."""
    return _mk.decode(bytearray(msg.pack(_mk)))


def param_set(name: str, value: float, target: int = 1):
    return wire(M.MAVLink_param_set_message(target, 1, name.encode(), value, REAL32))


@pytest.mark.parametrize(
    ("persona", "pid_name"), [("ardupilot", "PSC_POSXY_P"), ("px4", "MPC_XY_P")]
)
def test_gain_param_set_and_read_back_over_udp(sim_gcs, persona, pid_name):
    _, gcs = sim_gcs("--autopilot", persona)
    for name, new in (("ASMC_XY_LAMBDA", 1.5), (pid_name, 0.5)):
        gcs.send(M.MAVLink_param_set_message(1, 1, name.encode(), new, REAL32))
        echo = gcs.recv("PARAM_VALUE", 3, cond=lambda m, n=name: m.param_id == n)
        assert echo is not None and echo.param_value == pytest.approx(new)
        assert echo.param_type == REAL32
        gcs.send(M.MAVLink_param_request_read_message(1, 1, name.encode(), -1))
        back = gcs.recv("PARAM_VALUE", 3, cond=lambda m, n=name: m.param_id == n)
        assert back is not None and back.param_value == pytest.approx(new)
    # out of range (a lambda of 0 would not be a sliding surface): refused, old value answered
    gcs.send(M.MAVLink_param_set_message(1, 1, b"ASMC_XY_LAMBDA", 0.0, REAL32))
    echo = gcs.recv("PARAM_VALUE", 3, cond=lambda m: m.param_id == "ASMC_XY_LAMBDA")
    assert echo.param_value == pytest.approx(1.5)


def _fly(sim: Simulation, seconds: float, target=None) -> list[float]:
    """Guidance ticks for `seconds` of sim time; max |position - reference| per vehicle."""
    f, worst = sim.fleet, [0.0] * sim.fleet.n
    end = f.t + seconds
    while f.t < end - 1e-9:
        sim.guidance_tick(f.t)
        for i in range(f.n):
            worst[i] = max(worst[i], math.dist(f.position(i), f.reference(i).pos))
    return worst


def test_param_set_changes_that_vehicles_controller_and_its_flight():
    """In-process, through Simulation (the runner's wiring): PARAM_SET ASMC_XY_LAMBDA on vehicle
    1 only; both fly the same 30 m leg, the softer one lags its reference clearly more."""
    sim = Simulation(SimConfig(count=2))
    f, (a, b) = sim.fleet, sim.links
    a.handle(param_set("ASMC_XY_LAMBDA", 1.5), wall=0.0)
    assert f.gains(0).xy.lam == 1.5 and f.gains(0).xy.xi0 == pytest.approx(0.5625)
    assert f.gains(1) == ASMCGains()  # the other vehicle keeps its gains
    assert a.params.wire("ASMC_XY_LAMBDA") == 1.5 and b.params.wire("ASMC_XY_LAMBDA") == 3.0
    _fly(sim, 2.5)  # position estimate ready
    guided = next(k for k, (n, _) in a.persona.modes.items() if n == "GUIDED")
    for lk in sim.links:
        assert lk.ap.set_mode(guided) == M.MAV_RESULT_ACCEPTED
        assert lk.ap.arm() == M.MAV_RESULT_ACCEPTED
        assert lk.ap.takeoff(10) == M.MAV_RESULT_ACCEPTED
    _fly(sim, 12)
    for i, lk in enumerate(sim.links):
        assert f.position(i)[2] == pytest.approx(10.0, abs=0.3)
        assert lk.ap.reposition((5.0 * i, 30.0, 10.0), None) == M.MAV_RESULT_ACCEPTED
    soft, stiff = _fly(sim, 20)
    assert soft > 2.0 * stiff and soft > 0.4, (soft, stiff)
    for i in range(2):  # both still get there
        assert math.dist(f.position(i), (5.0 * i, 30.0, 10.0)) < 0.3


def test_start_values_and_the_other_controllers_gains():
    """--param values apply at start; a PID vehicle takes PSC_* and ignores ASMC_*."""
    sim = Simulation(SimConfig(count=2, params={"ASMC_XY_LAMBDA": 2.0, "ASMC_MAX_TILT": 0.3}))
    for i in range(2):
        g = sim.fleet.gains(i)
        assert g.xy.lam == 2.0 and g.xy.xi0 == 1.0 and g.max_tilt == 0.3
        assert g.z == ASMCGains().z
    sim = Simulation(SimConfig(count=1, controller="pid"))
    link = sim.links[0]
    link.handle(param_set("ASMC_XY_LAMBDA", 1.5), wall=0.0)
    assert sim.fleet.gains(0) == PIDGains()  # stored, unused by the PID
    link.handle(param_set("PSC_VELXY_P", 3.0), wall=0.0)
    assert sim.fleet.gains(0) == PIDGains(vel_xy_p=3.0)
