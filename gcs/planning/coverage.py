"""Coverage measured on the plan, never assumed.

covered fraction of a region = area(region ∩ union of the UAV paths buffered by lane_width / 2)
/ area(region). Two footprints:

- ``square`` (default): what a nadir camera whose square image is ``lane_width`` wide and
  aligned with the heading covers as it flies the path: the band of the path, square at its
  ends and where it doubles back (turns sharper than 150 degrees), and the outer corner of a
  turn filled as far as the image's diagonal reaches (mitre joins limited to sqrt(2) times the
  half width: a right-angle corner is covered, an acute one only partly).
- ``disk``: a round footprint (round ends and joins), the pessimistic model of PAPER_NOTES 4.4.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import shapely
from shapely.geometry import Polygon

from gcs.planning.geometry import dedupe

FOOTPRINTS = ("square", "disk")
SQRT2 = math.sqrt(2.0)
REVERSAL_COS = -0.866  # turns sharper than 150 degrees: the image ends square there


def _split_at_reversals(p: np.ndarray) -> list[np.ndarray]:
    d = np.diff(p, axis=0)
    u = d / np.linalg.norm(d, axis=1)[:, None]
    cuts = np.nonzero((u[:-1] * u[1:]).sum(axis=1) < REVERSAL_COS)[0] + 1
    bounds = [0, *cuts.tolist(), len(p) - 1]
    return [p[a : b + 1] for a, b in itertools.pairwise(bounds)]


def footprint(paths, lane_width: float, kind: str = "square"):
    """Union of the footprints of the polylines in ``paths`` (each (m, 2))."""
    half = lane_width / 2.0
    lines, points = [], []
    for p in paths:
        p = dedupe(p)
        if len(p) == 0:
            continue
        if len(p) == 1:
            points.append(p[0])
        elif kind == "square":
            lines.extend(shapely.linestrings(q) for q in _split_at_reversals(p))
        else:
            lines.append(shapely.linestrings(p))
    geoms = []
    if lines:
        arr = np.asarray(lines, dtype=object)
        if kind == "square":
            polys = shapely.buffer(
                arr, half, cap_style="square", join_style="mitre", mitre_limit=SQRT2
            )
            # GEOS can return an invalid buffer for a line that folds onto itself: such a
            # piece is the union of its legs' images instead (a little more at acute turns).
            for k in np.nonzero(~shapely.is_valid(polys))[0]:
                legs = np.asarray(shapely.get_coordinates(arr[k]))
                segs = shapely.linestrings(np.stack([legs[:-1], legs[1:]], axis=1))
                polys[k] = shapely.union_all(
                    shapely.buffer(segs, half, cap_style="square", join_style="mitre")
                )
            geoms.extend(polys)
        else:
            geoms.extend(shapely.buffer(arr, half, quad_segs=8))
    if points:
        pts = shapely.points(np.asarray(points))
        cap = "square" if kind == "square" else "round"
        geoms.extend(shapely.buffer(pts, half, cap_style=cap, quad_segs=8))
    if not geoms:
        return Polygon()
    out = shapely.union_all(geoms)
    return out if out.is_valid else shapely.make_valid(out)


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
