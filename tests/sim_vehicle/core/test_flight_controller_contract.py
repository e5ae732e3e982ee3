"""Contract every controller behind the common interface must meet (hover, steps, bounds)."""

import math

import numpy as np
import pytest

from sim_vehicle.core import Fleet, QuadParams, Reference
from sim_vehicle.core.controller import CONTROLLER_NAMES

P = QuadParams()


@pytest.fixture(params=CONTROLLER_NAMES)
def controller(request):
    return request.param


def test_hover_holds(controller):
    fleet = Fleet(1, controller=controller)
    fleet.reset(0, (3.0, -2.0, 15.0), yaw=1.0)
    fleet.step(2500)
    assert math.dist(fleet.position(0), (3.0, -2.0, 15.0)) < 1e-3
    assert max(abs(v) for v in fleet.velocity(0)) < 1e-3
    assert fleet.attitude(0)[2] == pytest.approx(1.0, abs=1e-4)
    for w in fleet.rotor_speeds(0):
        assert w == pytest.approx(P.omega_hover, rel=1e-3)


def test_hover_holds_in_light_wind(controller):
    fleet = Fleet(1, controller=controller, wind="light", seed=3)
    fleet.reset(0, (0.0, 0.0, 20.0))
    errs = []
    for _ in range(100):
        fleet.step(50)
        errs.append(math.dist(fleet.position(0), (0.0, 0.0, 20.0)))
    assert max(errs[20:]) < 0.5


@pytest.mark.parametrize(
    ("target", "axis"),
    [((2.0, 0.0, 10.0), 0), ((0.0, 2.0, 10.0), 1), ((0.0, 0.0, 12.0), 2)],
)
def test_position_step_settles(controller, target, axis):
    fleet = Fleet(1, controller=controller)
    fleet.reset(0, (0.0, 0.0, 10.0))
    fleet.set_reference(0, Reference(pos=target))
    trace = []
    for _ in range(400):  # 8 s
        fleet.step(10)
        trace.append(fleet.position(0)[axis])
    trace = np.array(trace)
    final = target[axis]
    assert abs(trace[-1] - final) < 0.05
    assert trace.max() - final < 0.5  # overshoot below 25 %
    settled = np.nonzero(np.abs(trace - final) > 0.1)[0]
    assert settled[-1] * 0.02 < 6.0  # within 10 cm after 6 s


def test_yaw_step_settles(controller):
    fleet = Fleet(1, controller=controller)
    fleet.reset(0, (0.0, 0.0, 10.0), yaw=0.0)
    fleet.set_reference(0, Reference(pos=(0.0, 0.0, 10.0), yaw=1.5))
    fleet.step(2500)
    assert fleet.attitude(0)[2] == pytest.approx(1.5, abs=0.02)
    assert math.dist(fleet.position(0), (0.0, 0.0, 10.0)) < 0.1


def test_bounded_under_strong_wind_and_large_steps(controller):
    fleet = Fleet(1, controller=controller, wind="strong", seed=4)
    fleet.reset(0, (0.0, 0.0, 20.0))
    fleet.set_reference(0, Reference(pos=(30.0, -20.0, 35.0), yaw=3.0))
    tilt = 0.0
    for _ in range(300):  # 15 s
        fleet.step(25)
        st = fleet.state(0)
        assert all(math.isfinite(v) for v in st)
        tilt = max(tilt, abs(st[6]), abs(st[7]))
        assert max(fleet.rotor_speeds(0)) <= P.omega_max + 1e-9
        assert min(fleet.rotor_speeds(0)) >= 0.0
    assert tilt < 0.8
    assert math.dist(fleet.position(0), (30.0, -20.0, 35.0)) < 2.0


def test_reference_feedforward_is_used(controller):
    # a reference moving at constant velocity is tracked with a small error
    fleet = Fleet(1, controller=controller)
    fleet.reset(0, (0.0, 0.0, 10.0))
    err = 0.0
    for k in range(1500):
        t = k * fleet.dt
        fleet.set_reference(0, Reference(pos=(t, 0.0, 10.0), vel=(1.0, 0.0, 0.0)))
        fleet.step(1)
        if t > 2.0:
            err = max(err, abs(fleet.position(0)[0] - (t + fleet.dt)))
    assert err < 0.5
