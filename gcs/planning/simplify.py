"""Waypoint economy: drop coverage-path vertices that do not change the path beyond a tolerance.

The spiral of a many-vertex OSM polygon repeats every vertex of the outline on every ring, and
the inward offsets of non-convex regions add the arcs of rounded joins: tiny segments that cost
one mission item each (two with a camera, whose turn images trigger at every turn) and cover
nothing a straight leg would not. Douglas-Peucker (``shapely.simplify``, endpoints kept) with a
tolerance of a fraction of the lane removes them; the path moves by at most the tolerance.

The simplified path of each region is accepted only if the coverage it measures
(:func:`gcs.planning.coverage.coverage_fractions`, the square image footprint) stays >= the
floor (99.5 % by default, plus :data:`JOIN_MARGIN`) or, where the original path already
covered less, does not lose more than ``slack`` (0.05 percentage points) against it;
otherwise the tolerance is halved, down to nothing (the original path).
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon

from gcs.planning.coverage import coverage_fractions, footprint
from gcs.planning.geometry import dedupe

DEFAULT_TOL_FRACTION = 0.1  # of the lane width
COVERAGE_FLOOR = 0.995
# Coverage is measured here on the region's path alone; in the plan that path is joined to
# transit legs and cut at share and sortie boundaries (square ends, corners lost), which moved
# the bundled plants' figures by up to 0.05 points: the simplification keeps this much more.
JOIN_MARGIN = 0.001
SLACK = 0.0005
MIN_TOL = 1e-3  # m: below this simplification is not worth a coverage check
MAX_EXCURSIONS = 60  # detours per region path tried for removal


def simplify_path(path, tolerance: float) -> np.ndarray:
    """``path`` ((n, 2) m) without the vertices Douglas-Peucker drops at ``tolerance`` m
    (collinear points go at any tolerance > 0); endpoints are kept."""
    pts = dedupe(np.asarray(path, dtype=float).reshape(-1, 2))
    if len(pts) < 3 or tolerance <= 0:
        return pts
    out = np.asarray(shapely.simplify(LineString(pts), tolerance, preserve_topology=False).coords)
    return dedupe(out)


def simplify_region_path(
    region: Polygon,
    path,
    lane_width: float,
    tol_fraction: float = DEFAULT_TOL_FRACTION,
    floor: float = COVERAGE_FLOOR + JOIN_MARGIN,
    slack: float = SLACK,
) -> tuple[np.ndarray, dict]:
    """The coverage path of ``region`` with as few vertices as the coverage allows.

    First the out-and-back detours (gap patches) the coverage can spare go
    (:func:`drop_excursions`), then Douglas-Peucker runs on what is left. Returns the path and
    figures: ``excursions_dropped``, ``tolerance`` (m, 0 = no Douglas-Peucker step),
    ``vertices`` before and after, ``coverage`` before and after (fractions of the region)."""
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    regions = {"r": region}
    before = coverage_fractions(regions, [pts], lane_width)["r"]
    # a path at or above the floor stays there (a second simplification must not take it
    # below: the planner simplifies paths the spiral already did); one below loses <= slack
    need = floor if before >= floor else before - slack
    tol = tol_fraction * lane_width
    info = {"vertices_before": len(pts), "coverage_before": before}
    pts, now, info["excursions_dropped"] = drop_excursions(region, pts, lane_width, need, before)
    while tol >= MIN_TOL:
        cand = simplify_path(pts, tol)
        if len(cand) == len(pts):
            break
        after = coverage_fractions(regions, [cand], lane_width)["r"]
        if after >= need:
            info.update(tolerance=tol, vertices_after=len(cand), coverage_after=after)
            return cand, info
        tol /= 2
    info.update(tolerance=0.0, vertices_after=len(pts), coverage_after=now)
    return pts, info


def excursions(path: np.ndarray) -> list[tuple[int, int]]:
    """Out-and-back detours of ``path``: (i, j), j >= i + 2, with path[i] == path[j] (the
    patches of :mod:`gcs.planning.patterns.patching` leave and rejoin the path at one point),
    outermost first met, not overlapping, none ending the path (its end point stays)."""
    seen: dict[tuple[float, float], int] = {}
    out: list[tuple[int, int]] = []
    last = -1
    for j, q in enumerate(map(tuple, np.round(path, 6))):
        i = seen.get(q)
        if i is not None and j >= i + 2 and i >= last and j < len(path) - 1:
            out.append((i, j))
            last = j
        seen.setdefault(q, j)
    return out


def _without(path: np.ndarray, cut: list[tuple[int, int]]) -> np.ndarray:
    keep = np.ones(len(path), bool)
    for i, j in cut:
        keep[i + 1 : j + 1] = False
    return path[keep]


def drop_excursions(
    region: Polygon, path: np.ndarray, lane_width: float, need: float, before: float
) -> tuple[np.ndarray, float, int]:
    """``path`` without the detours whose images the coverage can spare, the least useful
    first (what a detour alone covers, beyond the rest of the path and the detours kept, is
    measured on its own small footprint), while the coverage stays >= ``need``; the result
    is checked on the whole path (the path itself when that check fails). Returns the path,
    its coverage (``before``: the coverage of ``path``) and how many detours went."""
    exc = excursions(path)[:MAX_EXCURSIONS]
    if not exc or before <= need or region.area <= 0:
        return path, before, 0
    l = float(lane_width)
    base = footprint([_without(path, exc)], l)
    own = [region.intersection(footprint([path[i : j + 1]], l)).difference(base) for i, j in exc]
    kept = set(range(len(exc)))
    budget = (before - need) * region.area
    while True:
        loss = {}
        for e in kept:
            near = [own[o] for o in kept if o != e and own[o].intersects(own[e])]
            rest = shapely.union_all(near) if near else None
            loss[e] = own[e].area if rest is None else own[e].difference(rest).area
        e = min(loss, key=loss.get, default=None)
        if e is None or loss[e] > budget:
            break
        budget -= loss[e]
        kept.remove(e)
    cut = [exc[e] for e in range(len(exc)) if e not in kept]
    if not cut:
        return path, before, 0
    out = _without(path, cut)
    cov = coverage_fractions({"r": region}, [out], l)["r"]
    if cov < need:
        return path, before, 0
    return out, cov, len(cut)
