"""Algorithm 1: heading saturation, constant-speed stamping, Eq. 5 reference model, yaw."""

import math

import numpy as np
import pytest

from sim_vehicle.core import TrajectoryFollower, saturate_heading
from sim_vehicle.core.trajectory import TimedPolyline, cross_track_distance, turn_angle


def xy(points):
    return [(round(p[0], 9), round(p[1], 9)) for p in points]


def test_turn_angle_signs():
    assert turn_angle((0, 0), (1, 0), (1, 1)) == pytest.approx(math.pi / 2)
    assert turn_angle((0, 0), (1, 0), (1, -1)) == pytest.approx(-math.pi / 2)
    assert turn_angle((0, 0, 0), (0, 0, 5), (1, 0, 5)) is None  # vertical leg: no heading


def test_saturation_drops_hairpin():
    kept, dropped = saturate_heading([(0, 0), (10, 0), (0, 1)])
    assert xy(kept) == [(0, 0), (0, 1)]
    assert xy(dropped) == [(10, 0)]


def test_saturation_keeps_right_angles():
    # back-and-forth lane change: exactly 90 degree turns are kept
    path = [(0, 2), (40, 2), (40, 6), (0, 6), (0, 10), (40, 10)]
    kept, dropped = saturate_heading(path)
    assert xy(kept) == path and dropped == []


def test_saturation_rechecks_new_neighbours():
    # (10,0) turns by ~177 deg -> dropped; then (0,0.5) turns by -87 deg -> kept
    kept, _ = saturate_heading([(0, 0), (10, 0), (0, 0.5), (10, 1)])
    assert xy(kept) == [(0, 0), (0, 0.5), (10, 1)]
    # a zig-zag of acute turns collapses step by step to a fixed point
    zig = [(0, 0), (10, 1), (0, 2), (10, 3), (0, 4)]
    kept, dropped = saturate_heading(zig)
    assert len(dropped) >= 2
    for a, b, c in zip(kept, kept[1:], kept[2:], strict=False):
        assert abs(turn_angle(a, b, c)) <= math.pi / 2 + 1e-6


def test_saturation_keeps_endpoints_and_merges_duplicates():
    kept, _ = saturate_heading([(0, 0), (0, 0), (5, 0), (5, 0), (5, 5)])
    assert xy(kept) == [(0, 0), (5, 0), (5, 5)]


def test_time_stamps_at_constant_speed():
    line = TimedPolyline([(0, 0, 10), (6, 0, 10), (6, 8, 10)], speed=2.0, t0=5.0)
    assert list(line.stamps) == pytest.approx([5.0, 8.0, 12.0])
    assert line.at(6.5) == pytest.approx([3.0, 0.0, 10.0])
    assert line.at(100.0) == pytest.approx([6.0, 8.0, 10.0])


def test_reference_model_starts_at_rest_and_settles():
    tf = TrajectoryFollower([(0, 0, 10), (20, 0, 10)], speed=2.0, t0=1.0)
    r0 = tf.reference_at(0.0)
    assert r0.pos == pytest.approx((0, 0, 10)) and r0.vel == pytest.approx((0, 0, 0))
    end = tf.reference_at(tf.t_end + 15.0)
    assert end.pos == pytest.approx((20, 0, 10), abs=1e-3)
    assert tf.done(tf.t_end + 15.0) and not tf.done(tf.t_end - 1.0)


def test_reference_model_lag_and_derivatives():
    # on a long straight line at v the critically damped model lags by 2 zeta v / omega
    v, omega = 2.0, 1.5
    tf = TrajectoryFollower([(0, 0, 0), (100, 0, 0)], speed=v, omega=omega, yaw="fixed")
    r = tf.reference_at(30.0)
    assert 30.0 * v - r.pos[0] == pytest.approx(2 * v / omega, rel=1e-3)
    assert r.vel[0] == pytest.approx(v, rel=1e-4) and r.acc[0] == pytest.approx(0, abs=1e-3)
    # velocity is the derivative of position, acceleration of velocity
    h = 0.01
    a, b = tf.reference_at(3.0), tf.reference_at(3.0 + h)
    mid = tf.reference_at(3.0 + h / 2)
    assert (b.pos[0] - a.pos[0]) / h == pytest.approx(mid.vel[0], rel=1e-3)
    assert (b.vel[0] - a.vel[0]) / h == pytest.approx(mid.acc[0], rel=1e-2)


def test_yaw_follows_segment_heading_unwrapped():
    path = [(0, 0, 5), (10, 0, 5), (10, 10, 5), (0, 10, 5), (0, 0, 5), (10, 0, 5)]
    tf = TrajectoryFollower(path, speed=2.0, initial_yaw=0.0)
    psi = [tf.reference_at(t).yaw for t in np.arange(0, tf.t_end + 10, 0.5)]
    assert np.all(np.diff(psi) >= -1e-9)  # turning left all the way: monotone, unwrapped
    assert psi[-1] == pytest.approx(2 * math.pi, abs=0.01)
    fixed = TrajectoryFollower(path, speed=2.0, yaw="fixed", fixed_yaw=0.7)
    assert fixed.reference_at(12.3).yaw == 0.7 and fixed.reference_at(12.3).yaw_rate == 0.0


def test_goto_and_saturation_report():
    tf = TrajectoryFollower.goto((0, 0, 10), (3, 4, 10), speed=1.0, t0=2.0)
    assert tf.duration == pytest.approx(5.0)
    tf2 = TrajectoryFollower([(0, 0, 0), (10, 0, 0), (0, 1, 0)], speed=1.0)
    assert len(tf2.dropped) == 1 and len(tf2.waypoints) == 2


def test_cross_track_distance():
    poly = [(0, 0, 0), (10, 0, 0), (10, 10, 0)]
    d = cross_track_distance([(5, 1, 0), (12, 5, 0), (-3, -4, 0), (10, 0, 2)], poly)
    assert d == pytest.approx([1.0, 2.0, 5.0, 2.0])
