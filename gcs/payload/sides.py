"""Is a warm blob warmer than the glass around it on every side? A defect's test, per view.

A defect heats its module locally (a cell, a string, soiling that holds the heat): the glass
around it is cooler on *every* side. A warm band along the edge of a cloud shadow is the
sunny side of a step in irradiance (5 K over a metre or two, moving with the wind): the
detector's smooth background, dragged down by the shade, leaves the sunny glass next to the
edge warm in the residual, but on its sunny side the glass is as warm as the band. A faint
"soiling" candidate there can be seen from two of three views taken a second apart (the edge
moved less than the merge distance), which the consistency screening
(:func:`gcs.payload.modules.screen`) let through.

:func:`side_contrast` measures, in one image, the least contrast of a detection to the panel
pixels of a ring around it, split into ``sectors`` angular sectors (kelvin: the blob's core
median minus the sector's median). :func:`side_shares` gives, per observation of the faint
findings (peak ΔT below ``ClassifyParams.soiling_max_dt_k``: a strong defect is beyond what a
5 K step leaves in the residual), that contrast over the observation's own peak ΔT: ~0.9 for
a defect on uniform glass, ~0.7 next to a module's edge, <= 0.3 and mostly negative for the
sunny side of a shadow edge (measured on the 12 stored condition-flights of the bench, see
:mod:`gcs.payload.modules`). Pixels, kelvin, metres.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import ndimage

from gcs.payload.detect_types import Detection

__all__ = ["SideParams", "side_contrast", "side_shares"]

_EIGHT = np.ones((3, 3), dtype=bool)
MASK_SUFFIX = ".panel.npy"  # the panel mask analyse_image keeps beside each image


@dataclass(frozen=True)
class SideParams:
    """The ring around a blob (metres beyond its equivalent ellipse: on its own module), its
    sectors, and the least panel pixels a sector needs to count."""

    ring_m: tuple[float, float] = (0.08, 0.3)
    sectors: int = 8
    min_pixels: int = 4


def side_contrast(
    image_k: np.ndarray,
    panel: np.ndarray | None,
    det: Detection,
    gsd_m: float | None = None,
    params: SideParams = SideParams(),
) -> float | None:
    """The least (over the ring's sectors) of the blob's core median minus the sector's median
    (K) in one image. The core: the panel pixels inside the ellipse of the detection's
    equivalent rectangle (semi-axes half its sides: inside the blob); the ring: panel pixels
    ``ring_m`` beyond it (pixels via ``gsd_m``; 3 to 10 without). None when the core or every
    sector has too few panel pixels (a blob on a gap, at the image's corner)."""
    h, w = image_k.shape
    if gsd_m and gsd_m > 0:
        r0 = max(2, round(params.ring_m[0] / gsd_m))
        r1 = max(r0 + 3, round(params.ring_m[1] / gsd_m))
    else:
        r0, r1 = 3, 10
    u0, v0, u1, v1 = (int(x) for x in det.bbox)
    cu0, cv0, cu1, cv1 = max(u0 - r1, 0), max(v0 - r1, 0), min(u1 + r1, w), min(v1 + r1, h)
    if cu1 <= cu0 or cv1 <= cv0:
        return None
    sub = image_k[cv0:cv1, cu0:cu1]
    on = np.ones(sub.shape, bool) if panel is None else panel[cv0:cv1, cu0:cu1]
    vv, uu = np.mgrid[cv0:cv1, cu0:cu1]
    du, dv = uu + 0.5 - det.u, vv + 0.5 - det.v
    th = math.radians(det.orientation_deg)
    a = du * math.cos(th) + dv * math.sin(th)
    b = -du * math.sin(th) + dv * math.cos(th)
    semi_a, semi_b = max(det.major_px / 2, 1.0), max(det.minor_px / 2, 1.0)
    blob = (a / semi_a) ** 2 + (b / semi_b) ** 2 <= 1.0
    core = blob & on
    if core.sum() < params.min_pixels:
        return None
    outer = ndimage.binary_dilation(blob, _EIGHT, iterations=r1)
    inner = ndimage.binary_dilation(blob, _EIGHT, iterations=r0)
    ring = outer & ~inner & on
    level = float(np.median(sub[core]))
    sector = (((np.arctan2(dv, du) + math.pi) / (2 * math.pi)) * params.sectors).astype(int)
    sector %= params.sectors
    out = []
    for s in range(params.sectors):
        sel = ring & (sector == s)
        if sel.sum() >= params.min_pixels:
            out.append(level - float(np.median(sub[sel])))
    return min(out) if out else None


def _load(path: str) -> tuple[np.ndarray, np.ndarray] | None:
    """(kelvin image, panel mask) of a capture's file: the mask kept beside it, else computed."""
    from gcs.payload.detect import panel_mask
    from gcs.payload.images import ImageError, load_image

    try:
        img, _ = load_image(path)
    except ImageError:
        return None
    mask = None
    with contextlib.suppress(OSError, ValueError):
        packed = np.load(path + MASK_SUFFIX)
        mask = np.unpackbits(packed, axis=1, count=img.shape[1]).view(bool)
        if mask.shape != img.shape:
            mask = None
    return img, panel_mask(img) if mask is None else mask


def side_shares(
    groups: Sequence[Sequence[Any]],
    rows: Mapping[Any, Mapping[str, Any]],
    params: SideParams = SideParams(),
) -> list[dict[Any, float]]:
    """Per group of observations (:class:`gcs.payload.findings.Observation`), capture id ->
    :func:`side_contrast` over the observation's peak ΔT, for the observations whose capture
    row (``rows`` by id) has a readable ``file_path``; each image is read once."""
    cache: dict[str, tuple[np.ndarray, np.ndarray] | None] = {}
    out: list[dict[Any, float]] = []
    for group in groups:
        shares: dict[Any, float] = {}
        for o in group:
            row = rows.get(o.capture) or {}
            path = row.get("file_path")
            if not path:
                continue
            if path not in cache:
                cache[path] = _load(str(path))
            got = cache[path]
            if got is None:
                continue
            gsd = (row.get("analysis") or {}).get("gsd_m")
            c = side_contrast(got[0], got[1], o.detection, gsd, params)
            if c is not None and o.detection.peak_dt_k > 0:
                shares[o.capture] = c / o.detection.peak_dt_k
        out.append(shares)
    return out
