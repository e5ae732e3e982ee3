"""The compiled flight core (sim_vehicle/core/_kernel.c) flies bit for bit as the scalar Python
backend: paper Eqs. 1-4 and the ASMC of Eq. 7 unchanged, only faster."""

import numpy as np
import pytest

from sim_vehicle.core import ASMCGains, Fleet, Reference, TrajectoryFollower
from sim_vehicle.core.asmc import Channel
from sim_vehicle.core.compiled import AVAILABLE

pytestmark = pytest.mark.skipif(not AVAILABLE, reason="sim_vehicle.core._kernel is not built")


def _flight(backend: str, wind: str, follow: bool) -> Fleet:
    """Three vehicles: take off by references, fly a corner (followers or pushed references),
    one gets new gains mid-flight, one is disarmed in the air (falls and lands), one never
    arms (rests on the ground the whole time)."""
    f = Fleet(4, wind=wind, seed=7, backend=backend, controller=["asmc"] * 3 + ["pid"])
    for i in range(4):
        f.reset(i, (10.0 * i, 0.0, 0.0), yaw=0.2 * i)
    for i in (0, 1, 3):
        f.set_motors_enabled(i, True)
        f.set_reference(i, Reference.hold((10.0 * i, 0.0, 8.0), 0.5))
    f.step(1500)
    f.set_gains(1, ASMCGains(xy=Channel(3.5, 3.0625, 2.0, 0.2, 1.2, 0.5)))
    for i in (0, 1, 3):
        x = 10.0 * i
        tf = TrajectoryFollower([(x, 0, 8), (x + 15, 0, 9), (x + 15, 12, 9)], 3.0, t0=f.t)
        if follow:
            f.follow(i, tf)
        else:
            for _ in range(160):
                f.set_reference(i, tf.reference_at(f.t))
                f.step(5)
    if follow:
        f.step(800)
    f.set_motors_enabled(0, False)  # cut in the air: it falls, touches down, rests
    f.step(1200)
    return f


@pytest.mark.parametrize(("wind", "follow"), [("strong", False), ("medium", True)])
def test_compiled_flies_bit_for_bit_as_scalar(wind, follow):
    a, b = _flight("scalar", wind, follow), _flight("compiled", wind, follow)
    assert b.backend == "compiled" and b.controller(3) == "pid"
    assert np.array_equal(a.states, b.states)  # exactly, not approximately
    for i in range(4):
        assert a.rotor_speeds(i) == b.rotor_speeds(i)
        assert a.on_ground(i) == b.on_ground(i)
        assert a.wind_velocity(i) == pytest.approx(b.wind_velocity(i), abs=1e-12)
        assert a.battery(i) == b.battery(i)  # up to 8 vehicles: the scalar arithmetic
    assert a.on_ground(0) and a.on_ground(2) and not a.on_ground(1)
    assert b.gains(1).xy.lam == 3.5 and b.gains(0).xy.lam == 3.0


def test_resting_vehicle_skips_nothing_observable():
    """A disarmed vehicle on the ground stays exactly where it is and drains only avionics."""
    f = Fleet(2, backend="compiled")
    f.reset(0, (3.0, 4.0, 0.0), yaw=7.0)  # an unwrapped yaw stays as it is
    f.reset(1, (0.0, 0.0, 0.0))
    f.set_motors_enabled(1, True)
    f.set_reference(1, Reference.hold((0.0, 0.0, 5.0)))
    f.step(3000)
    assert f.state(0) == (3.0, 4.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 7.0, 0.0, 0.0, 0.0)
    assert f.on_ground(0) and not f.on_ground(1)
    b0, b1 = f.battery(0), f.battery(1)
    assert 0.0 < b0.consumed_mah < b1.consumed_mah / 5  # 6 W of avionics against ~55 W
    assert b0.current == pytest.approx(6.0 / b0.voltage, rel=0.02)
