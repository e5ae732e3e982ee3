"""Defect detection in one radiometric thermal image, in pixel space.

Input: a kelvin array (H, W) such as :func:`load_image` returns from the camera's 16-bit grey PNG
(value = centi-kelvin, docs/CONTRACTS.md section 4). Output: :class:`Detection` blobs, warmer
than their local panel background.

Pixel coordinates follow the camera contract: u right, v down, origin at the top-left pixel's
corner, so the centre of pixel (row i, column j) is (u, v) = (j + 0.5, i + 0.5).

The steps of :func:`detect`:

1. **Panel mask.** Panels are warmer than the ground. Otsu's threshold on the histogram splits
   the image in two classes; it is accepted when the class means differ by at least
   ``panel_contrast_k`` and the smaller class has ``panel_min_fraction`` of the pixels. Only
   panel pixels are ever background or detection, so ground texture cannot trigger. A unimodal
   image is taken as all ground (``unimodal="ground"``, the default: nothing found; over a
   ground-mounted plant the strips between rows are always in view, so an image with panels
   is bimodal) or all panel (``"panel"``, e.g. a close-up of one table).
2. **Local background, two scales.** The median of the panel pixels of each
   ``block`` x ``block`` tile (robust to a hot spot inside it), then the median of those tile
   medians over a ``window`` x ``window`` neighbourhood (larger than a module, so a whole hot
   module is an outlier of its window, not its background; at the image border the window
   keeps its size, shifted inwards, so a hot module there is still a minority of it),
   bilinearly interpolated back to every pixel. This follows smooth irradiance drift across
   the image and module-to-module spread larger than a window.
3. **Threshold.** Residual ΔT = image - background on the panel, smoothed by a ``smooth_px`` box
   (shifted sums); robust sigma = 1.4826 x MAD of the panel residual (pixel noise plus module-
   to-module spread, the clutter) and the pixel noise alone (MAD of what the smoothing removed).
   Grown by hysteresis into ΔT > max(``grow_sigma`` noise, ``grow_min_k``), 8-connected
   (scipy.ndimage.label), from seeds that are either *strong*, ΔT > max(``seed_sigma`` sigma,
   ``seed_min_k``), or *locally significant*: a faint blob (a soiling patch, fainter than a warm
   module can be) is kept only when it is small (``local_max_m2``), does not touch the image
   border (a warm module cut by the border looks small) and its peak is above the median of a
   ring of free panel pixels around it (``ring_px``: its own module) by max(``local_sigma``
   noise, ``local_min_k``).
4. **Blobs.** The pixels of a grown component at ``area_fraction`` (half) of its peak or more
   (a blurred edge is cut where it crosses half the step: unbiased area); what is left of the
   component beyond ``nested_margin_px`` of that blob is searched again with its own peak (a
   hot module next to, or under, a hot spot). Size filter
   (``min_area_px``; and ``min_area_m2`` / ``max_area_m2`` when the ground sample distance
   ``gsd_m`` is known), then per blob: centroid, bbox, area (px, m²),
   peak/mean ΔT, second-moment axes (elongation, orientation), fill and box fill.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from gcs.payload.detect_background import _box_padded, background, panel_mask
from gcs.payload.detect_types import Detection, DetectParams
from gcs.payload.fastmedian import median
from gcs.payload.images import ImageError, load_image

__all__ = [
    "DetectParams",
    "Detection",
    "ImageError",
    "background",
    "detect",
    "load_image",
    "panel_mask",
]

_EIGHT = np.ones((3, 3), dtype=bool)


def _ring_level(
    vv: np.ndarray, uu: np.ndarray, resid: np.ndarray, free: np.ndarray, params: DetectParams
) -> float:
    """Median residual of the ``free`` (panel, not grown) pixels around a blob, between
    ``ring_px[0]`` and ``ring_px[1]`` pixels of it: the level of its own module; 0 when fewer
    than ``min_area_px`` such pixels (a blob surrounded by ground)."""
    r0, r1 = params.ring_px
    h, w = resid.shape
    v0, v1 = max(vv.min() - r1, 0), min(vv.max() + r1 + 1, h)
    u0, u1 = max(uu.min() - r1, 0), min(uu.max() + r1 + 1, w)
    blob = np.zeros((v1 - v0, u1 - u0), dtype=bool)
    blob[vv - v0, uu - u0] = True
    outer = ndimage.binary_dilation(blob, _EIGHT, iterations=r1)
    inner = ndimage.binary_dilation(blob, _EIGHT, iterations=r0)
    ring = outer & ~inner & free[v0:v1, u0:u1]
    vals = resid[v0:v1, u0:u1][ring]
    return float(median(vals, overwrite=True)) if len(vals) >= params.min_area_px else 0.0


def _split(
    comp: np.ndarray,
    core: np.ndarray,
    smooth: np.ndarray,
    seed_t: float,
    params: DetectParams,
    depth: int = 2,
) -> list[np.ndarray]:
    """Blobs (boolean masks of the slice) left in component ``comp`` once its hot ``core`` and
    a ``nested_margin_px`` rim around it (the blur of the core's edge) are taken out."""
    rim = ndimage.binary_dilation(core, _EIGHT, iterations=params.nested_margin_px)
    rest = comp & ~rim
    sub, m = ndimage.label(rest, structure=_EIGHT)
    out = []
    for j in range(1, m + 1):
        part = sub == j
        vals = smooth[part]
        if len(vals) < params.min_area_px or vals.max() <= seed_t:
            continue
        blob = part & (smooth >= params.area_fraction * vals.max())
        out.append(blob)
        if depth > 1 and np.count_nonzero(part) - np.count_nonzero(blob) >= 2 * params.min_area_px:
            out.extend(_split(part, blob, smooth, seed_t, params, depth - 1))
    return out


def detect(
    image_k: np.ndarray,
    *,
    gsd_m: float | None = None,
    params: DetectParams = DetectParams(),
    mask: np.ndarray | None = None,
) -> list[Detection]:
    """Warm defects of one thermal image (kelvin, (H, W)); ``gsd_m`` = metres per pixel on the
    ground (nadir) enables the m² size filter and ``area_m2``. ``mask``: the image's
    :func:`panel_mask` when the caller has it already (else computed). Sorted by peak ΔT,
    hottest first."""
    image_k = np.asarray(image_k, dtype=np.float32)
    if image_k.ndim != 2 or min(image_k.shape) < 2:
        raise ImageError(f"a thermal image must be a 2-D array, not shape {image_k.shape}")
    if not np.isfinite(image_k).all():
        raise ImageError("the thermal image has NaN or infinite values")
    if gsd_m is not None and not (math.isfinite(gsd_m) and gsd_m > 0):
        raise ImageError(f"gsd_m must be a positive number of metres, not {gsd_m!r}")
    h, w = image_k.shape
    mask = panel_mask(image_k, params) if mask is None else mask
    if mask.shape != image_k.shape:
        raise ImageError(f"the panel mask is {mask.shape}, the image {image_k.shape}")
    if np.count_nonzero(mask) < params.min_area_px:
        return []
    bg = background(image_k, mask, gsd_m=gsd_m, params=params)
    # the residual, 0 off the panel, written into the middle of the box filter's padded input
    r = params.smooth_px // 2
    padded = np.zeros((h + 2 * r, w + 2 * r), dtype=np.float32)
    resid = padded[r : r + h, r : r + w]
    np.subtract(image_k, bg, out=resid, where=mask)
    smooth = _box_padded(padded, params.smooth_px) if r else resid
    # the robust levels from every st-th pixel of every st-th row: ~20,000 panel pixels of a
    # 640 x 512 image are plenty for a median, and four medians of all of them cost 3 ms
    st = 4 if min(h, w) >= 256 else 2
    sample = smooth[::st, ::st][mask[::st, ::st]]
    med = float(median(sample, overwrite=True))  # (gcs.payload.fastmedian: np.median, 3x faster)
    sigma = 1.4826 * float(median(np.abs(sample - med), overwrite=True)) or 1e-3
    # pixel-scale noise of the smoothed residual, from what the smoothing took out
    k2 = params.smooth_px**2
    fine = (resid[::st, ::st] - smooth[::st, ::st])[mask[::st, ::st]] if k2 > 1 else sample
    spread = median(np.abs(fine - median(fine, overwrite=True)), overwrite=True)
    noise = 1.4826 * float(spread) / math.sqrt(max(k2 - 1, 1))
    strong_t = max(params.seed_sigma * sigma, params.seed_min_k)
    local_t = max(params.local_sigma * noise, params.local_min_k)
    seed_t = min(strong_t, local_t)
    grow_t = max(params.grow_sigma * noise, params.grow_min_k)
    grow = (smooth > grow_t) & mask
    seeds = (smooth > seed_t) & grow
    if not seeds.any():  # nothing to grow from: no need to label the components (~2 ms)
        return []
    # the grown pixels (a few per cent of the image), in raster order, and their bounding box:
    # the components are labelled in that box only (a third of the image less, typically:
    # ndimage.label numbers them in raster order, the same numbers as in the whole image)
    vv, uu = np.divmod(np.flatnonzero(grow), w)
    v0, v1, u0, u1 = int(vv[0]), int(vv[-1]) + 1, int(uu.min()), int(uu.max()) + 1
    box = (slice(v0, v1), slice(u0, u1))
    labels, n = ndimage.label(grow[box], structure=_EIGHT)  # box coordinates
    seeded = np.zeros(n + 1, dtype=bool)
    seeded[labels[seeds[box]]] = True
    seeded[0] = False
    if not seeded.any():
        return []
    # the pixels of the seeded components, not a lookup of every label of the image
    lab = labels[vv - v0, uu - u0]
    sel = seeded[lab]
    vv, uu, lab = vv[sel], uu[sel], lab[sel]
    sm = smooth[vv, uu]
    peak = np.full(n + 1, -np.inf)
    np.maximum.at(peak, lab, sm)
    keep = sm >= params.area_fraction * peak[lab]  # the blob: at least half its peak
    edge = np.zeros(n + 1, dtype=bool)  # the grown component reaches the image border
    sides = [labels[0]] * (v0 == 0) + [labels[-1]] * (v1 == h)
    sides += [labels[:, 0]] * (u0 == 0) + [labels[:, -1]] * (u1 == w)
    if sides:
        edge[np.concatenate(sides)] = True
    grown = np.bincount(lab, minlength=n + 1)
    kept = np.bincount(lab[keep], minlength=n + 1)
    nested = np.flatnonzero(grown - kept >= 2 * params.min_area_px)
    if len(nested):  # the grown components' boxes (ndimage.find_objects' slices, for these)
        gv0, gu0 = np.full(n + 1, h), np.full(n + 1, w)
        gv1, gu1 = np.zeros(n + 1, dtype=np.intp), np.zeros(n + 1, dtype=np.intp)
        np.minimum.at(gv0, lab, vv)
        np.minimum.at(gu0, lab, uu)
        np.maximum.at(gv1, lab, vv + 1)
        np.maximum.at(gu1, lab, uu + 1)
    vv, uu, lab = vv[keep], uu[keep], lab[keep]
    # a fainter defect joined to a hot one (a hot module next to a hot spot): what is left of
    # the component beyond the hot blob's rim is searched again, with its own peak
    n_first = n  # labels above are nested blobs
    if len(nested):
        extra_v, extra_u, extra_l, extra_p, extra_e = [], [], [], [], []
        for k in nested:
            sl = (slice(int(gv0[k]), int(gv1[k])), slice(int(gu0[k]), int(gu1[k])))
            in_box = (
                slice(sl[0].start - v0, sl[0].stop - v0),
                slice(sl[1].start - u0, sl[1].stop - u0),
            )
            comp = labels[in_box] == k
            core = np.zeros_like(comp)
            sel = lab == k
            core[vv[sel] - sl[0].start, uu[sel] - sl[1].start] = True
            for blob in _split(comp, core, smooth[sl], seed_t, params):
                bv, bu = np.nonzero(blob)
                n += 1
                extra_v.append(bv + sl[0].start)
                extra_u.append(bu + sl[1].start)
                extra_l.append(np.full(len(bv), n))
                extra_p.append(float(smooth[sl][blob].max()))
                extra_e.append(edge[k])
        if extra_v:
            vv = np.concatenate([vv, *extra_v])
            uu = np.concatenate([uu, *extra_u])
            lab = np.concatenate([lab, *extra_l])
            peak = np.concatenate([peak, extra_p])
            seeded = np.concatenate([seeded, np.ones(len(extra_p), dtype=bool)])
            # a nested blob of a component at the border is rather a part of its core's defect
            # seen against a background the defect itself biased (few panel tiles there)
            edge = np.concatenate([edge, np.array(extra_e, dtype=bool)])
    u = uu + 0.5
    v = vv + 0.5
    cnt = np.bincount(lab, minlength=n + 1).astype(float)

    def s(x: np.ndarray) -> np.ndarray:
        return np.bincount(lab, weights=x, minlength=n + 1)

    su, sv = s(u), s(v)
    suu, svv, suv = s(u * u), s(v * v), s(u * v)
    sres = s(resid[vv, uu].astype(float))
    u0 = np.full(n + 1, w)
    v0 = np.full(n + 1, h)
    u1 = np.zeros(n + 1, dtype=int)
    v1 = np.zeros(n + 1, dtype=int)
    np.minimum.at(u0, lab, uu)
    np.minimum.at(v0, lab, vv)
    np.maximum.at(u1, lab, uu + 1)
    np.maximum.at(v1, lab, vv + 1)
    a = np.maximum(cnt, 1.0)
    cu, cv = su / a, sv / a
    # second moments about the centroid, plus 1/12 px² for the extent of a pixel
    muu = suu / a - cu * cu + 1 / 12
    mvv = svv / a - cv * cv + 1 / 12
    muv = suv / a - cu * cv
    tr, det = muu + mvv, muu * mvv - muv * muv
    disc = np.sqrt(np.maximum(tr * tr / 4 - det, 0.0))
    major = np.sqrt(12 * (tr / 2 + disc))
    minor = np.sqrt(12 * np.maximum(tr / 2 - disc, 1 / 12))
    theta = 0.5 * np.arctan2(2 * muv, muu - mvv)  # long axis from +u towards +v, radians
    # extents along the axes: the blob's oriented box, for box_fill
    ct, st = np.cos(theta)[lab], np.sin(theta)[lab]
    du, dv = u - cu[lab], v - cv[lab]
    p1, p2 = du * ct + dv * st, -du * st + dv * ct
    ext = []
    for proj in (p1, p2):
        lo = np.full(n + 1, np.inf)
        hi = np.full(n + 1, -np.inf)
        np.minimum.at(lo, lab, proj)
        np.maximum.at(hi, lab, proj)
        ext.append(hi - lo + 1.0)
    px_area = gsd_m * gsd_m if gsd_m else None
    local_max_px = params.local_max_m2 / px_area if px_area else params.local_max_px
    out = []
    free = None
    for k in np.flatnonzero(seeded):
        area = cnt[k]
        if area < params.min_area_px:
            continue
        if px_area is not None:
            if area * px_area < params.min_area_m2:
                continue
            if params.max_area_m2 is not None and area * px_area > params.max_area_m2:
                continue
        bbox = (int(u0[k]), int(v0[k]), int(u1[k]), int(v1[k]))
        border = bbox[0] == 0 or bbox[1] == 0 or bbox[2] == w or bbox[3] == h
        if (k > n_first and edge[k]) or (border and minor[k] < params.border_min_width_px):
            continue  # a nested blob at the border, or a sliver along the border
        local_dt = None
        if peak[k] < strong_t:  # faint: only a small blob warmer than its own surroundings,
            if area > local_max_px or edge[k]:  # whole in view (not a warm module's corner)
                continue
            if free is None:  # panel pixels not grown: the rings' (once, for all blobs)
                free = mask & ~grow
            local_dt = peak[k] - _ring_level(vv[lab == k], uu[lab == k], resid, free, params)
            if local_dt < local_t:
                continue
        angle = math.degrees(theta[k])
        if angle <= -90:
            angle += 180
        iv, iu = min(int(cv[k]), h - 1), min(int(cu[k]), w - 1)
        out.append(
            Detection(
                u=float(cu[k]),
                v=float(cv[k]),
                bbox=bbox,
                area_px=int(area),
                area_m2=float(area * px_area) if px_area is not None else None,
                peak_dt_k=float(peak[k]),
                mean_dt_k=float(sres[k] / area),
                background_k=float(bg[iv, iu]),
                major_px=float(major[k]),
                minor_px=float(minor[k]),
                elongation=float(major[k] / minor[k]),
                orientation_deg=float(angle),
                fill=float(min(area / (major[k] * minor[k]), 1.5)),
                box_fill=float(min(area / (ext[0][k] * ext[1][k]), 1.0)),
                touches_border=border,
                extra={"sigma_k": sigma, "noise_k": noise}
                | ({"local_dt_k": float(local_dt)} if local_dt is not None else {}),
            )
        )
    out.sort(key=lambda d: -d.peak_dt_k)
    return out
