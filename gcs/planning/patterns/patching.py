"""Measure what a coverage path missed and fly it: gaps are spliced into the path where it
passes nearest, as short excursions (there and back), largest first, until the region is covered
to ``target`` (square image footprint, see :mod:`gcs.planning.coverage`)."""

from __future__ import annotations

import numpy as np
from shapely.geometry import LineString, Polygon

from gcs.planning.coverage import footprint
from gcs.planning.geometry import dedupe, polygon_pieces, principal_segment, spine


def _inside(seg: np.ndarray | None, region: Polygon) -> np.ndarray | None:
    """The longest piece of segment ``seg`` inside ``region`` (waypoints stay in the region)."""
    if seg is None or len(seg) < 2:
        return seg
    inter = LineString(seg).intersection(region)
    lines = [g for g in getattr(inter, "geoms", [inter]) if g.geom_type == "LineString"]
    if not lines:
        return None
    return np.asarray(max(lines, key=lambda g: g.length).coords)


def _gap_route(piece: Polygon, here: np.ndarray, l: float, region: Polygon) -> np.ndarray:
    """How to fly one gap: along its spine when one pass covers it, else around it."""
    for seg in (spine(piece, l), principal_segment(piece)):
        seg = _inside(seg, region)
        if seg is None:
            continue
        if piece.difference(footprint([seg], l)).area <= 0.05 * piece.area:
            if np.linalg.norm(seg[-1] - here) < np.linalg.norm(seg[0] - here):
                seg = seg[::-1]
            return seg
    ring = np.asarray(piece.exterior.coords)
    k = int(np.argmin(np.linalg.norm(ring - here, axis=1)))
    return np.vstack([ring[k:-1], ring[: k + 1]])


ROUNDS = 3  # a gap too wide for one loop around it is measured again and flown again


def patch_gaps(
    path: np.ndarray,
    region: Polygon,
    lane_width: float,
    target: float = 0.998,
    max_patches: int = 200,
) -> np.ndarray:
    """``path`` with excursions over the gaps it leaves in ``region``; what a round of
    excursions still misses (the middle of a gap wider than a lane) gets the next round."""
    path = np.asarray(path, dtype=float)
    for _ in range(ROUNDS):
        out = _patch_round(path, region, lane_width, target, max_patches)
        if len(out) == len(path):
            return out
        path = out
    return path


def _patch_round(
    path: np.ndarray, region: Polygon, lane_width: float, target: float, max_patches: int
) -> np.ndarray:
    l = float(lane_width)
    path = np.asarray(path, dtype=float)
    if len(path) < 2 or region.area <= 0:
        return path
    missed = region.difference(footprint([path], l))
    allowed = (1.0 - target) * region.area
    gaps = sorted(
        polygon_pieces(missed, 1e-3 * l * l),
        key=lambda g: -g.area,
    )
    left = missed.area
    inserts: list[tuple[float, np.ndarray]] = []
    line = LineString(path)
    for g in gaps[:max_patches]:
        if left <= allowed:
            break
        probe = g.representative_point()
        s = line.project(probe)
        at = np.asarray(line.interpolate(s).coords[0])
        route = _gap_route(g, at, l, region)
        inserts.append((s, np.vstack([at, route, at])))
        left -= g.area
    if not inserts:
        return path
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    out: list[np.ndarray] = [path[:1]]
    inserts.sort(key=lambda t: t[0])
    j = 0
    for i in range(1, len(path)):
        while j < len(inserts) and inserts[j][0] <= cum[i]:
            out.append(inserts[j][1])
            j += 1
        out.append(path[i : i + 1])
    for _, extra in inserts[j:]:
        out.append(extra)
    return dedupe(np.vstack(out))
