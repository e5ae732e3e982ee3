"""Smoke tests of the public Fleet API the autopilot adapter builds on."""

import pytest

from sim_vehicle.core import Fleet, QuadParams, Reference, TrajectoryFollower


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


def _flight(backend, seed, n=2):
    fleet = Fleet(
        n=n,
        controller=["asmc", "pid"][:n],
        wind=["strong", "medium"][:n],
        seed=seed,
        backend=backend,
    )
    for i in range(n):
        fleet.reset(i, (0.0, 3.0 * i, 15.0))
        fleet.follow(i, TrajectoryFollower([(0, 3 * i, 15), (20, 3 * i, 15)], 2.0))
    fleet.step(3000)
    return [fleet.state(i) for i in range(n)]


def test_reproducible_with_seed_and_backend_independent():
    a, b = _flight("scalar", 5), _flight("scalar", 5)
    assert a == b
    v = _flight("vector", 5)
    assert all(x == pytest.approx(y, abs=1e-9) for x, y in zip(a, v, strict=True))
    assert _flight("scalar", 6) != a


def test_per_vehicle_wind_and_follow_detach():
    fleet = Fleet(n=2, wind=["none", "strong"], seed=1)
    fleet.reset(0, (0.0, 0.0, 10.0))
    fleet.reset(1, (5.0, 0.0, 10.0))
    tf = TrajectoryFollower.goto((0.0, 0.0, 10.0), (4.0, 0.0, 10.0), speed=2.0)
    fleet.follow(0, tf)
    assert fleet.follower(0) is tf
    fleet.step(500)
    assert fleet.wind_velocity(0) == (0.0, 0.0, 0.0)
    assert fleet.wind_velocity(1) != (0.0, 0.0, 0.0)
    fleet.follow(0, None)
    assert fleet.follower(0) is None and fleet.reference(0).vel == (0.0, 0.0, 0.0)
    fleet.set_reference(0, Reference(pos=(1.0, 1.0, 10.0)))
    fleet.step(3000)
    assert fleet.position(0) == pytest.approx((1.0, 1.0, 10.0), abs=0.05)


def test_bad_arguments_raise():
    with pytest.raises(ValueError):
        Fleet(n=2, controller="lqr")
    with pytest.raises(ValueError):
        Fleet(n=2, wind="hurricane")
    with pytest.raises(ValueError):
        Fleet(n=2, wind=["none"])
