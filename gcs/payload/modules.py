"""Findings on modules: which module each finding is on, and clutter rejected by consistency.

After registration (:mod:`gcs.payload.register`) the findings are placed by what the camera
saw. :func:`screen` then takes each merged finding (:func:`gcs.payload.findings.build_findings`)
through two tests, against a :class:`~gcs.payload.layout.PlantLayout` (given as built, or
inferred from the images by :mod:`gcs.payload.infer`):

1. **On a module.** The module holding the finding (or the nearest within
   ``module_tolerance_m``: a blob's centroid on the 2 cm gap between two modules). None: the
   finding is on the ground (a warm patch of gravel, a cable trench, an inverter pad) and is
   rejected as ``off_module``.
2. **Consistent across views.** A defect stays on its module from every viewpoint; a sun
   glint moves with the camera, a cloud shadow's edge with the wind. The views of a finding
   are the images whose (registered) footprint holds its position at least
   ``view_margin_m`` inside, counted as distinct viewpoints (images taken from camera
   positions within ``viewpoint_m`` of each other see the same glint, moved by less than the
   merge distance, so it merged into one candidate seen in both: one viewpoint; the camera
   position, not the footprint's centre, which a tilt in a turn moves by metres); when there are
   ``min_views`` or more and the finding was detected from fewer than ``min_seen_share`` of
   them, it is rejected as ``inconsistent`` (real defects are seen from nearly all).
   A finding seen by a single image is kept (nothing contradicts it).
3. **A defect in each view that saw it.** A view counts as having seen the finding only where
   the blob was warmer than the glass around it on every side by at least ``min_side_share``
   of its ΔT (``detail.side_share`` of the faint findings, :mod:`gcs.payload.sides`): a defect
   heats its module locally, the warm band a cloud shadow's moving edge leaves on the sunny
   side is as warm as the glass beyond it (in the 12 stored condition-flights of ``gcs bench
   inspection --conditions``, the 60 seeded soiling findings measured 0.62-1.26 in 354 of
   their 357 views, the 6 shadow-edge candidates the share kept -0.94..0.30 in all 13). A
   finding no view saw that way is rejected as ``inconsistent`` even from a single view;
   ``one_sided`` counts the rejections this test made (kept by the share alone).

Kept findings get ``detail.module`` (``{"region", "row", "table", "index"}``),
``detail.module_outline`` (closed lon/lat ring) and ``detail.views`` / ``detail.seen``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import shapely
from shapely.geometry import Polygon

from gcs.payload.georef import GeorefError, footprint
from gcs.payload.layout import PlantLayout
from gcs.planning.camera import Camera

__all__ = ["ScreenParams", "footprints_local", "screen"]


@dataclass(frozen=True)
class ScreenParams:
    """How findings are screened against the module layout: distances in metres, the viewpoints a
    defect must be seen from."""

    module_tolerance_m: float = 0.3
    view_margin_m: float = 0.4
    viewpoint_m: float = 1.0  # images whose camera positions are this close: one viewpoint
    min_views: int = 2
    min_seen_share: float = 0.6  # defects are seen from nearly all their views
    min_side_share: float = 0.5  # ... each as warmer than the glass on every side (x its ΔT)


def _viewpoints(captures: set[str], centres: Mapping[str, Any], p: ScreenParams) -> list:
    """The captures grouped into distinct viewpoints (greedy, by footprint centre)."""
    groups: list[Any] = []
    for c in sorted(captures):
        pt = centres.get(c)
        if pt is not None and any(pt.distance(g) < p.viewpoint_m for g in groups):
            continue
        groups.append(pt if pt is not None else shapely.Point(float("inf"), 0.0))
    return groups


def _contradicted(seen: int, views: int, tested: bool, p: ScreenParams) -> bool:
    """Do the views contradict a defect? Too few of enough views saw it, or (``tested``: the
    side test ran) none saw it as one."""
    return (tested and seen == 0) or (views >= p.min_views and seen < p.min_seen_share * views)


def footprints_local(
    rows: Sequence[Mapping[str, Any]], cameras: Mapping[Any, Camera], layout: PlantLayout
) -> dict[Any, Polygon]:
    """Capture id -> ground footprint (shapely, the layout's local metres) of each row's pose
    (``lat``, ``lon`` as registered)."""
    out: dict[Any, Polygon] = {}
    for r in rows:
        cam = cameras.get(r.get("system"))
        if cam is None or r.get("lat") is None:
            continue
        try:
            ring = footprint(cam, r["q"], r["lat"], r["lon"], r["relative_alt"])
        except (GeorefError, KeyError, TypeError, ValueError):
            continue
        out[r["id"]] = Polygon(layout.frame.points_to_local(ring))
    return out


def screen(
    findings: Sequence[dict[str, Any]],
    footprints: Mapping[Any, Polygon],
    layout: PlantLayout,
    params: ScreenParams = ScreenParams(),
    reject: bool = True,
    positions: Mapping[Any, tuple[float, float]] | None = None,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """(kept findings, ``{"off_module": n, "inconsistent": n, "one_sided": n, "candidates": n,
    "rejected": [{kind, lat, lon, delta_t_k, reason, views, seen, one_sided}]}``). With
    ``reject`` False (a layout inferred from the images, not an as-built one) nothing is
    dropped: the findings are numbered where a module holds them and the candidates are only
    counted. ``seen`` counts the viewpoints that saw a defect (not those where it was
    one-sided, ``detail.one_sided`` of them). ``positions``:
    capture id -> the camera's (x, y) in the layout's metres, which tell the viewpoints
    apart (else the footprints' centres)."""
    ids = list(footprints)
    centres = {str(i): footprints[i].centroid for i in ids}
    if positions is not None:
        centres.update({str(i): shapely.Point(*map(float, xy)) for i, xy in positions.items()})
    inner = [footprints[i].buffer(-params.view_margin_m) for i in ids]
    tree = shapely.STRtree(inner) if inner else None
    kept, rejected = [], []
    counts = {"off_module": 0, "inconsistent": 0, "one_sided": 0}
    for f in findings:
        x, y = layout.frame.to_local(float(f["lon"]), float(f["lat"]))
        pt = shapely.Point(float(x), float(y))
        detected = {str(c) for c in f.get("captures") or []}
        views = set(detected)
        if tree is not None:
            views |= {str(ids[int(k)]) for k in tree.query(pt, predicate="intersects")}
        sides = (f.get("detail") or {}).get("side_share") or []
        one_sided = {str(c) for c, v in sides if v < params.min_side_share}
        # images taken from (nearly) one place are one viewpoint: a glint shows in all of them
        views = _viewpoints(views, centres, params)
        seen = _viewpoints(detected - one_sided, centres, params)
        k = layout.module_at(x, y, params.module_tolerance_m)
        reason = None
        if k is None:
            reason = "off_module"
        elif _contradicted(len(seen), len(views), bool(one_sided), params):
            reason = "inconsistent"
            if one_sided and not _contradicted(len(_viewpoints(detected, centres, params)),
                                               len(views), False, params):  # fmt: skip
                counts["one_sided"] += 1
        detail = dict(f.get("detail") or {})
        detail.update(views=len(views), seen=len(seen))
        if one_sided:
            detail["one_sided"] = len(one_sided)
        if reason is not None:
            counts[reason] += 1
        if reason is not None and not reject:
            kept.append({**f, "detail": detail})
            continue
        if reason is not None:
            rejected.append({"kind": f["kind"], "lat": f["lat"], "lon": f["lon"],
                             "delta_t_k": f.get("delta_t_k"), "reason": reason,
                             "views": len(views), "seen": len(seen),
                             "one_sided": len(one_sided)})  # fmt: skip
            continue
        detail.update(module=dict(layout.ids[k]), module_outline=layout.outline(k),
                      layout=layout.source)  # fmt: skip
        kept.append({**f, "detail": detail})
    stats = {"candidates": len(findings), **counts, "rejected": rejected}
    return kept, stats
