"""Equations of motion, mixer, RK4 and ground contact."""

import math

import numpy as np
import pytest

from sim_vehicle.core import Fleet, QuadParams, Reference
from sim_vehicle.core.backend import SCALAR
from sim_vehicle.core.dynamics import constants, forces, mix, step, step_one

P = QuadParams()
C = constants(P)
HOVER = P.omega_hover


def test_os4_hover_speed():
    assert P.omega_hover == pytest.approx(225.7, abs=0.1)
    assert P.omega_max == pytest.approx(1.6 * HOVER)


def test_hover_is_equilibrium():
    s = [0, 0, 10, 0, 0, 0, 0, 0, 0.4, 0, 0, 0]
    new = step_one(s, [HOVER] * 4, [0, 0, 0])
    assert np.allclose(new, s, atol=1e-12)


def test_free_fall_and_drag():
    s = [0, 0, 100, 0, 0, 0, 0, 0, 0, 0, 0, 0]
    for _ in range(500):
        s = step_one(s, [0] * 4, [0, 0, 0])
    # 1 s of fall with linear drag: vz = -(m g / kd)(1 - exp(-kd t / m))
    vt = P.m * P.g / P.kd
    assert s[5] == pytest.approx(-vt * (1 - math.exp(-P.kd / P.m)), rel=1e-8)


def test_wind_drag_pushes_downwind():
    s = [0, 0, 10, 0, 0, 0, 0, 0, 0, 0, 0, 0]
    new = step_one(s, [HOVER] * 4, [5.0, 0, 0])
    assert new[3] == pytest.approx(P.kd * 5.0 / P.m * 0.002, rel=1e-3)


def test_torque_signs():
    # rotor 4 faster than 2 -> positive roll acceleration; 3 faster than 1 -> positive pitch
    s = [0, 0, 10] + [0] * 9
    w = HOVER
    assert step_one(s, [w, w - 5, w, w + 5], [0, 0, 0])[9] > 0
    assert step_one(s, [w - 5, w, w + 5, w], [0, 0, 0])[10] > 0
    # faster 2 and 4 -> positive yaw acceleration
    assert step_one(s, [w - 5, w + 5, w - 5, w + 5], [0, 0, 0])[11] > 0
    # positive pitch with zero yaw accelerates towards +x; positive roll towards -y
    tilt = [0, 0, 10, 0, 0, 0, 0.1, 0.0, 0, 0, 0, 0]
    assert step_one(tilt, [w] * 4, [0, 0, 0])[4] < 0
    tilt = [0, 0, 10, 0, 0, 0, 0.0, 0.1, 0, 0, 0, 0]
    assert step_one(tilt, [w] * 4, [0, 0, 0])[3] > 0


def test_mixer_inverts_forces_inside_limits():
    u = (7.0, 0.05, -0.03, 0.004)
    w = mix(*u, C, SCALAR)
    assert np.allclose(forces(*w, C)[:4], u, rtol=1e-12, atol=1e-12)


def test_mixer_keeps_attitude_authority_when_saturated():
    # far too much thrust and yaw: roll/pitch forces survive, collective and yaw give way
    u = (40.0, 0.3, -0.2, 0.5)
    w = mix(*u, C, SCALAR)
    assert max(w) <= P.omega_max + 1e-9 and min(w) >= 0
    f = forces(*w, C)
    assert f[1] == pytest.approx(0.3) and f[2] == pytest.approx(-0.2)
    assert f[0] < 40.0


def test_rk4_fourth_order():
    s0 = [0, 0, 10, 1, -1, 0.5, 0.3, -0.2, 0.1, 1.0, -0.5, 0.8]
    om = [HOVER * 1.1, HOVER * 0.9, HOVER * 1.05, HOVER * 0.95]

    def run(dt, n):
        s = list(s0)
        for _ in range(n):
            s = step_one(s, om, [1, 2, 0], dt=dt)
        return np.array(s)

    ref = run(0.0005, 400)
    e1 = np.abs(run(0.004, 50) - ref).max()
    e2 = np.abs(run(0.002, 100) - ref).max()
    assert e1 / e2 > 10  # ~16 for a 4th-order method


def test_pure_batch_step_matches_single():
    rng = np.random.default_rng(0)
    st = np.column_stack(
        [
            rng.uniform(-5, 5, (4, 2)),
            rng.uniform(1, 10, 4),
            rng.normal(0, 1, (4, 3)),
            rng.normal(0, 0.2, (4, 3)),
            rng.normal(0, 0.5, (4, 3)),
        ]
    )
    om = rng.uniform(200, 250, (4, 4))
    wi = rng.normal(0, 2, (4, 3))
    batch = step(st, om, wi)
    for k in range(4):
        assert np.allclose(batch[k], step_one(st[k], om[k], wi[k]), atol=1e-12)


def test_ground_contact_no_sinking_no_sliding():
    fleet = Fleet(1, wind="strong", seed=0)
    fleet.reset(0, (3.0, 4.0, 0.0), yaw=0.5)
    fleet.step(2000)
    assert fleet.on_ground(0)
    assert fleet.position(0) == (3.0, 4.0, 0.0)
    assert fleet.attitude(0) == pytest.approx((0.0, 0.0, 0.5))
    # armed with a reference on the ground: still sits
    fleet.set_motors_enabled(0, True)
    fleet.step(1000)
    assert fleet.on_ground(0) and fleet.position(0)[2] == 0.0


def test_disarm_in_air_falls_then_rests():
    fleet = Fleet(1)
    fleet.reset(0, (0.0, 0.0, 2.0))
    fleet.set_motors_enabled(0, False)
    zs = []
    for _ in range(200):
        fleet.step(5)
        zs.append(fleet.position(0)[2])
    assert min(zs) == 0.0 and all(z >= 0.0 for z in zs)
    assert fleet.on_ground(0) and fleet.velocity(0) == (0.0, 0.0, 0.0)
    assert max(fleet.rotor_speeds(0)) == 0.0


def test_takeoff_and_land_cycle():
    fleet = Fleet(1, controller="asmc")
    fleet.reset(0, (0.0, 0.0, 0.0))
    fleet.set_motors_enabled(0, True)
    fleet.set_reference(0, Reference(pos=(0.0, 0.0, 5.0)))
    fleet.step(3000)
    assert not fleet.on_ground(0) and abs(fleet.position(0)[2] - 5.0) < 0.1
    fleet.set_reference(0, Reference(pos=(0.0, 0.0, -0.5)))
    fleet.step(4000)
    assert fleet.on_ground(0) and fleet.position(0)[2] == 0.0


def test_motor_lag_slows_response():
    fast, slow = Fleet(1), Fleet(1, params=QuadParams(motor_tau=0.05))
    for f in (fast, slow):
        f.reset(0, (0.0, 0.0, 10.0))
        f.set_reference(0, Reference(pos=(0.0, 0.0, 11.0)))
        f.step(25)
    assert slow.velocity(0)[2] < fast.velocity(0)[2]
    slow.step(3000)
    assert abs(slow.position(0)[2] - 11.0) < 0.05
