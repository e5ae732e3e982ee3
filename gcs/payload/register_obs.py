"""Image registration, the observations: what an image saw of the panels, on the ground.

An image's panel mask (:func:`gcs.payload.detect.panel_mask`) is sampled every ``step_px``-th
pixel (rows and columns ``step_px // 2 ::``), each sample's viewing ray (:class:`Rays`) is
intersected with flat ground at the reported height, and the samples are binned into the
``fine_res`` raster of :func:`gcs.payload.register.register_mission`: per cell the mean of +1
(panel) and -1 (ground) samples, 0 where none fell (:func:`bin_samples`). A mission keeps
each image's rays and samples (~37 KB at 640 x 512) so that re-observing it at another height
(the altitude scale) only intersects the rays with the ground again and bins.

The analysis of each image keeps its panel mask beside it, bit-packed (:func:`save_mask`);
the registration at the mission's end reads only the sampled rows of it back
(:func:`image_samples`) instead of decoding the PNG again.
"""

from __future__ import annotations

import contextlib
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from gcs.payload.detect import panel_mask
from gcs.payload.georef import GeorefError, rotation_matrix
from gcs.payload.images import load_image
from gcs.planning.camera import Camera

if TYPE_CHECKING:
    from gcs.payload.register import RegisterParams

__all__ = ["MASK_SUFFIX", "Obs", "Rays", "bin_samples", "image_samples", "mask_samples",
           "save_mask"]  # fmt: skip


@dataclass
class Obs:
    """One image's observation: its panel mask binned on the fine grid at the reported pose."""

    raster: np.ndarray  # (ny, nx) mean of +1/-1 samples, 0 where none
    i0: int  # grid cell of raster[0, 0] (fine grid)
    j0: int
    x: float  # reported camera position, local m
    y: float


def mask_samples(mask: np.ndarray, s: int) -> np.ndarray:
    """The panel mask's samples that :func:`observe` bins: rows and columns s // 2 :: s (a
    compact copy: a mission keeps them, ~36 KB per image at 640 x 512 and s = 3)."""
    return np.ascontiguousarray(mask[s // 2 :: s, s // 2 :: s])


def bin_samples(
    rays: Rays, samples: np.ndarray, rel_alt: float, x: float, y: float, params: RegisterParams
) -> Obs:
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
    return Obs(r.reshape(ny, nx), i0, j0, float(x), float(y))


@dataclass
class Rays:
    """The viewing rays of an image's sampled pixels (float32 direction cosines: north, east,
    down components of the outer sums) at pixel columns ``u`` x rows ``v``: flat ground, the
    ray convention of :mod:`gcs.payload.georef` evaluated as the renderer does, without
    per-pixel matrices. Kept per image: a re-observation at another height needs only
    :meth:`ground`."""

    r: np.ndarray  # (3, 3) float32 rotation
    a: np.ndarray  # (1, nu) float32: (u - cx) / f
    b: np.ndarray  # (nv, 1) float32: (v - cy) / f

    @classmethod
    def of(cls, cam: Camera, q: Any, shape: tuple[int, int], s: int) -> Rays:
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


MASK_SUFFIX = ".panel.npy"


def save_mask(image_path: str | Path, mask: np.ndarray) -> None:
    """Keep an image's panel mask beside it (bit-packed, ~40 KB at 640 x 512) so that the
    registration at the mission's end need not decode the PNG again."""
    with contextlib.suppress(OSError):
        np.save(str(image_path) + MASK_SUFFIX, np.packbits(mask, axis=1))


_HEADER = re.compile(
    rb"\{'descr': '\|u1', 'fortran_order': False, 'shape': \((\d+), (\d+)\), \}\s*\n"
)


def load_packed(path: Path) -> np.ndarray:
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


def image_samples(
    r: Mapping[str, Any], images: Mapping[Any, np.ndarray] | None, s: int
) -> tuple[tuple[int, int], np.ndarray]:
    """(image shape (rows, columns), the panel mask's samples (:func:`mask_samples`)) of a
    capture row: from ``images``, else the mask :func:`save_mask` kept beside the file (only
    the sampled rows unpacked), else the image decoded again."""
    if images is not None:
        img = images[r["id"]]
        return img.shape[:2], mask_samples(panel_mask(img), s)
    side = Path(str(r["file_path"]) + MASK_SUFFIX)
    if side.is_file():
        with contextlib.suppress(OSError, ValueError):
            w = int(((r.get("analysis") or {}).get("size_px") or [0])[0])
            packed = load_packed(side) if w else None
            if packed is not None and packed.ndim == 2 and packed.shape[1] == -(-w // 8):
                rows = np.unpackbits(packed[s // 2 :: s], axis=1, count=w).view(bool)
                return (packed.shape[0], w), np.ascontiguousarray(rows[:, s // 2 :: s])
    img = load_image(r["file_path"])[0]
    return img.shape[:2], mask_samples(panel_mask(img), s)
