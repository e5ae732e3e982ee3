"""gcs.payload.fastmedian.median gives np.median's value, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from gcs.payload.fastmedian import median


@pytest.mark.parametrize("dtype", [np.float32, np.float64, np.int64, np.uint16])
def test_median_is_numpys(dtype):
    rng = np.random.default_rng(5)
    for n in [*range(1, 40), 20479, 20480]:
        for draw in ("normal", "steps"):
            if draw == "normal":
                x = rng.normal(300.0, 4.0, n)
            else:  # many ties, as the camera's centi-kelvin steps give
                x = rng.integers(29000, 29020, n) / 100
            if np.dtype(dtype).kind in "iu":
                x = np.round(x * 100)
            x = x.astype(dtype)
            want = np.median(x)
            got = median(x)
            assert got.dtype == want.dtype, (n, draw)
            bits = np.atleast_1d(got).view(np.uint8), np.atleast_1d(want).view(np.uint8)
            assert np.array_equal(*bits)
            kept = x.copy()
            assert median(x, overwrite=True) == want and sorted(x) == sorted(kept)


def test_median_leaves_its_input_unless_told():
    x = np.array([5.0, 1.0, 4.0, 2.0], dtype=np.float32)
    assert median(x) == np.float32(3.0) and x.tolist() == [5.0, 1.0, 4.0, 2.0]
    assert median(np.arange(6.0).reshape(2, 3)) == 2.5  # not 1-D: np.median itself
