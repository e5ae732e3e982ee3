"""The shortcuts of gcs.payload.detect give the same bits as the plain computations they
replace (the plain ones are written out here as the reference)."""

from __future__ import annotations

import numpy as np
import pytest

from gcs.payload import detect as D


def _lerp_rows_plain(g: np.ndarray, j0: np.ndarray, s: np.ndarray) -> np.ndarray:
    out = g[j0]
    out *= (1 - s)[:, None]
    below = g[j0 + 1]
    below *= s[:, None]
    out += below
    return out


@pytest.mark.parametrize(("h", "block"), [(512, 16), (500, 16), (48, 16), (33, 8), (7, 4)])
def test_lerp_rows_is_the_gathered_blend(h, block):
    rng = np.random.default_rng(h)
    ny = -(-h // block)
    g = (rng.normal(300.0, 5.0, (ny, 37))).astype(np.float32)
    j0, s = D._lerp_index(h, ny, block)
    want = _lerp_rows_plain(g, j0, s)
    got = D._lerp_rows(g, j0, s)
    assert got.dtype == np.float32 and got.shape == want.shape
    assert np.array_equal(got.view(np.uint32), want.view(np.uint32))


def test_lerp_rows_with_uneven_runs_takes_the_general_path():
    rng = np.random.default_rng(1)
    g = rng.normal(0.0, 1.0, (5, 9)).astype(np.float32)
    j0 = np.array([0, 0, 1, 1, 1, 2, 2, 3, 3, 3, 3], dtype=np.intp)
    s = rng.random(len(j0)).astype(np.float32)
    assert np.array_equal(D._lerp_rows(g, j0, s), _lerp_rows_plain(g, j0, s))


def _box_plain(a: np.ndarray, k: int) -> np.ndarray:
    """The k x k mean by shifted sums of the edge-padded image, in the detector's order."""
    h, w = a.shape
    p = np.pad(a, k // 2, mode="edge")
    rows = p[:h] + p[1 : 1 + h]
    for i in range(2, k):
        rows += p[i : i + h]
    out = rows[:, :w] + rows[:, 1 : 1 + w]
    for j in range(2, k):
        out += rows[:, j : j + w]
    return out * np.float32(1.0 / (k * k))


@pytest.mark.parametrize("k", [3, 5])
def test_box_of_a_padded_buffer_is_the_plain_box(k):
    rng = np.random.default_rng(k)
    a = rng.normal(0.0, 2.0, (40, 57)).astype(np.float32)
    r = k // 2
    p = np.full((40 + 2 * r, 57 + 2 * r), np.nan, dtype=np.float32)  # border: overwritten
    p[r:-r, r:-r] = a
    want = _box_plain(a, k)
    assert np.array_equal(D._box_padded(p, k), want)
    assert np.array_equal(D._box(a, k), want)
    assert np.array_equal(p[r:-r, r:-r], a)  # the image in the middle is left as it was
