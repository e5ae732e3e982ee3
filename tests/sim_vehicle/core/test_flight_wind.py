"""Wind: presets, Dryden statistics (loose), gust shape, seeding."""

import math

import numpy as np
import pytest

from sim_vehicle.core import Fleet, WindPreset
from sim_vehicle.core.backend import SCALAR, VECTOR
from sim_vehicle.core.wind import PRESETS, Wind, dryden_scales


def test_dryden_scales_at_20m():
    lu, lw, su, sw = dryden_scales(20.0, 10.0, SCALAR)
    assert lw == pytest.approx(20.0, rel=1e-6)
    assert lu == pytest.approx(116.0, rel=0.02)
    assert sw == pytest.approx(1.0) and su == pytest.approx(1.8 * sw, rel=0.03)


def test_no_wind_is_zero():
    w = Wind(["none"], [0], 0, SCALAR, 0.02)
    for k in range(10):
        assert w.update(k * 0.02, 20.0, 0.0, 0.0, 0.0) == (0.0, 0.0, 0.0)


def test_dryden_sigmas_match_standard():
    # 300 vehicles in one batch, turbulence only, hovering at 20 m, 600 s of wind
    preset = WindPreset(mean_speed=0.0, mean_heading=0.0, w20=10.0)
    n, ts = 300, 0.02
    w = Wind([preset] * n, range(n), 5, VECTOR, ts)
    zero = np.zeros(n)
    z = np.full(n, 20.0)
    samples = []
    for k in range(30000):
        vx, vy, vz = w.update(k * ts, z, zero, zero, zero)
        if k > 5000 and k % 25 == 0:
            samples.append((vx.copy(), vy.copy(), vz.copy()))
    arr = np.array(samples)  # (T, 3, n)
    std = arr.std(axis=(0, 2))
    _, _, su, sw = dryden_scales(20.0, 10.0, SCALAR)
    assert std[0] == pytest.approx(su, rel=0.2)
    assert std[1] == pytest.approx(su, rel=0.2)
    assert std[2] == pytest.approx(sw, rel=0.15)

    # vertical turbulence decorrelates much faster than longitudinal (L_w << L_u)
    def lag_corr(x, lag):
        return np.mean([np.corrcoef(x[:-lag, j], x[lag:, j])[0, 1] for j in range(0, n, 10)])

    assert lag_corr(arr[:, 2, :], 40) < lag_corr(arr[:, 0, :], 40)


def test_mean_wind_and_gust_shape():
    preset = WindPreset(
        mean_speed=2.0,
        mean_heading=math.pi / 2,
        gust_amplitude=3.0,
        gust_rise=3.0,
        gust_hold=2.0,
        gust_rate=0.2,
    )
    w = Wind([preset], [0], 1, SCALAR, 0.02)
    t0 = w.g0
    speeds = []
    for k in range(int((t0 + 9.0) / 0.02)):
        t = (k + 1) * 0.02
        vx, vy, vz = w.update(t, 20.0, 0.0, 0.0, 0.0)
        if t < t0:
            assert (vx, vy) == pytest.approx((0.0, 2.0), abs=1e-12) and vz == 0.0
        speeds.append((t, vx, vy - 2.0))
    ts = np.array([t for t, _, _ in speeds])
    mag = np.array([math.hypot(x, y) for _, x, y in speeds])

    def at(t):
        return mag[np.argmin(np.abs(ts - t))]

    assert at(t0 + 1.5) == pytest.approx(1.5, abs=0.05)  # half-way up the 1-cosine
    assert at(t0 + 4.0) == pytest.approx(3.0, abs=1e-6)  # hold at V_m
    assert at(t0 + 6.5) == pytest.approx(1.5, abs=0.05)  # half-way down
    assert at(t0 + 8.0) < 0.01  # over after 2 T_g + T_hold = 8 s
    assert w.g0 >= t0 + 8.0  # the next gust starts after this one


def test_wind_seeded_and_independent_of_batch():
    def trace(n, backend):
        f = Fleet(n, wind="strong", seed=11, backend=backend)
        for i in range(n):
            f.reset(i, (0.0, 0.0, 20.0))
        out = []
        for _ in range(50):
            f.step(20)
            out.append(f.wind_velocity(n - 1 if n == 1 else 0))
        return np.array(out)

    a, b, c = trace(1, "scalar"), trace(3, "vector"), trace(1, "scalar")
    assert np.array_equal(a, c)
    assert np.allclose(a, b, atol=1e-12)
    d = Fleet(1, wind="strong", seed=12)
    d.reset(0, (0.0, 0.0, 20.0))
    d.step(1000)
    assert d.wind_velocity(0) != tuple(a[-1])


def test_presets_ordered_by_strength():
    w = [PRESETS[k].w20 for k in ("none", "light", "medium", "strong")]
    assert w == sorted(w)
    assert PRESETS["medium"].scaled(2.0).gust_amplitude == 2 * PRESETS["medium"].gust_amplitude
