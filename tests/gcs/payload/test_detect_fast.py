"""The shortcuts of gcs.payload.detect and detect_background give the same bits as the plain
computations they replace (the plain ones are written out here as the reference)."""

from __future__ import annotations

import numpy as np
import pytest

from gcs.payload import detect_background as D


def _lerp_rows_plain(g: np.ndarray, j0: np.ndarray, s: np.ndarray) -> np.ndarray:
    out = g[j0]
    out *= (1 - s)[:, None]
    below = g[j0 + 1]
    below *= s[:, None]
    out += below
    return out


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


def _background_plain(image_k, mask, gsd_m, params):
    """The two-scale background the plain way: tiles and windows copied out, NaN / mask
    tested on the copies, rows gathered (the detector's arithmetic, in its order)."""
    from scipy import ndimage

    h, w = image_k.shape
    b = params.block_px
    window_px = max(params.window_m / gsd_m, 2 * b) if gsd_m else params.window_px
    nb = max(1, round(window_px / b))
    nb += 1 - nb % 2
    ny, nx = -(-h // b), -(-w // b)
    s = 2 if b % 2 == 0 and b >= 8 else 1
    bs = b // s
    sub = np.zeros((ny * bs, nx * bs), dtype=np.float32)
    msk = np.zeros((ny * bs, nx * bs), dtype=bool)
    sub[: -(-h // s), : -(-w // s)] = image_k[::s, ::s]
    msk[: -(-h // s), : -(-w // s)] = mask[::s, ::s]
    tiles = sub.reshape(ny, bs, nx, bs).transpose(0, 2, 1, 3).reshape(ny, nx, bs * bs)
    tmask = msk.reshape(ny, bs, nx, bs).transpose(0, 2, 1, 3).reshape(ny, nx, bs * bs)
    first = D._block_medians(tiles, tmask, int(params.block_min_fraction * bs * bs))
    wy, wx = min(nb, ny), min(nb, nx)
    win = np.lib.stride_tricks.sliding_window_view(first, (wy, wx))
    iy = np.clip(np.arange(ny) - wy // 2, 0, ny - wy)
    ix = np.clip(np.arange(nx) - wx // 2, 0, nx - wx)
    win = win[iy][:, ix].reshape(ny, nx, wy * wx)
    second = D._block_medians(win, np.isfinite(win), 1)
    holes = ~np.isfinite(second)
    if holes.any():
        idx = ndimage.distance_transform_edt(holes, return_distances=False, return_indices=True)
        second = second[idx[0], idx[1]]
    g = second.astype(np.float32)
    i0, t = D._lerp_index(w, nx, b)
    g = g[:, i0] * (1 - t) + g[:, i0 + 1] * t
    j0, t = D._lerp_index(h, ny, b)
    return _lerp_rows_plain(g, j0, t)


@pytest.mark.parametrize(
    ("shape", "gsd"), [((512, 640), 0.016), ((512, 640), None), ((83, 97), 0.03), ((64, 70), None)]
)
def test_background_is_the_plain_two_scale_median(shape, gsd):
    from tests.gcs.payload.test_detect import four_kinds_scene

    params = D.DetectParams()
    rng = np.random.default_rng(7)
    if shape == (512, 640):
        image = four_kinds_scene(angle=17.0, seed=3).render(0.0, 0.0, 20.0, heading_deg=30.0)
    else:
        image = rng.normal(300.0, 3.0, shape).astype(np.float32)
    image = np.round(image * 100).astype(np.float32) / np.float32(100)
    mask = D.panel_mask(image, params)
    if not mask.any() or mask.all():
        mask = rng.random(shape) < 0.4  # a patchy mask: tiles and windows without panel
    mask[:, : shape[1] // 2] = False  # no panel in the left half: windows without a median
    want = _background_plain(image, mask, gsd, params)
    got = D.background(image, mask, gsd_m=gsd, params=params)
    assert np.array_equal(got.view(np.uint32), want.view(np.uint32))


def test_labels_in_the_grown_pixels_box_are_the_whole_images():
    """detect labels the grown pixels in their bounding box only: ndimage.label numbers the
    components in raster order, so the numbers are those of the whole image."""
    from scipy import ndimage

    rng = np.random.default_rng(2)
    eight = np.ones((3, 3), dtype=bool)
    for _ in range(60):
        grow = ndimage.binary_dilation(rng.random((90, 120)) < 0.01, eight, int(rng.integers(3)))
        grow[: int(rng.integers(0, 20))] = False
        grow[:, int(rng.integers(100, 121)) :] = False
        if not grow.any():
            continue
        rows, cols = np.flatnonzero(grow.any(axis=1)), np.flatnonzero(grow.any(axis=0))
        box = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
        whole, n = ndimage.label(grow, structure=eight)
        part, m = ndimage.label(grow[box], structure=eight)
        assert m == n and np.array_equal(part, whole[box])


@pytest.mark.parametrize(
    ("h", "block"), [(512, 16), (500, 16), (48, 16), (33, 8), (7, 4), (40, 40)]
)
def test_blend_rows_is_the_gathered_blend(h, block):
    rng = np.random.default_rng(h)
    ny = max(-(-h // block), 2)
    g = rng.normal(300.0, 5.0, (ny, 37)).astype(np.float32)
    j0, s = D._lerp_index(h, ny, block)
    want = _lerp_rows_plain(g, j0, s)
    got = D._blend_rows(g, j0, s)
    assert got.dtype == np.float32 and np.array_equal(got.view(np.uint32), want.view(np.uint32))
    j0 = np.array([0, 0, 1, 1, 1, 2, 2, 3, 3, 3, 3])  # uneven runs: gathered throughout
    s = rng.random(len(j0)).astype(np.float32)
    assert np.array_equal(D._blend_rows(g[:1].repeat(5, 0) + 1, j0, s),
                          _lerp_rows_plain(g[:1].repeat(5, 0) + 1, j0, s))  # fmt: skip
