"""The registration's numerical parts against plain reference implementations (random data)."""

from __future__ import annotations

import numpy as np
import pytest

from gcs.payload import register as reg


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_blocks_are_the_block_means_bit_for_bit(k):
    rng = np.random.default_rng(k)
    a = rng.integers(-3, 4, (6 * k, 10 * k)) / rng.integers(1, 4, (6 * k, 10 * k))
    a = a.astype(np.float32)
    ref = a.reshape(6, k, 10, k).mean(axis=(1, 3))
    out = reg._blocks(a, k)
    assert out.dtype == np.float32 and out.shape == (6, 10)
    assert np.array_equal(out, ref)


def _window_max_reference(acc, d):
    """The brute force: every offset of the (2d + 1)^2 window in (a, b) order, strict >."""
    n0, n1 = acc.shape
    best = np.full_like(acc, -np.inf)
    arg = np.zeros(acc.shape, np.int32)
    pad = np.pad(acc, d, constant_values=-np.inf)
    for a in range(-d, d + 1):
        for b in range(-d, d + 1):
            cand = pad[d + a : d + a + n0, d + b : d + b + n1]
            better = cand > best
            best = np.where(better, cand, best)
            arg = np.where(better, (a + d) * (2 * d + 1) + (b + d), arg)
    return best, arg


@pytest.mark.parametrize("d", [1, 2, 4])
def test_window_max_equals_the_brute_force_ties_included(d):
    rng = np.random.default_rng(d)
    for acc in (rng.normal(size=(17, 23)), rng.integers(0, 3, (17, 23)).astype(float)):
        best, arg = reg._window_max(acc, d)
        ref_best, ref_arg = _window_max_reference(acc, d)
        assert np.array_equal(best, ref_best)
        assert np.array_equal(arg, ref_arg)  # the integer case has many ties


def test_the_kept_mask_gives_the_samples_of_the_full_mask(tmp_path):
    rng = np.random.default_rng(5)
    mask = rng.random((61, 83)) > 0.5  # a width that is no multiple of 8
    path = tmp_path / "7.png"
    reg.save_mask(path, mask)
    row = {"id": 7, "file_path": str(path), "analysis": {"size_px": [83, 61]}}
    for s in (2, 3):
        shape, samples = reg._image_samples(row, None, s)
        assert shape == (61, 83)
        assert np.array_equal(samples, mask[s // 2 :: s, s // 2 :: s])
