"""Image registration, the scores: how well an observation agrees with the layout.

:class:`LayoutRaster` is the layout's +1 / -1 raster on a global grid (tiles rasterised once
and cached, also block-averaged to the coarse cell). :func:`coarse_scores` is an
observation's agreement with it for every coarse shift within ``search_m`` (one FFT
correlation), :func:`viterbi` the smooth path of coarse shifts along a vehicle's flight,
:func:`fine_shift` the sub-cell peak of the fine scores within ``fine_m`` of a coarse shift
and its :func:`information` (the score's curvature). The steps are described in
:mod:`gcs.payload.register`.
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING

import numpy as np
from scipy import fft as sfft

from gcs.payload.layout import PlantLayout
from gcs.payload.register_obs import Obs

if TYPE_CHECKING:
    from gcs.payload.register import RegisterParams

__all__ = ["LayoutRaster", "blocks", "coarse_scores", "correlate", "fine_shift", "information",
           "viterbi", "window_max"]  # fmt: skip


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
                tile = blocks(self._tile(ti, tj, 1), k)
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


def correlate(big: np.ndarray, small: np.ndarray) -> np.ndarray:
    """Valid cross-correlation: out[a, b] = sum(big[a:a + h, b:b + w] * small)."""
    h, w = small.shape
    shape = (sfft.next_fast_len(big.shape[0], True), sfft.next_fast_len(big.shape[1], True))
    fb = sfft.rfft2(big, shape)
    fs = sfft.rfft2(small[::-1, ::-1], shape)
    full = sfft.irfft2(fb * fs, shape)
    return full[h - 1 : big.shape[0], w - 1 : big.shape[1]]


def blocks(a: np.ndarray, k: int) -> np.ndarray:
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


def coarse_scores(obs: Obs, lr: LayoutRaster, p: RegisterParams) -> np.ndarray:
    """Score surface (2R + 1, 2R + 1) over coarse shifts; [R, R] is no shift. Row: north."""
    k = round(p.coarse_res / p.fine_res)
    rc = round(p.search_m / p.coarse_res)
    ny, nx = obs.raster.shape
    lay = lr.window(obs.i0 - rc * k, obs.j0 - rc * k, ny + 2 * rc * k, nx + 2 * rc * k, k)
    o = blocks(obs.raster, k)
    norm = float(np.abs(o).sum()) or 1.0
    return correlate(lay, o) / norm


def fine_shift(obs: Obs, lr: LayoutRaster, p: RegisterParams, ci: int, cj: int):
    """(dy, dx, score) of the best fine shift within fine_m of the coarse cell shift."""
    k = round(p.coarse_res / p.fine_res)
    f = round(p.fine_m / p.fine_res)
    ny, nx = obs.raster.shape
    lay = lr.window(obs.i0 + ci * k - f, obs.j0 + cj * k - f, ny + 2 * f, nx + 2 * f)
    norm = float(np.abs(obs.raster).sum()) or 1.0
    surf = correlate(lay, obs.raster) / norm
    a, b = np.unravel_index(int(np.argmax(surf)), surf.shape)
    da, db = subcell(surf, int(a), int(b))
    dy = (ci * k + a - f + da) * p.fine_res
    dx = (cj * k + b - f + db) * p.fine_res
    return np.array([dx, dy]), information(surf, int(a), int(b), p), float(surf[a, b])


def information(s: np.ndarray, a: int, b: int, p: RegisterParams) -> np.ndarray:
    """2x2 (x, y) information of the fine peak: minus the Hessian (per m^2) of the quadratic
    fitted (least squares) to the score within ``fit_cells`` of it, made positive
    semi-definite. A view without a row end has ~0 information along the rows."""
    k = p.fit_cells
    ny, nx = s.shape
    a, b = min(max(a, k), ny - 1 - k), min(max(b, k), nx - 1 - k)
    win = s[a - k : a + k + 1, b - k : b + k + 1].astype(float)
    c3, c4, c5 = quadratic_fit(k, p.fine_res) @ win.ravel()
    # the eigen-decomposition of the 2x2 symmetric -Hessian, in closed form
    h00, h01, h11 = -c3, -c4, -c5
    mid, rad = 0.5 * (h00 + h11), math.hypot(0.5 * (h00 - h11), h01)
    w0, w1 = max(mid - rad, 0.0), max(mid + rad, 0.0)
    ang = 0.5 * math.atan2(2.0 * h01, h00 - h11)  # direction of the larger eigenvalue
    c, s_ = math.cos(ang), math.sin(ang)
    return np.array([[w1 * c * c + w0 * s_ * s_, (w1 - w0) * c * s_],
                     [(w1 - w0) * c * s_, w1 * s_ * s_ + w0 * c * c]])  # fmt: skip


@functools.lru_cache(maxsize=8)
def quadratic_fit(k: int, res: float) -> np.ndarray:
    """(3, (2k + 1)^2): the least-squares coefficients of the quadratic terms (xx / 2, xy,
    yy / 2) of a (2k + 1)^2 window at ``res`` metres: the design's pseudo-inverse (constant)."""
    yy, xx = (np.mgrid[-k : k + 1, -k : k + 1] * res).reshape(2, -1)
    design = np.stack([np.ones_like(xx), xx, yy, 0.5 * xx * xx, xx * yy, 0.5 * yy * yy], 1)
    return np.linalg.pinv(design)[3:]


def vertex(y0: float, y1: float, y2: float) -> float:
    """Offset (-0.5..0.5 cells) of the top of the parabola through three samples."""
    den = y0 - 2 * y1 + y2
    return 0.0 if den >= 0 else max(-0.5, min(0.5, 0.5 * (y0 - y2) / den))


def subcell(s: np.ndarray, a: int, b: int) -> tuple[float, float]:
    """Sub-cell offsets (rows, columns; within +-0.5 cell) of the peak [a, b] of the score
    surface ``s``: a parabola through its neighbours along each axis (0 at an edge)."""
    ny, nx = s.shape
    da = vertex(s[a - 1, b], s[a, b], s[a + 1, b]) if 0 < a < ny - 1 else 0.0
    db = vertex(s[a, b - 1], s[a, b], s[a, b + 1]) if 0 < b < nx - 1 else 0.0
    return da, db


def viterbi(surfaces: list[np.ndarray], steps: list[int], p: RegisterParams) -> list[tuple]:
    """Best smooth path of coarse cells through the images' surfaces (row, col per image)."""
    n = surfaces[0].shape[0]
    rc = n // 2
    yy, xx = np.mgrid[-rc : rc + 1, -rc : rc + 1] * p.coarse_res
    acc = p.weight * surfaces[0] - (xx**2 + yy**2) / (2 * p.prior_sigma_m**2)
    back = []
    for surf, d in zip(surfaces[1:], steps, strict=True):
        best, arg = window_max(acc, d)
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


def window_max(acc: np.ndarray, d: int) -> tuple[np.ndarray, np.ndarray]:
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
