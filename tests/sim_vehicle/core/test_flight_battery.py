"""Battery: monotone drain, sag under load, bounds; GPS noise helper."""

import itertools

import numpy as np
import pytest

from sim_vehicle.core import BatteryParams, Fleet, Reference
from sim_vehicle.core.gps import GpsNoise


def test_battery_drains_monotonically_and_sags_under_load():
    fleet = Fleet(1, battery=BatteryParams(capacity_mah=300.0))
    fleet.reset(0, (0.0, 0.0, 10.0))
    trace = []
    for k in range(60):
        if k == 30:  # climb hard: more power, more current, lower voltage
            fleet.set_reference(0, Reference(pos=(0.0, 0.0, 30.0)))
        fleet.step(250)
        trace.append(fleet.battery(0))
    used = [b.consumed_mah for b in trace]
    rem = [b.remaining for b in trace]
    assert all(b > a for a, b in itertools.pairwise(used))
    assert all(b <= a for a, b in itertools.pairwise(rem))
    assert 0.0 <= rem[-1] < rem[0] <= 1.0
    hover, climb = trace[28], trace[31]
    assert climb.current > hover.current and climb.voltage < hover.voltage
    # hover power ~ 4 d Omega^3 / efficiency: about 50 W on a 3S pack -> ~4 A
    assert 3.0 < hover.current < 6.0
    assert 11.0 < hover.voltage < 12.6


def test_battery_idle_when_disarmed_and_recharge():
    fleet = Fleet(1)
    fleet.reset(0, (0.0, 0.0, 0.0))
    fleet.step(5000)
    b = fleet.battery(0)
    assert b.current == pytest.approx(BatteryParams().avionics_w / b.voltage, rel=0.05)  # avionics
    fleet.recharge(0)
    assert fleet.battery(0).consumed_mah == 0.0 and fleet.battery(0).remaining == 1.0


@pytest.mark.parametrize("backend", ["scalar", "vector", "auto"])
def test_a_charge_set_before_the_first_update_is_kept(backend):
    """Regression: the vector battery's current and charge were one array until its first
    update, so set_battery before it (a BATTERY_RESET just after boot) was zeroed again by
    its current: the pack read full."""
    fleet = Fleet(3, backend=backend)
    fleet.set_battery(1, 0.4)
    assert fleet.battery(1).remaining == pytest.approx(0.4)
    assert fleet.battery(0).remaining == fleet.battery(2).remaining == 1.0
    fleet.step(5)  # fewer steps than one battery update
    assert fleet.battery(1).remaining == pytest.approx(0.4, abs=1e-3)


def test_battery_empties_and_stays_bounded():
    fleet = Fleet(1, battery=BatteryParams(capacity_mah=20.0))
    fleet.reset(0, (0.0, 0.0, 10.0))
    fleet.step(15000)
    b = fleet.battery(0)
    assert b.remaining == 0.0 and b.voltage > 0.0


def test_gps_noise_statistics_and_seed():
    g1, g2 = GpsNoise(seed=3), GpsNoise(seed=3)
    pts = np.array([g1.position((0.0, 0.0, 0.0), t * 0.2) for t in range(3000)])
    assert np.array_equal(pts[:5], [g2.position((0, 0, 0), t * 0.2) for t in range(5)])
    assert np.abs(pts).max() < 5.0
    assert 0.05 < pts[:, 0].std() < 1.5
    assert g1.eph > 0 and g1.epv > 0
