"""Fleet.set_gains: controller gains changed at run time, per vehicle, on both backends."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from sim_vehicle.core import ASMCGains, Fleet, PIDGains, Reference

STEP = 5.0  # m, x step of the set-point
N = 3  # vehicle 0 gets new gains, 1 and 2 keep the defaults


def slow(controller: str, gains):
    """Gains that track position more sluggishly: half the x/y lambda (xi_0 as (lambda/2)^2,
    like the ASMC_XY_LAMBDA parameter) or half the PID's position P."""
    if controller == "asmc":
        lam = gains.xy.lam / 2
        return replace(gains, xy=replace(gains.xy, lam=lam, xi0=(lam / 2) ** 2))
    return replace(gains, pos_xy_p=gains.pos_xy_p / 2)


def step_response(controller: str, backend: str, change: bool = True, seconds: float = 6.0):
    """N vehicles hover 1 s, vehicle 0 maybe gets slow gains, all step STEP m east; returns the
    (samples, N, 12) states every 0.1 s after the step."""
    fleet = Fleet(N, controller=controller, backend=backend)
    for i in range(N):
        fleet.reset(i, (0.0, 4.0 * i, 10.0))
    fleet.step(500)
    if change:
        fleet.set_gains(0, slow(controller, fleet.gains(0)))
    for i in range(N):
        fleet.set_reference(i, Reference(pos=(STEP, 4.0 * i, 10.0)))
    out = []
    for _ in range(round(seconds / 0.1)):
        fleet.step(50)
        out.append([fleet.state(i) for i in range(N)])
    return np.array(out)


def rise_time(x: np.ndarray) -> float:
    """Seconds until x first reaches 90 % of the step."""
    return (int(np.argmax(x >= 0.9 * STEP)) + 1) * 0.1


@pytest.mark.parametrize("controller", ["asmc", "pid"])
def test_lower_position_gain_slows_the_step_response_of_that_vehicle_only(controller):
    changed = step_response(controller, "vector")
    plain = step_response(controller, "vector", change=False)
    x_slow, x_ref = changed[:, 0, 0], changed[:, 1, 0]
    assert x_slow.max() >= 0.9 * STEP and x_ref.max() >= 0.9 * STEP  # both get there
    assert rise_time(x_slow) >= rise_time(x_ref) + 0.3, (rise_time(x_slow), rise_time(x_ref))
    assert x_slow[19] < x_ref[19] - 0.5  # 2 s after the step: measurably behind
    # the other vehicles fly exactly as without any change
    np.testing.assert_allclose(changed[:, 1:], plain[:, 1:], rtol=0, atol=1e-12)


@pytest.mark.parametrize("controller", ["asmc", "pid"])
def test_scalar_and_vector_backends_agree(controller):
    a = step_response(controller, "scalar")
    v = step_response(controller, "vector")
    np.testing.assert_allclose(a, v, rtol=0, atol=1e-9)


@pytest.mark.parametrize("backend", ["scalar", "vector"])
def test_same_gains_mid_flight_change_nothing(backend):
    """Setting gains does not reset the vehicle: re-setting its current gains mid-flight (the
    adaptive gains have moved away from xi_0 by then) leaves the flight bit-identical."""
    runs = []
    for touch in (False, True):
        fleet = Fleet(2, controller=["asmc", "pid"], backend=backend)
        for i in range(2):
            fleet.reset(i, (0.0, 4.0 * i, 10.0))
            fleet.set_reference(i, Reference(pos=(STEP, 4.0 * i, 12.0)))
        fleet.step(600)
        if touch:
            for i in range(2):
                fleet.set_gains(i, fleet.gains(i))
        fleet.step(600)
        runs.append(fleet.states)
    assert np.array_equal(runs[0], runs[1])


def test_adaptive_gains_are_kept_and_clipped_to_the_new_bounds():
    fleet = Fleet(1, backend="scalar")
    fleet.reset(0, (0.0, 0.0, 10.0))
    fleet.set_reference(0, Reference(pos=(STEP, 0.0, 10.0)))
    fleet.step(500)
    ctrl = fleet.groups[0].ctrl
    xi = ctrl.xi_x
    g = fleet.gains(0)
    assert g.xy.xi0 < xi <= g.xy.xi_max  # adapted
    lam = 1.5 * g.xy.lam  # higher bounds: xi stays where it is
    fleet.set_gains(0, replace(g, xy=replace(g.xy, lam=lam)))
    assert ctrl.xi_x == xi
    low = replace(g, xy=replace(g.xy, lam=1.0, xi0=0.25))  # xi_max 0.69: clipped down
    fleet.set_gains(0, low)
    assert ctrl.xi_x == pytest.approx(low.xy.xi_max)
    assert fleet.gains(0) == low


def test_wrong_or_bad_gains_raise():
    fleet = Fleet(2, controller=["asmc", "pid"])
    with pytest.raises(ValueError):
        fleet.set_gains(0, PIDGains())
    with pytest.raises(ValueError):
        fleet.set_gains(1, ASMCGains())
    g = ASMCGains()
    with pytest.raises(ValueError):  # xi_0 above the damping bound
        fleet.set_gains(0, replace(g, xy=replace(g.xy, xi0=100.0)))
    with pytest.raises(ValueError):
        fleet.set_gains(1, PIDGains(pos_xy_p=float("nan")))
    assert fleet.gains(0) == ASMCGains() and fleet.gains(1) == PIDGains()
    assert fleet.controller(0) == "asmc" and fleet.controller(1) == "pid"
