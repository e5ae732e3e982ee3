"""Image registration: where each image really was, from what it saw of the module grid.

GPS without RTK is off by 1-3 m, more than a module; the camera sees the rows and row ends
of the plant, whose as-built layout (:class:`gcs.payload.layout.PlantLayout`) is known.
Per image, with its reported pose (local ENU metres of the layout's frame, x east, y north):

1. **Observation.** The panel mask (:func:`gcs.payload.detect.panel_mask`: warm Otsu class)
   of every ``step_px``-th pixel, put on the ground at the reported pose, binned into a
   ``fine_res`` raster: +1 panel, -1 ground, 0 not seen.
2. **Coarse score.** Its correlation (FFT) with the layout's raster (+1 module, -1 not),
   both block-averaged to ``coarse_res``, for every horizontal shift within ``search_m``:
   the share of the view that agrees with the layout when the image is moved by that shift.
3. **Along the flight** (per vehicle, by capture time): the GPS bias wanders over minutes,
   so consecutive images share it up to ``drift_m_s`` per second. A Viterbi pass over the
   images' score surfaces (emission ``weight x score``, transitions within the drift) picks
   one smooth shift sequence: the images that see a row end or a region edge fix the
   ambiguity of the periodic grid for those that only see rows.
4. **Altitude.** On every ``scale_every``-th image the best fine score at the reported
   height times 1 - ``scale_step``, 1 and 1 + ``scale_step`` (a parabola), smoothed in time
   (:func:`_altitude_scales`): the factor each image is observed again at.
5. **Fine shift.** Per image, the correlation at ``fine_res`` within ``fine_m`` of its
   coarse shift, peak located to sub-cell by a parabola through the neighbours, and fused
   with the neighbours' in time by their information (:func:`_fuse`).

The observations are :mod:`gcs.payload.register_obs`, the scores
:mod:`gcs.payload.register_scores`. Cost (2026-12, 640 x 512 at 30-40 m, ~2.5 observations
and ~3 FFT correlations per image): ~4 ms per image, about half the FFTs (float32, scipy's
pocketfft: at these sizes near the machine's limit), a quarter the binning of ~36 k samples
into ~28 k cells; the rest the windows, the Viterbi and the fusion. The shortcuts taken keep
every float32 operation of the straightforward version (same shifts to the bit): the mask
samples and rays kept per image, block means by strided sums, a separable Viterbi maximum.
A hill climb over the fine scores instead of the FFT was tried: on ridges (views without a
row end) it stopped on other maxima than the FFT's (up to 8 cm apart after the fusion).

The result per capture is a :class:`Registration`: the shift (east, north) added to the GPS
position, the corrected lat/lon, the score before and after, and ``method``. Heading is taken
from the reported attitude (a gimbal's yaw is good to ~0.3 deg: < 3 cm across the footprint);
``heading_deg`` is reported as the correction applied (0). Images that cannot be registered
(no pose, not over the layout) keep their GPS position (``method: "gps"``).
"""

from __future__ import annotations

import contextlib
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from gcs.payload.detect import panel_mask
from gcs.payload.georef import GeorefError
from gcs.payload.images import ImageError
from gcs.payload.layout import PlantLayout
from gcs.payload.register_obs import (
    MASK_SUFFIX,
    Obs,
    Rays,
    bin_samples,
    image_samples,
    mask_samples,
    save_mask,
)
from gcs.payload.register_scores import LayoutRaster, coarse_scores, fine_shift, viterbi
from gcs.planning.camera import Camera

__all__ = ["MASK_SUFFIX", "LayoutRaster", "RegisterParams", "Registration", "observe",
           "register_mission", "save_mask"]  # fmt: skip


@dataclass(frozen=True)
class RegisterParams:
    """Registration settings (metres, seconds)."""

    search_m: float = 8.0  # half-width of the coarse search (GPS bias up to ~4 sigma of 2 m)
    coarse_res: float = 0.2
    # 0.1 m cells, every 3rd pixel (~0.08-0.11 m at 30-40 m): the images of a 30-40 m flight
    # cover 4x more 0.05 m cells than at 20 m, and the FFTs grew with them (20 ms per image on
    # the full West Kingsmill flight); at 0.1 m the correction of a true-GPS flight is
    # 0.006 m median (0.003 at 0.05 m), the findings' error 0.011 m (0.009)
    # ... and 0.05 m cells from every 2nd pixel (fit_cells 4) where the images' median ground
    # sample distance is at most fine_gsd_m (below ~25 m with the Boson 640): with 0.1 m cells
    # bench_findings' 20 m flight had a registration error max of 0.054 m (0.047 at 0.05 m),
    # and there the footprints are small enough for the finer FFTs (auto_cell False: as set)
    fine_res: float = 0.1
    fine_m: float = 0.6  # half-width of the fine search around the coarse shift
    step_px: int = 3  # pixel sampling of the observation
    auto_cell: bool = True
    fine_gsd_m: float = 0.022
    weight: float = 25.0  # Viterbi emission = weight x score
    drift_m_s: float = 0.05  # how fast the GPS bias may wander (m/s), at least one cell a step
    prior_sigma_m: float = 3.0  # the first image's shift: zero-mean with this sigma
    fit_cells: int = 2  # the information's quadratic is fitted within this many fine cells
    scale_step: float = 0.03  # altitude: relative step of the scores (and +-3 steps at most)
    scale_every: int = 3  # ... measured on every n-th image of a vehicle
    scale_s: float = 30.0  # ... smoothed over this many seconds
    rate_prior: float = 10.0  # weight of "the bias does not drift" (per (m/s)^2)
    min_information: float = 0.5  # score curvature (1/m^2) below which a view fixes nothing
    neighbour_weight: float = 0.3  # ... at this weight relative to its own
    neighbour_s: float = 8.0  # ... decaying over this many seconds between the captures

    def for_gsd(self, gsd_m: float | None) -> RegisterParams:
        """These settings for images of ground sample distance ``gsd_m`` (m/px, the median of
        a mission's): the 0.05 m cells at or below ``fine_gsd_m``, else as they are."""
        if not self.auto_cell or gsd_m is None or not gsd_m <= self.fine_gsd_m:
            return self
        return replace(self, fine_res=0.05, step_px=2, fit_cells=4)


def median_gsd(rows: Sequence[Mapping[str, Any]], cameras: Mapping[Any, Camera]) -> float | None:
    """The median ground sample distance (m/px) of analysed capture rows: each analysis's
    ``gsd_m``, else the camera's at the row's height; None without any."""
    out = []
    for r in rows:
        g = (r.get("analysis") or {}).get("gsd_m")
        cam = cameras.get(r.get("system"))
        if g is None and cam is not None:  # nadir, at the reported height
            with contextlib.suppress(KeyError, TypeError, ValueError):
                g = float(r["relative_alt"]) / cam.focal_px
        if isinstance(g, int | float) and math.isfinite(g) and g > 0:
            out.append(float(g))
    return float(np.median(out)) if out else None


@dataclass
class Registration:
    """The correction of one image: the camera was at GPS + (dx_m east, dy_m north)."""

    dx_m: float
    dy_m: float
    heading_deg: float
    lat: float  # corrected position, degrees
    lon: float
    score_gps: float  # agreement with the layout at the GPS position (-1..1)
    score: float  # ... and at the corrected position
    method: str  # "layout" (its own view fixed it) | "neighbours" | "gps" (not registered)
    dz_m: float = 0.0  # height above the ground: the reported one was off by -dz_m

    def to_dict(self) -> dict[str, Any]:
        """The correction applied to the image as stored in its analysis (JSON)."""
        return {k: (round(v, 4) if isinstance(v, float) and k not in ("lat", "lon") else v)
                for k, v in asdict(self).items()}  # fmt: skip


def observe(
    image: np.ndarray, cam: Camera, q: Any, rel_alt: float, x: float, y: float,
    params: RegisterParams = RegisterParams(), mask: np.ndarray | None = None,
) -> Obs:  # fmt: skip
    """The image's panel mask on the fine grid at the reported camera position (x, y)."""
    s = params.step_px
    m = panel_mask(image) if mask is None else mask
    rays = Rays.of(cam, q, image.shape[:2], s)
    return bin_samples(rays, mask_samples(m, s), rel_alt, x, y, params)


def register_mission(
    rows: Sequence[Mapping[str, Any]],
    cameras: Mapping[Any, Camera],
    layout: PlantLayout,
    params: RegisterParams = RegisterParams(),
    images: Mapping[Any, np.ndarray] | None = None,
) -> dict[Any, Registration]:
    """Capture id -> :class:`Registration` for analysed capture rows (``id``, ``system``,
    ``lat``, ``lon``, ``relative_alt``, ``q``, ``file_path``, ``time_boot_ms``). ``images``:
    kelvin arrays by capture id, else each row's file is read. The fine cell follows the
    images' ground sample distance (:meth:`RegisterParams.for_gsd`)."""
    params = params.for_gsd(median_gsd(rows, cameras))
    lr = LayoutRaster(layout, params.fine_res)
    fr = layout.frame
    per_vehicle: dict[Any, list[tuple]] = {}
    out: dict[Any, Registration] = {}
    local = _local_positions(rows, fr)
    for n, r in enumerate(rows):
        cam = cameras.get(r.get("system"))
        try:
            shape, samples = image_samples(r, images, params.step_px)
            x, y = local[n] if n in local else fr.to_local(float(r["lon"]), float(r["lat"]))
            rays = Rays.of(cam, r["q"], shape, params.step_px)
            obs = bin_samples(rays, samples, float(r["relative_alt"]), float(x), float(y), params)
        except (GeorefError, ImageError, KeyError, TypeError, ValueError, OSError):
            if r.get("lat") is not None:
                out[r["id"]] = Registration(0.0, 0.0, 0.0, r["lat"], r["lon"], math.nan,
                                            math.nan, "gps")  # fmt: skip
            continue
        t = r.get("time_boot_ms")
        key = (r.get("time_boot_ms") is None, t or 0, r.get("image_index", 0))
        src = (rays, samples)
        per_vehicle.setdefault(r.get("system"), []).append(
            (key, r, obs, coarse_scores(obs, lr, params), src)
        )
    for items in per_vehicle.values():
        items.sort(key=lambda it: it[0])
        steps = []
        for a, b in itertools.pairwise(items):
            dt = abs(b[0][1] - a[0][1]) / 1000.0 if not (a[0][0] or b[0][0]) else 1.0
            d = math.ceil(params.drift_m_s * dt / params.coarse_res - 1e-9)
            steps.append(min(max(d, 1), 10))
        path = viterbi([it[3] for it in items], steps, params)
        rc = items[0][3].shape[0] // 2
        times = np.array([it[0][1] / 1000.0 if not it[0][0] else k for k, it in
                          enumerate(items)])  # fmt: skip
        unit: dict[int, tuple] = {}  # item -> its fine shift at factor 1, as measured there
        scales = _altitude_scales(items, path, times, lr, params, unit)
        fine = []
        for k, (it, sc, (ci, cj)) in enumerate(zip(items, scales, path, strict=True)):
            if abs(sc - 1.0) >= 2e-3:
                fine.append(fine_shift(_reobserve(it, sc, params), lr, params, ci, cj))
            else:
                fine.append(unit[k] if k in unit else fine_shift(it[2], lr, params, ci, cj))
        shifts, how = _fuse([f[0] for f in fine], [f[1] for f in fine], times, params)
        at = np.array([(it[2].x + dx, it[2].y + dy) for it, (dx, dy) in
                       zip(items, shifts, strict=True)])  # fmt: skip
        lons, lats = fr.to_wgs84(at[:, 0], at[:, 1])
        for it, (dx, dy), f, m, sc, lon, lat in zip(items, shifts, fine, how, scales, lons, lats,
                                                    strict=True):  # fmt: skip
            r, surf = it[1], it[3]
            out[r["id"]] = Registration(float(dx), float(dy), 0.0, float(lat), float(lon),
                                        float(surf[rc, rc]), f[2], m,
                                        float(r["relative_alt"]) * (sc - 1.0))  # fmt: skip
    return out


def _local_positions(rows: Sequence[Mapping[str, Any]], fr: Any) -> dict[int, tuple]:
    """Row index -> its reported (x, y) local metres, for the rows with finite lon/lat, in
    one projection call (one per row cost ~0.07 ms); {} when that call fails (the caller
    then projects row by row, which reports the bad row)."""
    at, lons, lats = [], [], []
    for n, r in enumerate(rows):
        with contextlib.suppress(KeyError, TypeError, ValueError):
            lon, lat = float(r["lon"]), float(r["lat"])
            if math.isfinite(lon) and math.isfinite(lat):
                at.append(n)
                lons.append(lon)
                lats.append(lat)
    if not at:
        return {}
    try:
        xs, ys = fr.to_local(np.array(lons), np.array(lats))
    except ValueError:  # PlanningError: out of range
        return {}
    return {n: (float(x), float(y)) for n, x, y in zip(at, xs, ys, strict=True)}


def _reobserve(item: tuple, scale: float, p: RegisterParams) -> Obs:
    """The item's observation with its height above the ground times ``scale``."""
    _, r, obs, _, (rays, samples) = item
    return bin_samples(rays, samples, float(r["relative_alt"]) * scale, obs.x, obs.y, p)


def _altitude_scales(
    items, path, times, lr: LayoutRaster, p: RegisterParams, unit: dict | None = None
) -> np.ndarray:
    """Per image, the factor on its reported height above the ground that fits the layout
    best. The reported height carries the altitude error (GPS or baro: metres, i.e. several
    per cent at 20 m, which scales the footprint about the nadir point by as much). Measured on
    every ``scale_every``-th image (scores at 1 - d, 1, 1 + d, parabola), then smoothed in
    time (the error wanders over minutes), weighted by the curvature. ``unit``: filled with
    item index -> its :func:`fine_shift` result at factor 1 (the caller's, when it keeps 1)."""
    d = p.scale_step
    at, vals, weights = [], [], []
    for k in range(0, len(items), max(p.scale_every, 1)):
        ci, cj = path[k]
        # at factor 1 the observation is the item's own (items[k][2])
        at_one = fine_shift(items[k][2], lr, p, ci, cj)
        if unit is not None:
            unit[k] = at_one
        sc = [fine_shift(_reobserve(items[k], 1 - d, p), lr, p, ci, cj)[2], at_one[2],
              fine_shift(_reobserve(items[k], 1 + d, p), lr, p, ci, cj)[2]]  # fmt: skip
        den = sc[0] - 2 * sc[1] + sc[2]
        if den >= 0:
            continue
        off = max(-2.0, min(2.0, 0.5 * (sc[0] - sc[2]) / den))  # up to two steps out
        at.append(times[k])
        vals.append(1.0 + off * d)
        weights.append(-den)
    if not at:
        return np.ones(len(items))
    at, vals, weights = np.asarray(at), np.asarray(vals), np.asarray(weights)
    out = np.empty(len(items))
    for i, t in enumerate(times):
        w = weights * np.exp(-np.abs(at - t) / p.scale_s)
        out[i] = float(np.dot(w, vals) / w.sum()) if w.sum() > 1e-12 else 1.0
    return np.clip(out, 1 - 3 * d, 1 + 3 * d)


def _fuse(shifts: list, info: list, times: np.ndarray, p: RegisterParams) -> tuple[list, list]:
    """Each image's fine shift fused with the others' of its vehicle (information-weighted,
    weights decaying with the time between the captures: the bias is shared, the white noise
    is not), so an image that sees only rows takes its along-row shift from those that see a
    row end, and one that sees no module at all the shift of the images around it in time.
    Returns the shifts and, per image, whether its own view fixed it ("layout") or the
    neighbours did ("neighbours")."""
    s = np.asarray(shifts)
    h = np.asarray(info)
    hs = np.einsum("kij,kj->ki", h, s)
    out, how = [], []
    for i in range(len(s)):
        # a local linear model of the bias in time, s(t) = s0 + rate (t - t_i): the weighted
        # least squares of the views' shifts in their information metrics
        dt = times - times[i]
        c = p.neighbour_weight * np.exp(-np.abs(dt) / p.neighbour_s)
        c[i] = 1.0
        a = np.zeros((4, 4))
        a[:2, :2] = np.einsum("k,kij->ij", c, h)
        a[:2, 2:] = a[2:, :2] = np.einsum("k,kij->ij", c * dt, h)
        a[2:, 2:] = np.einsum("k,kij->ij", c * dt * dt, h)
        a += np.diag([1e-3, 1e-3, p.rate_prior, p.rate_prior])
        b = np.concatenate([np.einsum("k,ki->i", c, hs), np.einsum("k,ki->i", c * dt, hs)])
        b[:2] += 1e-3 * s[i]
        out.append(np.linalg.solve(a, b)[:2])
        how.append("layout" if np.trace(h[i]) >= p.min_information else "neighbours")
    return out, how
