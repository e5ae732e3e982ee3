"""Back-and-forth lane direction by flight time, turns counted (pure).

Frames and units: local ENU metres, seconds.

The back-and-forth pattern (:mod:`gcs.planning.patterns.boustrophedon`) runs its lanes along
the hull edge of minimum width: the fewest lanes, so the fewest lane ends. With the turns
counted (:mod:`gcs.planning.turns`: a stop at each end of a lane, ``v / a`` s per 90-degree
corner) the fewest lanes is not always the fastest path: a polygon cut by notches, or whose
narrowest direction meets a ragged side, may be flown faster along another edge (fewer
excursions, fewer short lanes). :func:`fastest_lanes` flies each of the ``CANDIDATES``
narrowest hull edges' directions and keeps the one of least ``length / v + turn penalties``
(:func:`gcs.planning.turns.penalised_time`), among those whose measured coverage of the region
is no lower than the minimum-width path's; the minimum-width direction wins ties.
"""

from __future__ import annotations

import numpy as np
from shapely.geometry import MultiPoint, Polygon

from gcs.planning.coverage import coverage_fractions
from gcs.planning.geometry import EPS, ring_array
from gcs.planning.patterns.boustrophedon import boustrophedon
from gcs.planning.turns import penalised_time
from gcs.planning.vehicle import VehicleProfile

CANDIDATES = 6  # narrowest hull edges tried (gcs bench operations: 0.1-7 % less region time)
_GAIN = 1e-3  # a direction must be this much faster (relative) to replace the minimum width


def hull_edges(poly: Polygon) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """``(width, unit direction, point on the edge)`` of each convex hull edge (the form of
    :func:`gcs.planning.geometry.min_width_direction`), narrowest first."""
    hull = MultiPoint([tuple(p) for p in ring_array(poly)]).convex_hull
    if not isinstance(hull, Polygon):
        return []
    h = ring_array(hull)
    out = []
    for i in range(len(h)):
        a, b = h[i], h[(i + 1) % len(h)]
        e = b - a
        n = float(np.linalg.norm(e))
        if n < EPS:
            continue
        u = e / n
        normal = np.array([-u[1], u[0]])  # inward for a CCW hull
        out.append((float(((h - a) @ normal).max()), u, a))
    out.sort(key=lambda c: c[0])
    return out


def fastest_lanes(poly: Polygon, lane_width: float, profile: VehicleProfile):
    """The lanes argument of :func:`boustrophedon` flying ``poly`` fastest (see the module
    docstring), or None where the minimum-width direction is (or nothing beats it)."""
    v, acc = profile.speed, profile.accel
    entry = np.asarray(poly.centroid.coords[0])
    base = boustrophedon(poly, lane_width, entry)
    best_t = penalised_time(base, v, acc) * (1.0 - _GAIN)
    need = coverage_fractions({"r": poly}, [base], lane_width)["r"] - 1e-6
    best = None
    for cand in hull_edges(poly)[1:CANDIDATES]:
        path = boustrophedon(poly, lane_width, entry, lanes=cand)
        t = penalised_time(path, v, acc)
        if t < best_t and coverage_fractions({"r": poly}, [path], lane_width)["r"] >= need:
            best, best_t = cand, t
    return best
