"""Smoke tests of the public Fleet API the autopilot adapter builds on."""

import pytest

from sim_vehicle.core import Fleet, QuadParams, Reference


@pytest.mark.parametrize("controller", ["asmc", "pid"])
def test_hover_reset_holds_position(controller):
    fleet = Fleet(n=2, params=QuadParams(), controller=controller, seed=0)
    fleet.reset(0, position=(1.0, 2.0, 10.0), yaw=0.3)
    fleet.reset(1, position=(5.0, 0.0, 0.0))
    fleet.step(1000)
    assert fleet.t == pytest.approx(2.0)
    x, y, z = fleet.position(0)
    assert abs(x - 1.0) < 0.05 and abs(y - 2.0) < 0.05 and abs(z - 10.0) < 0.05
    assert fleet.attitude(0)[2] == pytest.approx(0.3, abs=0.01)
    assert fleet.on_ground(1) and not fleet.on_ground(0)
    assert fleet.position(1) == (5.0, 0.0, 0.0)


def test_takeoff_through_reference():
    fleet = Fleet(n=1, controller="asmc")
    fleet.reset(0, position=(0.0, 0.0, 0.0))
    fleet.set_motors_enabled(0, True)
    fleet.set_reference(0, Reference(pos=(0.0, 0.0, 3.0)))
    fleet.step(4000)
    assert abs(fleet.position(0)[2] - 3.0) < 0.1
    assert not fleet.on_ground(0)
    b = fleet.battery(0)
    assert 0.0 < b.remaining < 1.0 and b.consumed_mah > 0.0 and b.current > 0.0
