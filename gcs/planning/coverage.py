"""Coverage measured on the plan, never assumed.

covered fraction of a region = area(region ∩ union of the UAV paths buffered by lane_width / 2)
/ area(region). Two footprints:

- ``square`` (default): what a nadir camera whose square image is ``lane_width`` wide and
  aligned with the heading covers as it flies the path: every straight leg swept by the image,
  including the image taken at each end of the leg before the turn (so the outer corner of a
  right-angle turn is covered, an acute one only partly).
- ``disk``: a round footprint (round ends and joins), the pessimistic model of PAPER_NOTES 4.4.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon

FOOTPRINTS = ("square", "disk")


def footprint(paths, lane_width: float, kind: str = "square"):
    """Union of the footprints of the polylines in ``paths`` (each (m, 2))."""
    half = lane_width / 2.0
    segs, points = [], []
    for p in paths:
        p = np.asarray(p, dtype=float).reshape(-1, 2)
        if len(p) == 0:
            continue
        keep = np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-9])
        p = p[keep]
        if len(p) == 1:
            points.append(p[0])
        else:
            segs.append(np.stack([p[:-1], p[1:]], axis=1))
    geoms = []
    if segs:
        lines = shapely.linestrings(np.concatenate(segs))
        if kind == "square":
            # The image, aligned with the leg, at every point of every straight leg.
            geoms.extend(shapely.buffer(lines, half, cap_style="square", join_style="mitre"))
        else:
            geoms.extend(shapely.buffer(lines, half, quad_segs=8))
    if points:
        pts = shapely.points(np.asarray(points))
        cap = "square" if kind == "square" else "round"
        geoms.extend(shapely.buffer(pts, half, cap_style=cap, quad_segs=8))
    if not geoms:
        return Polygon()
    return shapely.union_all(geoms)


def coverage_fractions(
    regions: dict[str, Polygon], paths, lane_width: float, kind: str = "square"
) -> dict[str, float]:
    """Covered fraction (0..1) of each region by the footprint of ``paths``."""
    cover = footprint(paths, lane_width, kind)
    out = {}
    for rid, poly in regions.items():
        frac = poly.intersection(cover).area / poly.area if poly.area > 0 else 0.0
        out[rid] = float(min(1.0, max(0.0, frac)))  # clip floating-point noise
    return out
