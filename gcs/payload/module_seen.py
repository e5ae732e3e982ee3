"""Which module a finding is on, from the module each view saw it on.

A registered view is good to about 0.1 m (p95 0.15 m in the conditions bench), but a defect
can lie closer than that to the 2 cm gap between two modules of a table: placed by its merged
position alone, it is then named after the neighbour (one of 12 findings in one of the
bench's `both` flights on 2026-12-17). The camera sees the gaps: ground (and the
frames) through a 2 cm slot is a line of pixels cooler than the glass on both sides. So in
each view of a kept finding, :func:`module_component` takes the panel pixels around the blob
that are not on such a *valley* and keeps the connected part the blob is on. When that part is
one whole module (its area within ``area_lo``..``area_hi`` of the layout's module area, not cut
by the crop: a gap the camera did not resolve joins two modules, twice the area, and the view
abstains), its centroid, put on the ground at the view's registered pose, is well inside the
module it is (a module is 1.0 x 1.7 m: registration errors of tenths of a metre do not move a
centroid into the next one). The views vote (:func:`seen_modules`); without a vote the module
under the finding's position stays.

Over 28 stored condition-flights of the bench (7 flights of the 4 conditions, seeds 1
and 2, 336 matched findings), 6-8 of each flight's 12 findings got votes (208 in all), the
votes named the defect's module every time, and the one finding its position had named wrongly
(seed 2, ``both``: 0.084 m from the gap, placed 0.135 m off) was named right. Reading the
images of the kept findings again costs 0.5-0.7 ms (CPU) per image of the mission. Pixels, kelvin,
metres (the layout's local frame).
"""

from __future__ import annotations

import contextlib
import math
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import ndimage

from gcs.payload.detect_types import Detection
from gcs.payload.findings import _detections_of, locate
from gcs.payload.georef import GeorefError, pixel_to_ground
from gcs.payload.layout import PlantLayout
from gcs.planning.camera import Camera

__all__ = ["SeenParams", "module_component", "seen_modules"]


@dataclass(frozen=True)
class SeenParams:
    """How a view's module is found (metres, kelvin)."""

    crop_m: float = 2.2  # half-width of the crop around the blob: a module's long side + margin
    valley_k: float = 0.5  # a gap pixel: this much cooler than both neighbours 1 or 2 px away
    panel_share: float = 0.35  # glass: warmer than the blob's background minus this share of
    min_drop_k: float = 2.0  # ... the glass-to-ground contrast (the crop's 5th percentile), or this
    area_lo: float = 0.6  # the part is one module: its area this ...
    area_hi: float = 1.4  # ... to this times the layout's module area
    match_m: float = 0.6  # a view's detection of the finding: within this of its position


def _valleys(c: np.ndarray, k: float) -> np.ndarray:
    """Pixels cooler by more than ``k`` than both neighbours 1 or 2 pixels away, along the rows
    or the columns (a 2 cm gap covers part of one or two pixels)."""
    out = np.zeros(c.shape, bool)
    for d in (1, 2):
        if min(c.shape) <= 2 * d:
            continue
        mid = c[:, d:-d]
        out[:, d:-d] |= np.minimum(c[:, : -2 * d] - mid, c[:, 2 * d :] - mid) > k
        mid = c[d:-d]
        out[d:-d] |= np.minimum(c[: -2 * d] - mid, c[2 * d :] - mid) > k
    return out


def module_component(
    img: np.ndarray, det: Detection, gsd_m: float, module_m2: float,
    params: SeenParams = SeenParams(),
) -> tuple[float, float] | None:  # fmt: skip
    """(u, v) pixel centroid of the one whole module the detection ``det`` lies on in the
    kelvin image ``img`` (ground sample distance ``gsd_m``), else None (the module is cut by
    the crop or joined to another one, or the blob is on no glass)."""
    if not (gsd_m and gsd_m > 0 and module_m2 > 0):
        return None
    half = math.ceil(params.crop_m / gsd_m)
    u0, v0 = max(int(det.u) - half, 0), max(int(det.v) - half, 0)
    crop = np.asarray(img[v0 : int(det.v) + half + 1, u0 : int(det.u) + half + 1], np.float32)
    if crop.size == 0:
        return None
    low = float(np.percentile(crop, 5))
    level = det.background_k - max(params.min_drop_k, params.panel_share * (det.background_k - low))
    glass = (crop > level) & ~_valleys(crop, params.valley_k)
    lab, _n = ndimage.label(glass)
    x0, y0, x1, y1 = det.bbox
    under = lab[max(y0 - v0, 0) : max(y1 - v0, 0), max(x0 - u0, 0) : max(x1 - u0, 0)].ravel()
    under = under[under > 0]
    if not under.size:
        return None
    vs, us = np.nonzero(lab == np.bincount(under).argmax())
    area = vs.size * gsd_m * gsd_m
    if not params.area_lo * module_m2 < area < params.area_hi * module_m2:
        return None
    ny, nx = crop.shape
    if vs.min() == 0 or us.min() == 0 or vs.max() == ny - 1 or us.max() == nx - 1:
        return None  # cut by the crop (or by the image's edge): not the whole module
    return float(us.mean()) + u0 + 0.5, float(vs.mean()) + v0 + 0.5


def _load(path: str) -> np.ndarray | None:
    from gcs.payload.images import ImageError, load_image

    try:
        return load_image(path)[0]
    except (ImageError, OSError):
        return None


def seen_modules(
    findings: Sequence[dict[str, Any]],
    rows: Mapping[Any, Mapping[str, Any]],
    cameras: Mapping[Any, Camera],
    layout: PlantLayout,
    params: SeenParams = SeenParams(),
) -> tuple[list[dict[str, Any]], dict[str, int]]:
    """(the findings with ``detail.module`` / ``module_outline`` from the views' votes and
    ``detail.module_votes`` = [votes for it, votes], the counts ``{"module_voted",
    "module_renamed"}``).
    ``rows``: capture rows by id, at their registered poses (``lat``, ``lon``, ``q``,
    ``relative_alt``, ``file_path``, ``analysis``); ``findings``: the screening's kept ones
    (those without ``detail.module`` are left as they are). Each image is read once."""
    cache: dict[str, np.ndarray | None] = {}
    out, counts = [], {"module_voted": 0, "module_renamed": 0}
    for f in findings:
        detail = f.get("detail") or {}
        if "module" not in detail:
            out.append(f)
            continue
        x, y = layout.frame.to_local(float(f["lon"]), float(f["lat"]))
        votes: Counter[int] = Counter()
        for c in f.get("captures") or []:
            k = _vote(rows.get(c) or rows.get(str(c)) or {}, cameras, layout, (x, y), cache, params)
            if k is not None:
                votes[k] += 1
        if not votes:
            out.append(f)
            continue
        k, n = votes.most_common(1)[0]
        counts["module_voted"] += 1
        new = dict(detail, module_votes=[n, sum(votes.values())])
        if dict(layout.ids[k]) != dict(detail["module"]):
            counts["module_renamed"] += 1
            new.update(module=dict(layout.ids[k]), module_outline=layout.outline(k))
        out.append({**f, "detail": new})
    return out, counts


def _vote(
    row: Mapping[str, Any], cameras: Mapping[Any, Camera], layout: PlantLayout,
    at: tuple[float, float], cache: dict[str, np.ndarray | None], p: SeenParams,
) -> int | None:  # fmt: skip
    """The module (layout index) one view saw the finding at ``at`` on, else None."""
    cam, path = cameras.get(row.get("system")), row.get("file_path")
    gsd = (row.get("analysis") or {}).get("gsd_m")
    if cam is None or not path or not gsd or row.get("lat") is None:
        return None
    try:
        obs = locate(_detections_of(row), row, cam, frame=layout.frame)
    except (GeorefError, KeyError, TypeError, ValueError):
        return None
    near = [(math.dist(layout.frame.to_local(o.lon, o.lat), at), o) for o in obs]
    near = [t for t in near if t[0] <= p.match_m]
    if not near:
        return None
    det = min(near, key=lambda t: t[0])[1].detection
    if str(path) not in cache:
        cache[str(path)] = _load(str(path))
    img = cache[str(path)]
    if img is None:
        return None
    uv = module_component(img, det, float(gsd), layout.module_m2, p)
    if uv is None:
        return None
    with contextlib.suppress(GeorefError, ValueError):
        lat, lon = pixel_to_ground(cam, row["q"], float(row["lat"]), float(row["lon"]),
                                   float(row["relative_alt"]), np.array([uv[0]]),
                                   np.array([uv[1]]), frame=layout.frame)  # fmt: skip
        return layout.module_at(*layout.frame.to_local(float(lon[0]), float(lat[0])))
    return None
