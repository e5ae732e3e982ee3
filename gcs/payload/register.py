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
4. **Fine shift.** Per image, the correlation at ``fine_res`` within ``fine_m`` of its
   coarse shift, peak located to sub-cell by a parabola through the neighbours.

The result per capture is a :class:`Registration`: the shift (east, north) added to the GPS
position, the corrected lat/lon, the score before and after, and ``method``. Heading is taken
from the reported attitude (a gimbal's yaw is good to ~0.3 deg: < 3 cm across the footprint);
``heading_deg`` is reported as the correction applied (0). Images that cannot be registered
(no pose, not over the layout) keep their GPS position (``method: "gps"``).
"""

from __future__ import annotations

import contextlib
import functools
import itertools
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy import fft as sfft

from gcs.payload.detect import panel_mask
from gcs.payload.georef import GeorefError, rotation_matrix
from gcs.payload.images import ImageError, load_image
from gcs.payload.layout import PlantLayout
from gcs.planning.camera import Camera

__all__ = ["LayoutRaster", "RegisterParams", "Registration", "observe", "register_mission"]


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


class LayoutRaster:
    """The layout's +1/-1 raster at ``res`` metres on a global grid (cell (i, j) covers
    x in [j res, (j + 1) res)), rasterised lazily in square tiles and cached."""

    def __init__(self, layout: PlantLayout, res: float, tile: int = 256):
        self.layout, self.res, self.tile = layout, res, tile
        self._tiles: dict[tuple[int, int, int], np.ndarray] = {}  # (ti, tj, k)

    def _tile(self, ti: int, tj: int, k: int) -> np.ndarray:
        """Tile (ti, tj), its cells averaged over k x k blocks (k = 1: as rasterised)."""
        tile = self._tiles.get((ti, tj, k))
        if tile is None:
            if k == 1:
                t = self.tile
                tile = self.layout.raster(tj * t * self.res, ti * t * self.res, t, t, self.res)
            else:
                tile = _blocks(self._tile(ti, tj, 1), k)
            self._tiles[(ti, tj, k)] = tile
        return tile

    def window(self, i0: int, j0: int, ny: int, nx: int, k: int = 1) -> np.ndarray:
        """Cells [i0, i0 + ny) x [j0, j0 + nx) (row i: y, column j: x). With ``k`` > 1 the
        same window averaged over k x k blocks ((ny / k, nx / k); i0, j0, ny, nx multiples
        of k): the blocks are cached per tile, not recomputed per window."""
        if k > 1:
            if self.tile % k or i0 % k or j0 % k or ny % k or nx % k:
                raise ValueError(f"a {k}-blocked window needs cells aligned to {k}")
            return self._window(i0 // k, j0 // k, ny // k, nx // k, k, self.tile // k)
        return self._window(i0, j0, ny, nx, 1, self.tile)

    def _window(self, i0: int, j0: int, ny: int, nx: int, k: int, t: int) -> np.ndarray:
        out = np.empty((ny, nx), np.float32)
        for ti in range(i0 // t, (i0 + ny - 1) // t + 1):
            for tj in range(j0 // t, (j0 + nx - 1) // t + 1):
                tile = self._tile(ti, tj, k)
                a0, a1 = max(i0, ti * t), min(i0 + ny, (ti + 1) * t)
                b0, b1 = max(j0, tj * t), min(j0 + nx, (tj + 1) * t)
                out[a0 - i0 : a1 - i0, b0 - j0 : b1 - j0] = tile[
                    a0 - ti * t : a1 - ti * t, b0 - tj * t : b1 - tj * t
                ]
        return out


@dataclass
class _Obs:
    raster: np.ndarray  # (ny, nx) mean of +1/-1 samples, 0 where none
    i0: int  # grid cell of raster[0, 0] (fine grid)
    j0: int
    x: float  # reported camera position, local m
    y: float


def observe(
    image: np.ndarray, cam: Camera, q: Any, rel_alt: float, x: float, y: float,
    params: RegisterParams = RegisterParams(), mask: np.ndarray | None = None,
) -> _Obs:  # fmt: skip
    """The image's panel mask on the fine grid at the reported camera position (x, y)."""
    s = params.step_px
    m = panel_mask(image) if mask is None else mask
    rays = _Rays.of(cam, q, image.shape[:2], s)
    return _bin(rays, _samples(m, s), rel_alt, x, y, params)


def _samples(mask: np.ndarray, s: int) -> np.ndarray:
    """The panel mask's samples that :func:`observe` bins: rows and columns s // 2 :: s (a
    compact copy: a mission keeps them, ~36 KB per image at 640 x 512 and s = 3)."""
    return np.ascontiguousarray(mask[s // 2 :: s, s // 2 :: s])


def _bin(
    rays: _Rays, samples: np.ndarray, rel_alt: float, x: float, y: float, params: RegisterParams
) -> _Obs:
    """The samples put on the ground (``rays`` at ``rel_alt``) and binned (:func:`observe`)."""
    gx, gy = rays.ground(rel_alt)  # east, north; ours to change
    panel = samples.ravel()
    res, k = params.fine_res, round(params.coarse_res / params.fine_res)
    # cells relative to the camera's own cell (small float32 numbers, then one shift)
    cx, cy = math.floor(x / res), math.floor(y / res)
    fx, fy = np.float32(x / res - cx), np.float32(y / res - cy)
    inv = np.float32(1.0 / res)
    gx = gx.reshape(-1)
    gx *= inv
    gx += fx
    np.floor(gx, out=gx)
    gy = gy.reshape(-1)
    gy *= inv
    gy += fy
    np.floor(gy, out=gy)
    lo_x, hi_x, lo_y, hi_y = int(gx.min()), int(gx.max()), int(gy.min()), int(gy.max())
    j0, i0 = (cx + lo_x) // k * k, (cy + lo_y) // k * k  # coarse-aligned
    nx = -(-(cx + hi_x + 1 - j0) // k) * k
    ny = -(-(cy + hi_y + 1 - i0) // k) * k
    # code = 2 (cell index) + panel, in float32 (integers: exact in any order below 2^24, a
    # footprint of 200 m square; float64 beyond), so that one bincount counts the samples
    # and the panel samples
    if 2 * nx * ny >= 2**24:
        gx, gy = gx.astype(np.float64), gy.astype(np.float64)
    gy *= np.float32(2 * nx)
    gy += panel
    gx *= np.float32(2.0)
    gy += gx
    code = gy.astype(np.intp)
    code += 2 * nx * (cy - i0) + 2 * (cx - j0)
    both = np.bincount(code, minlength=2 * nx * ny).reshape(-1, 2)  # (ground, panel) samples
    # (panel - ground) / samples, 0 where none (0 / 1), in float32: no boolean indexing
    r = np.empty(nx * ny, np.float32)
    cnt = np.empty(nx * ny, np.float32)
    np.subtract(both[:, 1], both[:, 0], out=r, casting="unsafe")  # small integers: exact
    np.add(both[:, 1], both[:, 0], out=cnt, casting="unsafe")
    np.maximum(cnt, 1.0, out=cnt)
    r /= cnt
    return _Obs(r.reshape(ny, nx), i0, j0, float(x), float(y))


@dataclass
class _Rays:
    """The viewing rays of an image's sampled pixels (float32 direction cosines: north, east,
    down components of the outer sums) at pixel columns ``u`` x rows ``v``: flat ground, the
    ray convention of :mod:`gcs.payload.georef` evaluated as the renderer does, without
    per-pixel matrices. Kept per image: a re-observation at another height needs only
    :meth:`ground`."""

    r: np.ndarray  # (3, 3) float32 rotation
    a: np.ndarray  # (1, nu) float32: (u - cx) / f
    b: np.ndarray  # (nv, 1) float32: (v - cy) / f

    @classmethod
    def of(cls, cam: Camera, q: Any, shape: tuple[int, int], s: int) -> _Rays:
        """The rays of the pixels (rows, columns) s // 2 :: s of an image of ``shape``."""
        u = np.arange(s // 2, shape[1], s) + 0.5
        v = np.arange(s // 2, shape[0], s) + 0.5
        f = np.float32(cam.focal_px)
        rays = cls(rotation_matrix(q).astype(np.float32),
                   ((u - cam.width_px / 2) / f).astype(np.float32)[None, :],
                   ((v - cam.height_px / 2) / f).astype(np.float32)[:, None])  # fmt: skip
        r, a, b = rays.r, rays.a, rays.b
        # the lowest ray is at a corner (the down component is affine in a and b)
        low = min(float(r[2, 0] + r[2, 1] * a[0, i] + r[2, 2] * b[j, 0])
                  for i in (0, -1) for j in (0, -1))  # fmt: skip
        if low <= 1e-6:
            raise GeorefError("part of the image looks at or above the horizon: not registered")
        return rays

    def ground(self, rel_alt: float) -> tuple[np.ndarray, np.ndarray]:
        """(east, north) metres from the camera's nadir point of the sampled pixels at
        ``rel_alt`` m above flat ground (float32 (nv, nu), new arrays)."""
        if not rel_alt > 0:
            raise GeorefError(f"the camera is {rel_alt:g} m above home: not registered")
        r, a, b = self.r, self.a, self.b
        d_n = r[0, 0] + r[0, 1] * a + r[0, 2] * b
        d_e = r[1, 0] + r[1, 1] * a + r[1, 2] * b
        t = r[2, 0] + r[2, 1] * a + r[2, 2] * b  # down: then the range along the ray
        np.divide(np.float32(rel_alt), t, out=t)
        d_e *= t
        d_n *= t
        return d_e, d_n


def _correlate(big: np.ndarray, small: np.ndarray) -> np.ndarray:
    """Valid cross-correlation: out[a, b] = sum(big[a:a + h, b:b + w] * small)."""
    h, w = small.shape
    shape = (sfft.next_fast_len(big.shape[0], True), sfft.next_fast_len(big.shape[1], True))
    fb = sfft.rfft2(big, shape)
    fs = sfft.rfft2(small[::-1, ::-1], shape)
    full = sfft.irfft2(fb * fs, shape)
    return full[h - 1 : big.shape[0], w - 1 : big.shape[1]]


def _blocks(a: np.ndarray, k: int) -> np.ndarray:
    """Means of the k x k blocks of ``a`` (its shape multiples of k): the k^2 strided views
    summed (a reshape's ``mean`` over two axes costs ~10x as much at these sizes), in the
    order of that ``mean`` (along x within each block row, then the rows: the same float32
    values)."""
    out = None
    for i in range(k):
        row = a[i::k, ::k].copy()
        for j in range(1, k):
            row += a[i::k, j::k]
        out = row if out is None else out + row
    out /= np.float32(k * k)
    return out


def _coarse(obs: _Obs, lr: LayoutRaster, p: RegisterParams) -> np.ndarray:
    """Score surface (2R + 1, 2R + 1) over coarse shifts; [R, R] is no shift. Row: north."""
    k = round(p.coarse_res / p.fine_res)
    rc = round(p.search_m / p.coarse_res)
    ny, nx = obs.raster.shape
    lay = lr.window(obs.i0 - rc * k, obs.j0 - rc * k, ny + 2 * rc * k, nx + 2 * rc * k, k)
    o = _blocks(obs.raster, k)
    norm = float(np.abs(o).sum()) or 1.0
    return _correlate(lay, o) / norm


def _fine(obs: _Obs, lr: LayoutRaster, p: RegisterParams, ci: int, cj: int):
    """(dy, dx, score) of the best fine shift within fine_m of the coarse cell shift."""
    k = round(p.coarse_res / p.fine_res)
    f = round(p.fine_m / p.fine_res)
    ny, nx = obs.raster.shape
    lay = lr.window(obs.i0 + ci * k - f, obs.j0 + cj * k - f, ny + 2 * f, nx + 2 * f)
    norm = float(np.abs(obs.raster).sum()) or 1.0
    surf = _correlate(lay, obs.raster) / norm
    a, b = np.unravel_index(int(np.argmax(surf)), surf.shape)
    da, db = _subcell(surf, int(a), int(b))
    dy = (ci * k + a - f + da) * p.fine_res
    dx = (cj * k + b - f + db) * p.fine_res
    return np.array([dx, dy]), _information(surf, int(a), int(b), p), float(surf[a, b])


def _information(s: np.ndarray, a: int, b: int, p: RegisterParams) -> np.ndarray:
    """2x2 (x, y) information of the fine peak: minus the Hessian (per m^2) of the quadratic
    fitted (least squares) to the score within ``fit_cells`` of it, made positive
    semi-definite. A view without a row end has ~0 information along the rows."""
    k = p.fit_cells
    ny, nx = s.shape
    a, b = min(max(a, k), ny - 1 - k), min(max(b, k), nx - 1 - k)
    win = s[a - k : a + k + 1, b - k : b + k + 1].astype(float)
    c3, c4, c5 = _quadratic_fit(k, p.fine_res) @ win.ravel()
    # the eigen-decomposition of the 2x2 symmetric -Hessian, in closed form
    h00, h01, h11 = -c3, -c4, -c5
    mid, rad = 0.5 * (h00 + h11), math.hypot(0.5 * (h00 - h11), h01)
    w0, w1 = max(mid - rad, 0.0), max(mid + rad, 0.0)
    ang = 0.5 * math.atan2(2.0 * h01, h00 - h11)  # direction of the larger eigenvalue
    c, s_ = math.cos(ang), math.sin(ang)
    return np.array([[w1 * c * c + w0 * s_ * s_, (w1 - w0) * c * s_],
                     [(w1 - w0) * c * s_, w1 * s_ * s_ + w0 * c * c]])  # fmt: skip


@functools.lru_cache(maxsize=8)
def _quadratic_fit(k: int, res: float) -> np.ndarray:
    """(3, (2k + 1)^2): the least-squares coefficients of the quadratic terms (xx / 2, xy,
    yy / 2) of a (2k + 1)^2 window at ``res`` metres: the design's pseudo-inverse (constant)."""
    yy, xx = (np.mgrid[-k : k + 1, -k : k + 1] * res).reshape(2, -1)
    design = np.stack([np.ones_like(xx), xx, yy, 0.5 * xx * xx, xx * yy, 0.5 * yy * yy], 1)
    return np.linalg.pinv(design)[3:]


def _vertex(y0: float, y1: float, y2: float) -> float:
    """Offset (-0.5..0.5 cells) of the top of the parabola through three samples."""
    den = y0 - 2 * y1 + y2
    return 0.0 if den >= 0 else max(-0.5, min(0.5, 0.5 * (y0 - y2) / den))


def _subcell(s: np.ndarray, a: int, b: int) -> tuple[float, float]:
    ny, nx = s.shape
    da = _vertex(s[a - 1, b], s[a, b], s[a + 1, b]) if 0 < a < ny - 1 else 0.0
    db = _vertex(s[a, b - 1], s[a, b], s[a, b + 1]) if 0 < b < nx - 1 else 0.0
    return da, db


def _viterbi(surfaces: list[np.ndarray], steps: list[int], p: RegisterParams) -> list[tuple]:
    """Best smooth path of coarse cells through the images' surfaces (row, col per image)."""
    n = surfaces[0].shape[0]
    rc = n // 2
    yy, xx = np.mgrid[-rc : rc + 1, -rc : rc + 1] * p.coarse_res
    acc = p.weight * surfaces[0] - (xx**2 + yy**2) / (2 * p.prior_sigma_m**2)
    back = []
    for surf, d in zip(surfaces[1:], steps, strict=True):
        best, arg = _window_max(acc, d)
        back.append((arg, d))
        best += p.weight * surf
        acc = best
    i, j = np.unravel_index(int(np.argmax(acc)), acc.shape)
    path = [(int(i), int(j))]
    for arg, d in reversed(back):
        code = int(arg[i, j])
        i, j = i + code // (2 * d + 1) - d, j + code % (2 * d + 1) - d
        path.append((int(i), int(j)))
    return [(a - rc, b - rc) for a, b in reversed(path)]


def _window_max(acc: np.ndarray, d: int) -> tuple[np.ndarray, np.ndarray]:
    """Per cell, the maximum of ``acc`` within +-d cells (rows and columns; outside: -inf)
    and where: code (a + d) (2d + 1) + (b + d) of the offset (a rows, b columns), the first
    in (a, b) order among equal maxima. Separable: over the columns, then the rows
    (2 (2d + 1) passes instead of (2d + 1)^2)."""
    n0, n1 = acc.shape
    w = 2 * d + 1
    pad = np.pad(acc, d, constant_values=-np.inf)
    bx = pad[:, :n1].copy()  # along x, per padded row: best b and its index
    ax = np.zeros(bx.shape, np.int32)
    for b in range(1, w):
        cand = pad[:, b : b + n1]
        better = cand > bx
        np.copyto(bx, cand, where=better)
        ax[better] = b
    best = bx[:n0].copy()
    arg = ax[:n0].copy()
    for a in range(1, w):
        cand = bx[a : a + n0]
        better = cand > best
        np.copyto(best, cand, where=better)
        np.copyto(arg, ax[a : a + n0] + a * w, where=better)
    return best, arg


MASK_SUFFIX = ".panel.npy"


def save_mask(image_path: str | Path, mask: np.ndarray) -> None:
    """Keep an image's panel mask beside it (bit-packed, ~40 KB at 640 x 512) so that the
    registration at the mission's end need not decode the PNG again."""
    with contextlib.suppress(OSError):
        np.save(str(image_path) + MASK_SUFFIX, np.packbits(mask, axis=1))


_HEADER = re.compile(
    rb"\{'descr': '\|u1', 'fortran_order': False, 'shape': \((\d+), (\d+)\), \}\s*\n"
)


def _load_packed(path: Path) -> np.ndarray:
    """A mask :func:`save_mask` kept (a 2-D uint8 ``.npy``), read without ``np.load``'s
    general header parser (a third of a millisecond per image, more than the read); any
    other ``.npy`` through ``np.load``."""
    with open(path, "rb") as f:
        head = f.read(10)
        if head[:8] == b"\x93NUMPY\x01\x00":
            m = _HEADER.fullmatch(f.read(int.from_bytes(head[8:10], "little")))
            if m:
                ny, nx = int(m[1]), int(m[2])
                data = np.fromfile(f, np.uint8, ny * nx)
                if data.size == ny * nx:
                    return data.reshape(ny, nx)
    return np.load(path)


def _image_samples(
    r: Mapping[str, Any], images: Mapping[Any, np.ndarray] | None, s: int
) -> tuple[tuple[int, int], np.ndarray]:
    """(image shape (rows, columns), the panel mask's samples (:func:`_samples`)) of a
    capture row: from ``images``, else the mask :func:`save_mask` kept beside the file (only
    the sampled rows unpacked), else the image decoded again."""
    if images is not None:
        img = images[r["id"]]
        return img.shape[:2], _samples(panel_mask(img), s)
    side = Path(str(r["file_path"]) + MASK_SUFFIX)
    if side.is_file():
        with contextlib.suppress(OSError, ValueError):
            w = int(((r.get("analysis") or {}).get("size_px") or [0])[0])
            packed = _load_packed(side) if w else None
            if packed is not None and packed.ndim == 2 and packed.shape[1] == -(-w // 8):
                rows = np.unpackbits(packed[s // 2 :: s], axis=1, count=w).view(bool)
                return (packed.shape[0], w), np.ascontiguousarray(rows[:, s // 2 :: s])
    img = load_image(r["file_path"])[0]
    return img.shape[:2], _samples(panel_mask(img), s)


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
            shape, samples = _image_samples(r, images, params.step_px)
            x, y = local[n] if n in local else fr.to_local(float(r["lon"]), float(r["lat"]))
            rays = _Rays.of(cam, r["q"], shape, params.step_px)
            obs = _bin(rays, samples, float(r["relative_alt"]), float(x), float(y), params)
        except (GeorefError, ImageError, KeyError, TypeError, ValueError, OSError):
            if r.get("lat") is not None:
                out[r["id"]] = Registration(0.0, 0.0, 0.0, r["lat"], r["lon"], math.nan,
                                            math.nan, "gps")  # fmt: skip
            continue
        t = r.get("time_boot_ms")
        key = (r.get("time_boot_ms") is None, t or 0, r.get("image_index", 0))
        src = (rays, samples)
        per_vehicle.setdefault(r.get("system"), []).append(
            (key, r, obs, _coarse(obs, lr, params), src)
        )
    for items in per_vehicle.values():
        items.sort(key=lambda it: it[0])
        steps = []
        for a, b in itertools.pairwise(items):
            dt = abs(b[0][1] - a[0][1]) / 1000.0 if not (a[0][0] or b[0][0]) else 1.0
            d = math.ceil(params.drift_m_s * dt / params.coarse_res - 1e-9)
            steps.append(min(max(d, 1), 10))
        path = _viterbi([it[3] for it in items], steps, params)
        rc = items[0][3].shape[0] // 2
        times = np.array([it[0][1] / 1000.0 if not it[0][0] else k for k, it in
                          enumerate(items)])  # fmt: skip
        unit: dict[int, tuple] = {}  # item -> its fine shift at factor 1, as measured there
        scales = _altitude_scales(items, path, times, lr, params, unit)
        fine = []
        for k, (it, sc, (ci, cj)) in enumerate(zip(items, scales, path, strict=True)):
            if abs(sc - 1.0) >= 2e-3:
                fine.append(_fine(_reobserve(it, sc, params), lr, params, ci, cj))
            else:
                fine.append(unit[k] if k in unit else _fine(it[2], lr, params, ci, cj))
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


def _reobserve(item: tuple, scale: float, p: RegisterParams) -> _Obs:
    """The item's observation with its height above the ground times ``scale``."""
    _, r, obs, _, (rays, samples) = item
    return _bin(rays, samples, float(r["relative_alt"]) * scale, obs.x, obs.y, p)


def _altitude_scales(
    items, path, times, lr: LayoutRaster, p: RegisterParams, unit: dict | None = None
) -> np.ndarray:
    """Per image, the factor on its reported height above the ground that fits the layout
    best. The reported height carries the altitude error (GPS or baro: metres, i.e. several
    per cent at 20 m, which scales the footprint about the nadir point by as much). Measured on
    every ``scale_every``-th image (scores at 1 - d, 1, 1 + d, parabola), then smoothed in
    time (the error wanders over minutes), weighted by the curvature. ``unit``: filled with
    item index -> its :func:`_fine` result at factor 1 (the caller's, when it keeps 1)."""
    d = p.scale_step
    at, vals, weights = [], [], []
    for k in range(0, len(items), max(p.scale_every, 1)):
        ci, cj = path[k]
        # at factor 1 the observation is the item's own (items[k][2])
        at_one = _fine(items[k][2], lr, p, ci, cj)
        if unit is not None:
            unit[k] = at_one
        sc = [_fine(_reobserve(items[k], 1 - d, p), lr, p, ci, cj)[2], at_one[2],
              _fine(_reobserve(items[k], 1 + d, p), lr, p, ci, cj)[2]]  # fmt: skip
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
