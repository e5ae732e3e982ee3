"""The registration's numerical parts against plain reference implementations (random data)."""

from __future__ import annotations

import numpy as np
import pytest

from gcs.payload import register as reg
from gcs.payload import register_obs as robs
from gcs.payload import register_scores as rs


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_blocks_are_the_block_means_bit_for_bit(k):
    rng = np.random.default_rng(k)
    a = rng.integers(-3, 4, (6 * k, 10 * k)) / rng.integers(1, 4, (6 * k, 10 * k))
    a = a.astype(np.float32)
    ref = a.reshape(6, k, 10, k).mean(axis=(1, 3))
    out = rs.blocks(a, k)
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
        best, arg = rs.window_max(acc, d)
        ref_best, ref_arg = _window_max_reference(acc, d)
        assert np.array_equal(best, ref_best)
        assert np.array_equal(arg, ref_arg)  # the integer case has many ties


def test_the_kept_mask_gives_the_samples_of_the_full_mask(tmp_path):
    rng = np.random.default_rng(5)
    mask = rng.random((61, 83)) > 0.5  # a width that is no multiple of 8
    path = tmp_path / "7.png"
    robs.save_mask(path, mask)
    row = {"id": 7, "file_path": str(path), "analysis": {"size_px": [83, 61]}}
    for s in (2, 3):
        shape, samples = robs.image_samples(row, None, s)
        assert shape == (61, 83)
        assert np.array_equal(samples, mask[s // 2 :: s, s // 2 :: s])


def test_the_kept_mask_reader_equals_np_load_and_falls_back_for_other_arrays(tmp_path):
    rng = np.random.default_rng(6)
    packed = np.packbits(rng.random((37, 90)) > 0.5, axis=1)
    np.save(tmp_path / "a.npy", packed)
    out = robs.load_packed(tmp_path / "a.npy")
    assert out.dtype == np.uint8 and np.array_equal(out, packed)
    other = rng.random((3, 4, 5)).astype(np.float32)  # not a kept mask: np.load reads it
    np.save(tmp_path / "b.npy", other)
    assert np.array_equal(robs.load_packed(tmp_path / "b.npy"), other)
    (tmp_path / "c.npy").write_bytes((tmp_path / "a.npy").read_bytes()[:-5])  # cut short
    with pytest.raises(ValueError):
        robs.load_packed(tmp_path / "c.npy")


def test_local_positions_in_one_call_equal_the_row_by_row_ones():
    from gcs.geo import LocalFrame

    fr = LocalFrame.around([-4.25, -4.24], [50.44, 50.45])
    rows = [{"lon": -4.245, "lat": 50.443}, {"lon": None, "lat": 50.4}, {"lat": 1.0},
            {"lon": "-4.241", "lat": 50.449}]  # fmt: skip
    got = reg._local_positions(rows, fr)
    assert sorted(got) == [0, 3]
    for n in (0, 3):
        assert got[n] == tuple(map(float, fr.to_local(float(rows[n]["lon"]),
                                                      float(rows[n]["lat"]))))  # fmt: skip
    assert reg._local_positions([{"lon": 200.0, "lat": 0.0}], fr) == {}  # out of range
