"""Coverage measured on the plan, never assumed.

covered fraction of a region = area(region ∩ union of the UAV paths buffered by lane_width / 2)
/ area(region). Two footprints:

- ``square`` (default): what a nadir camera whose image is ``lane_width`` wide covers as it
  flies the path: the band of the path, square ends, and the outer corner of each turn filled as
  far as the turning image reaches (mitre joins limited to sqrt(2) times the half width, the
  diagonal of the square image).
- ``disk``: a round footprint (round ends and joins), the pessimistic model of PAPER_NOTES 4.4.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon

FOOTPRINTS = ("square", "disk")


def footprint(paths, lane_width: float, kind: str = "square"):
    """Union of the footprints of the polylines in ``paths`` (each (m, 2))."""
    half = lane_width / 2.0
    geoms = []
    for p in paths:
        p = np.asarray(p, dtype=float).reshape(-1, 2)
        if len(p) == 0:
            continue
        geom = Point(p[0]) if len(p) == 1 or np.allclose(p, p[0]) else LineString(p)
        if kind == "square" and geom.geom_type == "LineString":
            geoms.append(
                geom.buffer(half, cap_style="square", join_style="mitre", mitre_limit=math.sqrt(2))
            )
        else:
            geoms.append(geom.buffer(half, quad_segs=8))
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
        out[rid] = float(poly.intersection(cover).area / poly.area) if poly.area > 0 else 0.0
    return out
