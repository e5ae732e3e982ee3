"""The panel mask and the local panel background of a thermal image: steps 1 and 2 of
:func:`gcs.payload.detect.detect` (see that module's docstring), and the box smoothing of step
3. Kelvin (H, W) float32 arrays in, pixel conventions as :mod:`gcs.payload.detect`."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from gcs.payload.detect_types import DetectParams

__all__ = ["background", "panel_mask"]


def panel_mask(image_k: np.ndarray, params: DetectParams = DetectParams()) -> np.ndarray:
    """Boolean (H, W): True on panel pixels (the warm Otsu class), see the module docstring."""
    sample = image_k[::2, ::2].ravel()
    lo, hi = float(sample.min()), float(sample.max())
    if not hi > lo:
        return np.full(image_k.shape, params.unimodal == "panel")
    counts, edges = _histogram(sample, lo, hi)
    centres = 0.5 * (edges[:-1] + edges[1:])
    w0 = np.cumsum(counts).astype(float)
    m0 = np.cumsum(counts * centres)
    total, mtotal = w0[-1], m0[-1]
    w1 = total - w0
    with np.errstate(divide="ignore", invalid="ignore"):
        mean0 = m0 / w0
        mean1 = (mtotal - m0) / w1
        between = w0 * w1 * (mean0 - mean1) ** 2
    between[~np.isfinite(between)] = -1.0
    k = int(np.argmax(between))
    frac = min(w0[k], w1[k]) / total
    if mean1[k] - mean0[k] < params.panel_contrast_k or frac < params.panel_min_fraction:
        return np.full(image_k.shape, params.unimodal == "panel")
    return image_k > edges[k + 1]


def _histogram(sample: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """``np.histogram(sample, 256, (lo, hi))``, the same counts for less work when the values
    are the camera's centi-kelvin steps (float32 c / 100, as :func:`load_image` makes them):
    each distinct value is binned once, weighted by how often it occurs (a few thousand
    values, not the 80,000 samples)."""
    centi = np.multiply(sample, np.float32(100.0))
    np.rint(centi, out=centi)
    # rint(100 x) does not decrease with x: its extremes are those of the sample's extremes
    c_lo, c_hi = (float(np.rint(np.float32(x) * np.float32(100.0))) for x in (lo, hi))
    if sample.dtype == np.float32 and c_lo >= 0 and c_hi < 65536 and c_hi - c_lo < 20000:
        steps = np.divide(centi, np.float32(100.0), dtype=np.float32)
        if np.array_equal(steps, sample):  # every value is exactly its centi-kelvin step
            occurs = np.bincount(centi.astype(np.intp))[int(c_lo) :]
            which = np.flatnonzero(occurs)
            values = np.divide(which + c_lo, np.float32(100.0), dtype=np.float32)
            counts, edges = np.histogram(values, 256, (lo, hi), weights=occurs[which])
            return counts.astype(np.intp), edges
    return np.histogram(sample, bins=256, range=(lo, hi))


def _block_medians(values: np.ndarray, valid: np.ndarray, min_count: int) -> np.ndarray:
    """Median over the last axis of the `valid` entries; NaN where fewer than `min_count`."""
    return _sorted_medians(np.where(valid, values, np.inf), valid.sum(axis=-1), min_count)


def _sorted_medians(filled: np.ndarray, n: np.ndarray, min_count: int) -> np.ndarray:
    """:func:`_block_medians` of ``filled`` (the valid entries, +inf for the others; sorted
    in place) and ``n`` (the number of valid entries of each)."""
    filled.sort(axis=-1)
    lo = np.clip((n - 1) // 2, 0, None)[..., None]
    hi = np.clip(n // 2, 0, None)[..., None]
    med = 0.5 * (np.take_along_axis(filled, lo, -1) + np.take_along_axis(filled, hi, -1))[..., 0]
    return np.where(n >= max(min_count, 1), med, np.nan)


def _lerp_index(n_out: int, n_in: int, block: int) -> tuple[np.ndarray, np.ndarray]:
    """Indexes i0 and weights t: linear interpolation from tile centres to pixel centres,
    value = g[i0] (1 - t) + g[i0 + 1] t (clamped flat beyond the outer tile centres)."""
    pos = np.clip((np.arange(n_out) + 0.5) / block - 0.5, 0.0, max(n_in - 1, 0))
    i0 = np.minimum(np.floor(pos).astype(np.intp), max(n_in - 2, 0))
    t = (pos - i0).astype(np.float32) if n_in > 1 else np.zeros(n_out, np.float32)
    return i0, t


def background(
    image_k: np.ndarray,
    mask: np.ndarray,
    *,
    gsd_m: float | None = None,
    params: DetectParams = DetectParams(),
) -> np.ndarray:
    """Local panel background (H, W) kelvin: two-scale robust median (step 2 of
    :mod:`gcs.payload.detect`'s docstring)."""
    h, w = image_k.shape
    b = params.block_px
    if gsd_m:
        window_px = max(params.window_m / gsd_m, 2 * b)
    else:
        window_px = params.window_px
    nb = max(1, round(window_px / b))
    nb += 1 - nb % 2  # odd, centred
    ny, nx = -(-h // b), -(-w // b)
    # each tile's median from every other pixel of every other row (a quarter of them: the
    # tile's level is as well known from 64 panel pixels as from 256, at a quarter of the sort)
    s = 2 if b % 2 == 0 and b >= 8 else 1
    bs = b // s
    sub, msk = image_k[::s, ::s], mask[::s, ::s]
    if sub.shape != (ny * bs, nx * bs):  # tiles cut by the border: padded (as not panel)
        img = np.zeros((ny * bs, nx * bs), dtype=np.float32)
        img[: sub.shape[0], : sub.shape[1]] = sub
        pad = np.zeros((ny * bs, nx * bs), dtype=bool)
        pad[: sub.shape[0], : sub.shape[1]] = msk
        sub, msk = img, pad
    # the tiles' panel pixels (+inf elsewhere) from the strided views in one pass, split into
    # tiles by the last reshape (one copy), sorted in place; the counts from the tiled mask
    # (a sum over two strided axes is twice as slow as the copy and a sum over the last one)
    filled = np.where(msk, sub, np.float32(np.inf))
    tiles = filled.reshape(ny, bs, nx, bs).transpose(0, 2, 1, 3).reshape(ny, nx, bs * bs)
    count = msk.reshape(ny, bs, nx, bs).transpose(0, 2, 1, 3).reshape(ny, nx, bs * bs).sum(-1)
    first = _sorted_medians(tiles, count, int(params.block_min_fraction * bs * bs))
    good = np.isfinite(first)
    if not good.any():
        vals = image_k[mask] if mask.any() else image_k.ravel()
        return np.full((h, w), float(np.median(vals)), dtype=np.float32)
    # the window keeps its full size at the image border, shifted inwards: a window cut by
    # the border (a quarter of it in a corner) is dominated by a hot module lying there,
    # which then raised its own background and split into a hot blob and a faint "halo"
    wy, wx = min(nb, ny), min(nb, nx)
    win = np.lib.stride_tricks.sliding_window_view(first, (wy, wx))
    iy = np.clip(np.arange(ny) - wy // 2, 0, ny - wy)
    ix = np.clip(np.arange(nx) - wx // 2, 0, nx - wx)
    # the windows shifted inwards repeat near the border (half a window of tiles share one):
    # each distinct window's median once (a third of them at 640 x 512), then spread out
    uy, iy = np.unique(iy, return_inverse=True)
    ux, ix = np.unique(ix, return_inverse=True)
    win = win[np.ix_(uy, ux)].reshape(len(uy), len(ux), wy * wx)  # a copy: sorted in place
    # NaN (a tile without its median) sorts last, as +inf would; the windows' counts of tiles
    # with a median from the integral image of those tiles (no pass over the windows)
    ii = np.zeros((ny + 1, nx + 1), dtype=np.intp)
    ii[1:, 1:] = good.cumsum(0).cumsum(1)
    top, bot, left, right = ii[uy], ii[uy + wy], ux, ux + wx
    count = bot[:, right] - top[:, right] - bot[:, left] + top[:, left]
    second = _sorted_medians(win, count, 1)[iy][:, ix]
    holes = ~np.isfinite(second)
    if holes.any():  # no panel tile within a window: nearest tile that has one
        idx = ndimage.distance_transform_edt(holes, return_distances=False, return_indices=True)
        second = second[idx[0], idx[1]]
    # separable bilinear interpolation (no BLAS: its threads contend on a busy machine)
    g = second.astype(np.float32)
    if nx > 1:
        i0, t = _lerp_index(w, nx, b)
        g = g[:, i0] * (1 - t) + g[:, i0 + 1] * t
    else:
        g = np.repeat(g, w, axis=1)
    if ny > 1:
        j0, s = _lerp_index(h, ny, b)
        return _blend_rows(g, j0, s)
    return np.repeat(g, h, axis=0)


def _blend_rows(g: np.ndarray, j0: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Rows ``g[j0] (1 - s) + g[j0 + 1] s`` (float32, (len(j0), W)): the products and the
    sum of gathering the rows and blending them (same bits), in three passes over the image
    instead of five: between the outer tile centres the rows come in runs of one ``j0`` with
    the same weights in each run, blended by broadcasting from ``g`` without gathering it."""
    h, w = len(j0), g.shape[1]
    t0, t1 = (1 - s)[:, None], s[:, None]
    out = np.empty((h, w), dtype=np.float32)
    cuts = [0, *(np.flatnonzero(j0[1:] != j0[:-1]) + 1).tolist(), h]
    lens = np.diff(cuts)
    a, z = 1, len(lens) - 1  # the interior runs (the outer ones are half as long)
    n, run = z - a, int(lens[a]) if len(lens) > 2 else 0
    r0, r1 = cuts[a], cuts[z]
    regular = n > 1 and (lens[a:z] == run).all()
    if regular:
        w0, w1 = t0[r0:r1].reshape(n, run, 1), t1[r0:r1].reshape(n, run, 1)
        regular = bool((w0 == w0[:1]).all() and (w1 == w1[:1]).all())
    if not regular:
        r0 = r1 = 0
    else:
        rows = j0[r0:r1:run]
        blk = out[r0:r1].reshape(n, run, w)
        np.multiply(g[rows][:, None, :], t0[r0 : r0 + run], out=blk)
        blk += g[rows + 1][:, None, :] * t1[r0 : r0 + run]
    for a0, a1 in ((0, r0), (r1, h)):  # the rest: gathered
        if a1 > a0:
            part = out[a0:a1]
            np.multiply(g[j0[a0:a1]], t0[a0:a1], out=part)
            part += g[j0[a0:a1] + 1] * t1[a0:a1]
    return out


def _box(a: np.ndarray, k: int) -> np.ndarray:
    """Mean over a k x k box (edges repeated), by shifted sums: several times faster than
    ndimage.uniform_filter on float32 images. The edge is padded by hand (np.pad's own cost
    was a fifth of the whole); the sums are added in the same order as ever (same bits)."""
    if k <= 1:
        return a
    h, w = a.shape
    r = k // 2
    p = np.empty((h + 2 * r, w + 2 * r), dtype=a.dtype)
    p[r : r + h, r : r + w] = a
    return _box_padded(p, k)


def _box_padded(p: np.ndarray, k: int) -> np.ndarray:
    """:func:`_box` of the image ``p[r:-r, r:-r]`` (r = k // 2) that the caller wrote into
    the middle of ``p`` (saves a copy of the image); ``p``'s border is overwritten."""
    r = k // 2
    h, w = p.shape[0] - 2 * r, p.shape[1] - 2 * r
    a = p[r : r + h, r : r + w]
    p[:r, r : r + w] = a[:1]
    p[r + h :, r : r + w] = a[-1:]
    p[:, :r] = p[:, r : r + 1]
    p[:, r + w :] = p[:, r + w - 1 : r + w]
    rows = p[:h] + p[1 : 1 + h]
    for i in range(2, k):
        rows += p[i : i + h]
    out = rows[:, :w] + rows[:, 1 : 1 + w]
    for j in range(2, k):
        out += rows[:, j : j + w]
    out *= np.float32(1.0 / (k * k))
    return out
